//! Numbers as the report prints them; templates receive strings, never raw floats.

/// What a value that is not a number reads as: a dash (nothing was computed), or ±∞.
fn non_finite(v: f64) -> String {
    if v.is_nan() {
        "—".into()
    } else if v > 0.0 {
        "∞".into()
    } else {
        "−∞".into()
    }
}

/// `digits` significant digits, plain or in 1.23e-4 form.
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return non_finite(v);
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        exponent(v, digits)
    }
}

/// `digits` significant digits in 1.23e-4 form, trailing zeros of the mantissa dropped.
fn exponent(v: f64, digits: usize) -> String {
    let s = format!("{v:.prec$e}", prec = digits.saturating_sub(1));
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let m = if m.contains('.') {
        m.trim_end_matches('0').trim_end_matches('.')
    } else {
        m
    };
    format!("{m}e{e}")
}

/// Two significant digits in exponent form, for errors (tolerances: `tol`).
pub fn sci(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return non_finite(v);
    }
    let s = format!("{v:.1e}");
    s.replace(".0e", "e")
}

/// A tolerance: three significant digits in exponent form, trailing zeros dropped (5e-4, 2.85e-3),
/// so that a composed tolerance's terms add up as printed.
pub fn tol(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return non_finite(v);
    }
    exponent(v, 3)
}

/// A fraction as a percentage with two significant digits.
pub fn percent(fraction: f64) -> String {
    format!("{} %", sig(100.0 * fraction, 2))
}

/// An error as a share of its tolerance: "85 %", "1.2 %", "< 0.01 %" (below that the exact share
/// says nothing a reader needs), or "12× the tolerance" past 10 times.
pub fn share(ratio: f64) -> String {
    if !ratio.is_finite() {
        return non_finite(ratio);
    }
    if ratio <= 0.0 {
        "0 %".into()
    } else if ratio < 1e-4 {
        "< 0.01 %".into()
    } else if ratio < 10.0 {
        percent(ratio)
    } else {
        format!("{}×", sig(ratio, 2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats() {
        assert_eq!(sig(198.19192924, 6), "198.192");
        assert_eq!(sig(4.2103702897e-10, 4), "4.21e-10");
        assert_eq!(sig(20.0, 6), "20");
        assert_eq!(sci(7.2e-10), "7.2e-10");
        assert_eq!(sci(1e-3), "1e-3");
        assert_eq!(tol(2.847e-3), "2.85e-3");
        assert_eq!(tol(5e-4), "5e-4");
        assert_eq!(tol(0.05), "5e-2");
        assert_eq!(tol(1.1e-2), "1.1e-2");
        assert_eq!(percent(0.0602), "6 %");
        assert_eq!(sig(f64::NAN, 4), "—");
        assert_eq!(sci(f64::INFINITY), "∞");
        assert_eq!(share(2e-12), "< 0.01 %");
        assert_eq!(share(1.2e-4), "0.012 %");
        assert_eq!(share(0.846), "85 %");
        assert_eq!(share(1.5), "150 %");
        assert_eq!(share(52.0), "52×");
        assert_eq!(share(0.0), "0 %");
    }
}
