//! Another code's incline series: what it need not write, derived from what it did.

use super::*;
use crate::grade::trapezoid;

/// The runs a result holds: one per friction angle of the sweep.
pub fn expected_runs(spec: &InclineSpec) -> Vec<(String, Params)> {
    spec.friction_deg
        .iter()
        .map(|&phi| (run_label(phi), friction_params(phi)))
        .collect()
}

/// Completes a submitted series: the accumulated rotation is integrated from ω by the trapezoid
/// rule where the code has none (LAMMPS and LIGGGHTS spheres), the contact point's slip is
/// v − ω r. Returns what was derived.
pub fn complete(spec: &InclineSpec, series: &mut Series) -> Result<Vec<String>, String> {
    crate::grade::require(series, &["time", "torque", "angular_velocity", "velocity"], "an incline series needs time, torque, angular_velocity and velocity; rotation, normal_force and friction_force are optional")?;
    let mut derived = Vec::new();
    let time = series.column("time").unwrap_or_default();
    // The at-end checks read the last sample: it must be the case's end.
    if let Some(&last) = time.last() {
        if last < spec.duration - 0.5 * spec.output_interval {
            return Err(format!(
                "the run ends at t = {last:e} s, short of the case's duration {:e} s (a truncated run?)",
                spec.duration
            ));
        }
    }
    let omega = series.column("angular_velocity").unwrap_or_default();
    if series.index("rotation").is_none() {
        push(series, Column::new("rotation", "rad"), trapezoid(&time, &omega));
        derived.push("rotation (trapezoid rule on angular_velocity)".to_string());
    }
    if series.index("slip_velocity").is_none() {
        let v = series.column("velocity").unwrap_or_default();
        let r = spec.radius();
        let slip = v.iter().zip(&omega).map(|(v, w)| v - w * r).collect();
        push(series, Column::new("slip_velocity", "m/s"), slip);
        derived.push("slip_velocity (velocity − r angular_velocity)".to_string());
    }
    Ok(derived)
}

/// A series' regime, classified as for our runs: from the contact over the regime window where
/// it gives the normal and friction forces (with the fraction of samples it sticks), else from
/// the kinematic slip ratio at its end; and that ratio.
pub fn series_regime(spec: &InclineSpec, phi: f64, series: &Series) -> Option<(Regime, Option<f64>, f64)> {
    let end = |name: &str| series.column(name).and_then(|c| c.last().copied());
    let (kinematic, ratio) = classify(
        end("velocity")?,
        end("slip_velocity")?,
        spec.tolerances.regime_threshold,
    );
    Some(
        match window_of(spec, series).and_then(|w| contact_regime(phi, &w)) {
            Some((regime, sticking)) => (regime, Some(sticking), ratio),
            None => (kinematic, None, ratio),
        },
    )
}

/// The regime of a submitted run, as `run` states it, and the analytic one.
pub fn summarize(spec: &InclineSpec, label: &str, series: &Series) -> Params {
    let mut summary = Params::new();
    let phi = expected_runs(spec)
        .into_iter()
        .find(|(l, _)| l == label)
        .and_then(|(_, p)| p.get("friction_deg").and_then(Value::as_f64));
    if let Some(phi) = phi {
        if let Some((regime, sticking, ratio)) = series_regime(spec, phi, series) {
            summary.insert("regime".into(), json!(regime.name()));
            summary.insert("sticking_fraction".into(), json!(sticking.unwrap_or(f64::NAN)));
            summary.insert(
                "regime_analytic".into(),
                json!(spec.analytic(phi).regime().name()),
            );
            summary.insert("slip_ratio_at_end".into(), json!(ratio));
        }
    }
    summary
}

/// Without a transition search, the transition lies between the sweep's largest sliding and
/// smallest rolling angle (regimes classified from the series as for our runs).
pub fn bracket(spec: &InclineSpec, runs: &[Run]) -> Vec<Scalar> {
    let (mut lo, mut hi) = (0.0f64, spec.angle_deg);
    let (mut slid, mut rolled) = (false, false);
    for run in runs {
        let Some(phi) = run.params.get("friction_deg").and_then(Value::as_f64) else {
            continue;
        };
        match series_regime(spec, phi, &run.series).map(|r| r.0) {
            Some(Regime::Sliding) => {
                lo = lo.max(phi);
                slid = true;
            }
            Some(Regime::Rolling) => {
                hi = hi.min(phi);
                rolled = true;
            }
            None => {}
        }
    }
    let found = slid && rolled && lo < hi;
    let mut detail = json!({
        "bracket_deg": [lo, hi],
        "found": found,
        "source": "bracketed from the regimes of the submitted sweep: the code made no transition search",
    });
    if !found {
        detail["finding"] = json!(no_transition(spec, slid, rolled));
    }
    vec![Scalar {
        quantity: "transition_friction_bracket_deg".into(),
        unit: "deg".into(),
        params: Params::new(),
        value: if found { 0.5 * (lo + hi) } else { f64::NAN },
        uncertainty: found.then_some(0.5 * (hi - lo)),
        detail,
    }]
}

fn push(series: &mut Series, column: Column, values: Vec<f64>) {
    series.columns.push(column);
    for (row, v) in series.rows.iter_mut().zip(values) {
        row.push(v);
    }
}
