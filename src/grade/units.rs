//! Units a submitted column may be written in: each is a dimension and a factor to SI.

use std::f64::consts::PI;

/// (dimension, factor to the SI unit of that dimension).
fn lookup(unit: &str) -> Option<(&'static str, f64)> {
    let u = unit.replace(['*', '·'], " ").replace('µ', "u");
    let u = u.split_whitespace().collect::<Vec<_>>().join(" ");
    Some(match u.as_str() {
        "1" | "-" | "" => ("dimensionless", 1.0),
        "%" => ("dimensionless", 1e-2),
        "s" => ("time", 1.0),
        "ms" => ("time", 1e-3),
        "us" => ("time", 1e-6),
        "m" => ("length", 1.0),
        "cm" => ("length", 1e-2),
        "mm" => ("length", 1e-3),
        "um" => ("length", 1e-6),
        "rad" => ("angle", 1.0),
        "deg" => ("angle", PI / 180.0),
        "rev" => ("angle", 2.0 * PI),
        "rad/s" => ("angular velocity", 1.0),
        "deg/s" => ("angular velocity", PI / 180.0),
        "rev/s" => ("angular velocity", 2.0 * PI),
        "rpm" => ("angular velocity", 2.0 * PI / 60.0),
        "m/s" => ("velocity", 1.0),
        "cm/s" => ("velocity", 1e-2),
        "mm/s" => ("velocity", 1e-3),
        "N" => ("force", 1.0),
        "mN" => ("force", 1e-3),
        "kN" => ("force", 1e3),
        "N m" | "Nm" => ("torque", 1.0),
        "N mm" | "Nmm" => ("torque", 1e-3),
        "mN m" => ("torque", 1e-3),
        "kN m" => ("torque", 1e3),
        // A 2D code's forces and torques are per metre of thickness.
        "N/m" => ("force per length", 1.0),
        "mN/m" => ("force per length", 1e-3),
        "kN/m" => ("force per length", 1e3),
        "N m/m" | "Nm/m" => ("torque per length", 1.0),
        "mN m/m" => ("torque per length", 1e-3),
        "kN m/m" => ("torque per length", 1e3),
        "Pa" => ("stress", 1.0),
        "kPa" => ("stress", 1e3),
        "MPa" => ("stress", 1e6),
        "GPa" => ("stress", 1e9),
        "1/s" | "s^-1" => ("strain rate", 1.0),
        "J" => ("energy", 1.0),
        "mJ" => ("energy", 1e-3),
        "kJ" => ("energy", 1e3),
        _ => return None,
    })
}

/// The factor that turns a value in `from` into one in `to`, or why it cannot.
pub fn factor(from: &str, to: &str) -> Result<f64, String> {
    let (dim_from, f_from) =
        lookup(from).ok_or_else(|| format!("unit `{from}` is not known (allowed: {})", known(to)))?;
    let (dim_to, f_to) = lookup(to).ok_or_else(|| format!("unit `{to}` is not known"))?;
    if dim_from != dim_to {
        return Err(format!(
            "unit `{from}` is {}{dim_from}, the column needs {}{dim_to} (allowed: {})",
            article(dim_from),
            article(dim_to),
            known(to)
        ));
    }
    Ok(f_from / f_to)
}

fn article(word: &str) -> &'static str {
    if word == "dimensionless" {
        ""
    } else if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an "
    } else {
        "a "
    }
}

/// The units of `to`'s dimension.
fn known(to: &str) -> String {
    const ALL: [&str; 44] = [
        "1", "%", "s", "ms", "us", "m", "cm", "mm", "um", "rad", "deg", "rev", "rad/s", "deg/s", "rev/s",
        "rpm", "m/s", "cm/s", "mm/s", "N", "mN", "kN", "N m", "N mm", "mN m", "kN m", "Pa", "kPa", "MPa",
        "GPa", "J", "mJ", "kJ", "-", "Nm", "Nmm", "1/s", "N/m", "mN/m", "kN/m", "N m/m", "Nm/m", "mN m/m",
        "kN m/m",
    ];
    let Some((dim, _)) = lookup(to) else {
        return ALL.join(", ");
    };
    ALL.iter()
        .filter(|u| lookup(u).is_some_and(|(d, _)| d == dim))
        .map(|u| format!("`{u}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_within_a_dimension_only() {
        assert_eq!(factor("ms", "s").unwrap(), 1e-3);
        assert!((factor("deg", "rad").unwrap() - PI / 180.0).abs() < 1e-18);
        assert_eq!(factor("MPa", "Pa").unwrap(), 1e6);
        assert_eq!(factor("N*m", "N m").unwrap(), 1.0);
        assert_eq!(factor("kN/m", "N/m").unwrap(), 1e3);
        assert!(
            factor("N m", "N m/m").is_err(),
            "a torque is not a torque per metre"
        );
        let e = factor("deg", "rad/s").unwrap_err();
        assert!(
            e.contains("angle") && e.contains("angular velocity") && e.contains("`rpm`"),
            "{e}"
        );
        assert!(factor("furlong", "m").unwrap_err().contains("`mm`"));
    }
}
