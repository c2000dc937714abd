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

/// The regime at the series' end, classified as for our runs, and the analytic one.
pub fn summarize(spec: &InclineSpec, label: &str, series: &Series) -> Params {
    let mut summary = Params::new();
    let phi = expected_runs(spec)
        .into_iter()
        .find(|(l, _)| l == label)
        .and_then(|(_, p)| p.get("friction_deg").and_then(Value::as_f64));
    let end = |name: &str| series.column(name).and_then(|c| c.last().copied());
    if let (Some(phi), Some(v), Some(slip)) = (phi, end("velocity"), end("slip_velocity")) {
        let (regime, ratio) = classify(v, slip, spec.tolerances.regime_threshold);
        summary.insert("regime".into(), json!(regime.name()));
        summary.insert(
            "regime_analytic".into(),
            json!(spec.analytic(phi).regime().name()),
        );
        summary.insert("slip_ratio_at_end".into(), json!(ratio));
    }
    summary
}

/// Without a transition search, the transition lies between the sweep's largest sliding and
/// smallest rolling angle (regimes classified from the series as for our runs).
pub fn bracket(spec: &InclineSpec, runs: &[Run]) -> Vec<Scalar> {
    let (mut lo, mut hi) = (0.0f64, spec.angle_deg);
    for run in runs {
        let (Some(phi), Some(v), Some(slip)) = (
            run.params.get("friction_deg").and_then(Value::as_f64),
            run.series.column("velocity").and_then(|c| c.last().copied()),
            run.series.column("slip_velocity").and_then(|c| c.last().copied()),
        ) else {
            continue;
        };
        match classify(v, slip, spec.tolerances.regime_threshold).0 {
            Regime::Sliding => lo = lo.max(phi),
            Regime::Rolling => hi = hi.min(phi),
        }
    }
    vec![Scalar {
        quantity: "transition_friction_bracket_deg".into(),
        unit: "deg".into(),
        params: Params::new(),
        value: 0.5 * (lo + hi),
        uncertainty: Some(0.5 * (hi - lo)),
        detail: json!({
            "bracket_deg": [lo, hi],
            "source": "bracketed from the regimes of the submitted sweep: the code made no transition search",
        }),
    }]
}

fn push(series: &mut Series, column: Column, values: Vec<f64>) {
    series.columns.push(column);
    for (row, v) in series.rows.iter_mut().zip(values) {
        row.push(v);
    }
}
