//! Judging: a simulated number against an analytic one under a stated tolerance.

use serde::Serialize;

use crate::outcome::Params;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ToleranceKind {
    Relative,
    Absolute,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    pub kind: ToleranceKind,
    pub value: f64,
}

impl Tolerance {
    pub fn relative(value: f64) -> Self {
        Tolerance {
            kind: ToleranceKind::Relative,
            value,
        }
    }
    pub fn absolute(value: f64) -> Self {
        Tolerance {
            kind: ToleranceKind::Absolute,
            value,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Check {
    pub quantity: String,
    pub unit: String,
    pub params: Params,
    pub simulated: f64,
    pub analytic: f64,
    pub abs_error: f64,
    /// |simulated - analytic| / |analytic|; null where the analytic value is zero.
    pub rel_error: Option<f64>,
    pub tolerance: f64,
    pub tolerance_kind: ToleranceKind,
    pub passed: bool,
    /// Why the tolerance has its value, with the value applied (and, for one composed for this
    /// run, how it was made up).
    pub basis: String,
    /// The rule alone, shared by the checks of a quantity: what the report states once for them.
    #[serde(skip)]
    pub rule: String,
    /// The numbers behind a tolerance computed for the run (the servo error it includes, an
    /// estimated interpolation error), or what else the check measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detail: Option<serde_json::Value>,
}

impl Check {
    pub fn compare(
        quantity: &str,
        unit: &str,
        params: Params,
        simulated: f64,
        analytic: f64,
        tolerance: Tolerance,
        basis: impl Into<String>,
    ) -> Check {
        let basis = basis.into();
        let abs_error = (simulated - analytic).abs();
        let rel_error = (analytic != 0.0).then(|| abs_error / analytic.abs());
        let measured = match tolerance.kind {
            ToleranceKind::Relative => {
                rel_error.unwrap_or(if abs_error == 0.0 { 0.0 } else { f64::INFINITY })
            }
            ToleranceKind::Absolute => abs_error,
        };
        Check {
            quantity: quantity.into(),
            unit: unit.into(),
            params,
            simulated,
            analytic,
            abs_error,
            rel_error,
            tolerance: tolerance.value,
            tolerance_kind: tolerance.kind,
            passed: measured.is_finite() && measured <= tolerance.value,
            rule: basis.clone(),
            basis,
            detail: None,
        }
    }

    /// States how this run's tolerance was made up from the rule's terms (`terms` ends with the
    /// applied value).
    pub fn composed(mut self, terms: &str) -> Check {
        self.basis = format!("{} Here: {terms}.", self.rule);
        self
    }

    pub fn with_detail(mut self, detail: serde_json::Value) -> Check {
        self.detail = Some(detail);
        self
    }

    /// The error in the measure the tolerance is stated in.
    pub fn error(&self) -> f64 {
        match self.tolerance_kind {
            ToleranceKind::Relative => self.rel_error.unwrap_or(self.abs_error),
            ToleranceKind::Absolute => self.abs_error,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_check_fails_outside_and_passes_inside() {
        let pass = Check::compare(
            "x",
            "m",
            Params::new(),
            1.0001,
            1.0,
            Tolerance::relative(1e-3),
            "",
        );
        assert!(pass.passed);
        let fail = Check::compare("x", "m", Params::new(), 1.01, 1.0, Tolerance::relative(1e-3), "");
        assert!(!fail.passed);
        let nan = Check::compare(
            "x",
            "m",
            Params::new(),
            f64::NAN,
            1.0,
            Tolerance::relative(1.0),
            "",
        );
        assert!(!nan.passed);
        let zero = Check::compare("x", "1", Params::new(), 1e-9, 0.0, Tolerance::absolute(1e-6), "");
        assert!(zero.passed && zero.rel_error.is_none());
    }
}
