//! The FCC case's figures: stress ratio against strain, peaks against μ, b, size, p0 and Δt, the servo.

use serde_json::Value;

use super::{homogeneous_until, kinetic_limit, peak_sample, FccSpec, Mode};
use crate::analytic::thornton;
use crate::outcome::{Outcome, Run};
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::{sci, sig};

pub(super) const MARKERS: usize = 25;

pub(super) fn num(run: &Run, key: &str) -> Option<f64> {
    run.params.get(key).and_then(Value::as_f64)
}

pub(super) fn mode(run: &Run) -> &str {
    run.params.get("mode").and_then(Value::as_str).unwrap_or("")
}

pub(super) fn label(run: &Run) -> String {
    let mut s = format!("μ = {}", sig(num(run, "mu").unwrap_or(f64::NAN), 3));
    if let Some(b) = num(run, "b") {
        s.push_str(&format!(", b = {}", sig(b, 3)));
    }
    if let Some(n) = num(run, "particles") {
        s.push_str(&format!(", N = {n}"));
    }
    // The studies' runs differ from the sweep's in these alone.
    if let Some(f) = num(run, "dt_over_crit") {
        s.push_str(&format!(", Δt = {} Δt_crit", sig(f, 2)));
    }
    if let Some(p) = num(run, "p0") {
        s.push_str(&format!(", p_0 = {} Pa", sig(p, 2)));
    }
    s
}

pub(super) fn points(run: &Run, x: &str, y: &str) -> Vec<(f64, f64)> {
    match (run.series.column(x), run.series.column(y)) {
        (Some(a), Some(b)) => a.into_iter().zip(b).collect(),
        _ => Vec::new(),
    }
}

pub(super) fn thin(p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    crate::report::figure::subsample(p, MARKERS)
}

/// Index of the peak within the homogeneous part of a run (the judge's peak).
pub(super) fn peak(spec: &FccSpec, run: &Run) -> Option<(usize, f64)> {
    peak_sample(run, kinetic_limit(spec))
}

pub(super) fn rigid(run: &Run) -> f64 {
    let mu = num(run, "mu").unwrap_or(f64::NAN);
    Mode::from_name(mode(run)).map_or(f64::NAN, |m| m.rigid_ratio(mu, num(run, "b").unwrap_or(0.0)))
}

/// σzz/σxx against axial strain: simulation (circles), the sliding mechanism for the deformed cell
/// where it applies (line), Thornton's rigid value (dashed).
pub(super) fn ratio_figure(
    spec: &FccSpec,
    outcome: &Outcome,
    runs: &[usize],
    id: &str,
    title: &str,
) -> Figure {
    let mut curves = Vec::new();
    for (j, &k) in runs.iter().enumerate() {
        let run = &outcome.runs[k];
        let sim = points(run, "axial_strain", "stress_ratio");
        let strain_max = sim.last().map(|p| p.0).unwrap_or(0.0);
        curves.push(Curve {
            label: label(run),
            colour: k,
            style: Style::Markers,
            // Staggered: runs on each other (sizes, b beyond b_max) show their symbols side by side.
            points: crate::report::figure::stagger(&sim, MARKERS, j, runs.len()),
            legend: true,
        });
        if let Some((at, _)) = peak(spec, run) {
            let corrected = points(run, "axial_strain", "corrected_ratio");
            let end = homogeneous_until(run, kinetic_limit(spec));
            curves.push(Curve {
                label: String::new(),
                colour: k,
                style: Style::Line,
                points: corrected[at..end.max(at + 1).min(corrected.len())].to_vec(),
                legend: false,
            });
        }
        let r = rigid(run);
        curves.push(Curve {
            label: String::new(),
            colour: k,
            style: Style::Dashed,
            points: vec![(0.0, r), (strain_max, r)],
            legend: false,
        });
    }
    Figure {
        id: id.into(),
        title: title.into(),
        caption:
            "Markers: simulation, one colour and shape per run. Solid: the sliding mechanism evaluated for the \
                  deformed cell, from the peak for as long as the lattice stays homogeneous. Dashed: Thornton's \
                  rigid-sphere value."
                .into(),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::linear("stress ratio σ_zz / σ_xx", "1"),
        curves,
        markers: Vec::new(),
        key: vec!["markers: simulation, solid: deformed-cell mechanism, dashed: rigid".into()],
    }
}

/// Peak ratio against μ, for the modes present: the seed's Figures 3.3 and 3.4; with more than
/// one mode, the peaks' deviation from the theory on an axis of its own.
pub(super) fn peak_vs_friction(spec: &FccSpec, outcome: &Outcome) -> Vec<Figure> {
    // (line, the later lines that lie on it)
    let mut coincide: Vec<(String, Vec<String>)> = Vec::new();
    let mut curves = Vec::new();
    let mut any = false;
    // The theory up to a little beyond the largest μ simulated: further on the true-triaxial
    // ratios grow without bound and would squeeze the simulated peaks into the axis' foot.
    let mu_top = outcome
        .runs
        .iter()
        .filter(|r| is_main(r))
        .filter_map(|r| num(r, "mu"))
        .fold(0.0, f64::max);
    let grid_top = (mu_top + 0.1).min(0.6);
    let grid: Vec<f64> = (0..=60).map(|k| grid_top * k as f64 / 60.0).collect();
    let mut seen_modes: Vec<String> = Vec::new();
    let mut drawn: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    let mut deviations = Vec::new();
    for run in outcome.runs.iter().filter(|r| is_main(r)) {
        let key = match num(run, "b") {
            Some(b) => format!("true_triaxial b={b}"),
            None => mode(run).to_string(),
        };
        if !seen_modes.contains(&key) {
            seen_modes.push(key);
        }
    }
    for (c, key) in seen_modes.iter().enumerate() {
        let theory: Box<dyn Fn(f64) -> f64> = match key.as_str() {
            "axisymmetric" => Box::new(thornton::axisymmetric_ratio),
            "plane_strain" => Box::new(|mu| thornton::plane_strain_ratios(mu).0),
            other => {
                let b: f64 = other
                    .trim_start_matches("true_triaxial b=")
                    .parse()
                    .unwrap_or(0.0);
                Box::new(move |mu| thornton::true_triaxial_ratio(mu, b))
            }
        };
        let name = key
            .replace("true_triaxial b=", "true triaxial, b = ")
            .replace('_', " ");
        let line: Vec<(f64, f64)> = grid
            .iter()
            .map(|&mu| (mu, theory(mu)))
            .filter(|p| p.1.is_finite() && p.1 > 0.0 && p.1 < 40.0)
            .collect();
        // A line on an earlier one is dashed, so that both colours show.
        let same = drawn.iter().find(|(_, d)| {
            d.len() == line.len() && d.iter().zip(&line).all(|(a, b)| (a.1 / b.1 - 1.0).abs() < 1e-9)
        });
        curves.push(Curve {
            label: name.clone(),
            colour: c,
            style: if same.is_some() {
                Style::Dashed
            } else {
                Style::Line
            },
            points: line.clone(),
            legend: true,
        });
        if let Some((first, _)) = same {
            match coincide.iter_mut().find(|(f, _)| f == first) {
                Some((_, on)) => on.push(name.clone()),
                None => coincide.push((first.clone(), vec![name.clone()])),
            }
        }
        drawn.push((name.clone(), line));
        let sims: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter(|r| is_main(r))
            .filter(|r| match num(r, "b") {
                Some(b) => *key == format!("true_triaxial b={b}"),
                None => mode(r) == key,
            })
            .filter_map(|r| peak(spec, r).map(|(_, p)| (num(r, "mu").unwrap_or(f64::NAN), p)))
            .collect();
        any |= sims.len() > 1;
        deviations.push(Curve {
            label: name,
            colour: c,
            style: Style::Markers,
            points: sims.iter().map(|&(mu, p)| (mu, p / theory(mu) - 1.0)).collect(),
            legend: true,
        });
        curves.push(Curve {
            label: String::new(),
            colour: c,
            style: Style::Markers,
            points: sims,
            legend: false,
        });
    }
    if !any {
        return Vec::new();
    }
    let has = |m: &str| seen_modes.iter().any(|k| k.starts_with(m));
    let mut theories = Vec::new();
    if has("axisymmetric") {
        theories.push("2(1+μ)/(1−μ) in axisymmetric compression");
    }
    if has("true_triaxial") {
        theories.push("the (a, b) failure modes in true-triaxial compression");
    }
    if has("plane_strain") {
        theories.push("2(√3+√2μ)/(√3−2√2μ) in plane strain");
    }
    let coinciding = if coincide.is_empty() {
        String::new()
    } else {
        let groups: Vec<String> = coincide
            .iter()
            .map(|(first, on)| format!("{} lie on {first}", on.join("; ")))
            .collect();
        format!(
            " Lines that coincide over μ ≤ {} are dashed on the one they lie on: {}.",
            sig(grid_top, 2),
            groups.join("; ")
        )
    };
    let mut figures = vec![Figure {
        id: "peak-vs-friction".into(),
        title: "Peak stress ratio against the friction coefficient".into(),
        caption: format!(
            "The seed's Figures 3.3 and 3.4, for the modes simulated here. Lines: Thornton (1979) for rigid \
             spheres, {}.{coinciding} Markers: peaks simulated.",
            theories.join(", ")
        ),
        x: Axis::linear("friction coefficient μ", "1"),
        y: Axis::linear("peak σ_zz / σ_xx", "1"),
        curves,
        markers: Vec::new(),
        key: vec!["lines: rigid-sphere theory, markers: simulation".into()],
    }];
    if seen_modes.len() > 1 {
        // Side by side around their μ, so that peaks of equal deviation do not hide each other.
        let n = deviations.len() as f64;
        let step = 0.04 * grid_top / n.max(1.0);
        for (j, c) in deviations.iter_mut().enumerate() {
            for p in c.points.iter_mut() {
                p.0 += (j as f64 - (n - 1.0) / 2.0) * step;
            }
        }
        let values: Vec<f64> = deviations
            .iter()
            .flat_map(|c| c.points.iter().map(|p| p.1))
            .collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        figures.push(Figure {
            id: "peak-deviation-friction".into(),
            title: "Simulated peak against the rigid-sphere theory, per series".into(),
            caption: format!(
                "Simulated peak / Thornton's rigid value − 1, for each series of the previous figure, on its own \
                 axis: the series whose peaks lie on each other there are told apart here, each set a little \
                 aside from its μ in the legend's order. The deviations run from {} to {}.",
                sci(lo),
                sci(hi)
            ),
            x: Axis::linear("friction coefficient μ", "1"),
            y: Axis::linear("peak / rigid value − 1", "1"),
            curves: deviations,
            markers: Vec::new(),
            key: Vec::new(),
        });
    }
    figures
}

/// True triaxial: peak against b per μ, with b_max marked; then each peak's deviation from the
/// theory, where the peaks beyond b_max, on each other at the peak's scale, separate.
pub(super) fn peak_vs_b(spec: &FccSpec, outcome: &Outcome) -> Vec<Figure> {
    let mut mus: Vec<f64> = outcome
        .runs
        .iter()
        .filter(|r| num(r, "b").is_some())
        .filter_map(|r| num(r, "mu"))
        .collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();
    if mus.is_empty() {
        return Vec::new();
    }
    let mut curves = Vec::new();
    let mut markers = Vec::new();
    let mut deviations = Vec::new();
    for (c, &mu) in mus.iter().enumerate() {
        let grid: Vec<(f64, f64)> = (0..=100)
            .map(|k| k as f64 / 100.0)
            .map(|b| (b, thornton::true_triaxial_ratio(mu, b)))
            .collect();
        curves.push(Curve {
            label: format!("μ = {}", sig(mu, 3)),
            colour: c,
            style: Style::Line,
            points: grid,
            legend: true,
        });
        let sims: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter(|r| num(r, "mu") == Some(mu) && num(r, "b").is_some())
            .filter_map(|r| peak(spec, r).map(|(_, p)| (num(r, "b").unwrap_or(0.0), p)))
            .collect();
        deviations.push(Curve {
            label: format!("μ = {}", sig(mu, 3)),
            colour: c,
            style: Style::Markers,
            points: sims
                .iter()
                .map(|&(b, p)| (b, p / thornton::true_triaxial_ratio(mu, b) - 1.0))
                .collect(),
            legend: true,
        });
        curves.push(Curve {
            label: String::new(),
            colour: c,
            style: Style::Markers,
            points: sims,
            legend: false,
        });
        if let Some(ps) = outcome
            .runs
            .iter()
            .find(|r| mode(r) == "plane_strain" && num(r, "mu") == Some(mu))
        {
            if let Some((_, p)) = peak(spec, ps) {
                curves.push(Curve {
                    label: String::new(),
                    colour: c,
                    style: Style::Dashed,
                    points: vec![(0.0, p), (1.0, p)],
                    legend: false,
                });
                let d = p / thornton::plane_strain_ratios(mu).0 - 1.0;
                deviations.push(Curve {
                    label: format!("plane strain, μ = {}", sig(mu, 3)),
                    colour: c,
                    style: Style::Dashed,
                    points: vec![(0.0, d), (1.0, d)],
                    legend: true,
                });
            }
        }
        markers.push(Marker::new(
            thornton::b_max(mu),
            format!("b_max({}) = {}", sig(mu, 2), sig(thornton::b_max(mu), 3)),
        ));
    }
    let deviation = Figure {
        id: "peak-deviation-b".into(),
        title: "True-triaxial peak against the theory, per b".into(),
        caption: "Simulated peak / theory − 1 against b, on its own axis: the markers that lie on each other \
                  in the previous figure are told apart. Theory as there (the plane-strain value beyond b_max); \
                  dashed: the simulated plane-strain peak / Thornton's plane-strain value − 1 at the same μ."
            .into(),
        x: Axis::linear("b", "1"),
        y: Axis::linear("peak / theory − 1", "1"),
        curves: deviations,
        markers: markers.clone(),
        key: Vec::new(),
    };
    let main = Figure {
        id: "peak-vs-b".into(),
        title: "True-triaxial peak stress ratio against b = (σ2 − σ3)/(σ1 − σ3)".into(),
        caption: "Lines: the (a, b) failure modes up to b_max and, beyond it, the plane-strain value (our reading, a \
                  conjecture drawn, not graded). Markers: simulated peaks. Dashed: the simulated plane-strain peak at the same μ."
            .into(),
        x: Axis::linear("b", "1"),
        y: Axis::linear("peak σ_zz / σ_xx", "1"),
        curves,
        markers,
        key: vec!["lines: theory, markers: simulation, dashed: simulated plane strain".into()],
    };
    vec![main, deviation]
}

pub(super) fn peak_vs_size(spec: &FccSpec, outcome: &Outcome) -> Option<Figure> {
    let sized: Vec<&Run> = outcome
        .runs
        .iter()
        .filter(|r| num(r, "particles").is_some())
        .collect();
    if sized.len() < 2 {
        return None;
    }
    let pts: Vec<(f64, f64)> = sized
        .iter()
        .filter_map(|r| peak(spec, r).map(|(_, p)| (num(r, "particles").unwrap_or(0.0), p)))
        .collect();
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let r = rigid(sized[0]);
    Some(Figure {
        id: "peak-vs-size".into(),
        title: "Peak stress ratio against sample size".into(),
        caption: "A perfect periodic lattice is the same at every size: the peak must not depend on N."
            .into(),
        x: Axis::log("number of spheres N", "1"),
        y: Axis::linear("peak σ_zz / σ_xx", "1"),
        curves: vec![
            Curve {
                label: "simulation".into(),
                colour: 0,
                style: Style::Markers,
                points: pts,
                legend: true,
            },
            Curve {
                label: "rigid spheres".into(),
                colour: BLACK_INDEX,
                style: Style::Dashed,
                points: vec![(lo * 0.8, r), (hi * 1.25, r)],
                legend: true,
            },
        ],
        markers: Vec::new(),
        key: Vec::new(),
    })
}

/// A run of the case's sweep, not of its time-step or confining-stress study.
pub(super) fn is_main(run: &Run) -> bool {
    num(run, "dt_over_crit").is_none() && num(run, "p0").is_none()
}

/// Confining-stress study: how far the peak falls below the rigid value (∝ δ/d ∝ p0^(2/3)) and
/// how far it is from the deformed-cell value, against p0.
pub(super) fn confining_figure(spec: &FccSpec, outcome: &Outcome) -> Option<Figure> {
    let study: Vec<&Run> = outcome.runs.iter().filter(|r| num(r, "p0").is_some()).collect();
    let first = study.first()?;
    let mu = num(first, "mu")?;
    let p_case = outcome
        .parameters
        .get("confining_stress_pa")
        .and_then(Value::as_f64)?;
    // The sweep's run at the same μ stands for the case's own p0.
    let own = outcome
        .runs
        .iter()
        .find(|r| is_main(r) && num(r, "mu") == Some(mu) && mode(r) == mode(first));
    let mut rigid_pts = Vec::new();
    let mut corrected_pts = Vec::new();
    for (p0, run) in study
        .iter()
        .filter_map(|r| Some((num(r, "p0")?, *r)))
        .chain(own.map(|r| (p_case, r)))
    {
        let Some((at, p)) = peak(spec, run) else { continue };
        let Some(corrected) = run.series.column("corrected_ratio").map(|c| c[at]) else {
            continue;
        };
        rigid_pts.push((p0, (1.0 - p / rigid(run)).abs().max(1e-16)));
        corrected_pts.push((p0, (p / corrected - 1.0).abs().max(1e-16)));
    }
    rigid_pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    corrected_pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (&(lo, _), &(hi, _)) = (rigid_pts.first()?, rigid_pts.last()?);
    let at_case = rigid_pts.iter().find(|(p, _)| *p == p_case).map(|(_, d)| *d)?;
    let scaling = [lo / 1.5, hi * 1.5]
        .map(|p| (p, at_case * (p / p_case).powf(2.0 / 3.0)))
        .to_vec();
    Some(Figure {
        id: "confining-study".into(),
        title: "Peak against the confining stress".into(),
        caption: format!(
            "μ = {}: how far the peak falls below Thornton's rigid value, and how far it is from the deformed-cell value (values under 1e-16 drawn at 1e-16), against p_0. The line is δ/d ∝ p_0^(2/3) through the case's own p_0: the rigid deviation is the overlap's, the mechanism holds at every p_0.",
            sig(mu, 3)
        ),
        x: Axis::log("confining stress p_0", "Pa"),
        y: Axis::log("|relative deviation|", "1"),
        curves: vec![
            Curve { label: "from the rigid value".into(), colour: 0, style: Style::Markers, points: rigid_pts, legend: true },
            Curve { label: "∝ p_0^(2/3)".into(), colour: 0, style: Style::Dashed, points: scaling, legend: true },
            Curve { label: "from the deformed-cell value".into(), colour: 1, style: Style::Markers, points: corrected_pts, legend: true },
        ],
        markers: Vec::new(),
        key: Vec::new(),
    })
}

/// Time-step study: the peak's error against Δt/Δt_crit, with the critical step marked.
pub(super) fn timestep_figure(spec: &FccSpec, outcome: &Outcome) -> Option<Figure> {
    let study: Vec<&Run> = outcome
        .runs
        .iter()
        .filter(|r| num(r, "dt_over_crit").is_some())
        .collect();
    if study.is_empty() {
        return None;
    }
    let pts: Vec<(f64, f64)> = study
        .iter()
        .filter_map(|r| {
            let (at, p) = peak(spec, r)?;
            let corrected = r.series.column("corrected_ratio")?[at];
            Some((num(r, "dt_over_crit")?, (p / corrected - 1.0).abs().max(1e-16)))
        })
        .collect();
    let caught: Vec<f64> = study
        .iter()
        .filter(|r| {
            r.summary
                .get("unstable")
                .and_then(Value::as_bool)
                .unwrap_or(false)
        })
        .filter_map(|r| num(r, "dt_over_crit"))
        .collect();
    let mut markers = vec![Marker::new(1.0, "Δt_crit")];
    // Unstable runs have no peak to draw: a line of their own marks each one.
    markers.extend(caught.iter().map(|&f| Marker {
        colour: Some(1),
        ..Marker::new(f, format!("{}: unstable", sig(f, 2)))
    }));
    let caught: Vec<String> = caught.iter().map(|&f| sig(f, 2)).collect();
    Some(Figure {
        id: "timestep-study".into(),
        title: "Peak error against the time step".into(),
        caption: format!(
            "|peak / deformed-cell value − 1| for the runs of the time-step study (values under 1e-16 drawn at 1e-16).{}",
            if caught.is_empty() {
                String::new()
            } else {
                format!(
                    " Runs at Δt/Δt_crit = {} went unstable and were caught: they have no peak, and a dashed line of their own marks each.",
                    caught.join(", ")
                )
            }
        ),
        x: Axis::linear("Δt / Δt_crit", "1"),
        y: Axis::log("peak error", "1"),
        curves: vec![Curve { label: "stable runs".into(), colour: 0, style: Style::Markers, points: pts, legend: true }],
        markers,
        key: Vec::new(),
    })
}

pub(super) fn servo_figure(outcome: &Outcome) -> Figure {
    let modes = outcome
        .runs
        .iter()
        .map(mode)
        .collect::<std::collections::BTreeSet<_>>();
    let n = outcome.runs.len();
    let mut curves = Vec::new();
    for (k, run) in outcome.runs.iter().enumerate() {
        let pts: Vec<(f64, f64)> = points(run, "axial_strain", "servo_error_max")
            .into_iter()
            .skip(1)
            .collect();
        // A few runs may lie on each other (sizes of one lattice): staggered markers show each.
        let markers = (n <= 6).then(|| crate::report::figure::stagger(&pts, 15, k, n));
        curves.push(Curve {
            label: if modes.len() > 1 {
                label(run) + &format!(" ({})", mode(run).replace('_', " "))
            } else {
                label(run)
            },
            colour: k,
            style: Style::Line,
            points: pts,
            legend: true,
        });
        curves.extend(markers.map(|points| Curve {
            label: String::new(),
            colour: k,
            style: Style::Markers,
            points,
            legend: false,
        }));
    }
    Figure {
        id: "servo-error".into(),
        title: "Servo error of the lateral stress".into(),
        caption: "Largest |σ_xx/p_0 − 1| over each output interval. The peaks mark the onset of sliding, where the \
                  cell's tangent stiffness drops and the servo, which steps on the sticking stiffness, catches up."
            .into(),
        // Log strain: the sweep's start-up, where the servo works hardest, is the first tenth.
        x: Axis::log("axial strain ε_zz", "1"),
        y: Axis::log("|σ_xx / p_0 − 1|", "1"),
        curves,
        markers: Vec::new(),
        key: Vec::new(),
    }
}

/// Where the per-mille go, for one run of a mode (the largest μ; in true triaxial the smallest
/// b above zero): the run's relative deviation, sample by sample, from Thornton's rigid value,
/// from the deformed-cell mechanism (from the peak on, where it applies) and from the exact
/// affine reference. `None` between walls or without such a run.
pub(super) fn exact_figure(spec: &FccSpec, outcome: &Outcome, mode_name: &str) -> Option<Figure> {
    let candidates: Vec<&Run> = outcome
        .runs
        .iter()
        .filter(|r| mode(r) == mode_name && is_main(r) && !r.series.rows.is_empty())
        .filter(|r| mode_name != "true_triaxial" || num(r, "b").is_some_and(|b| b > 0.0))
        .collect();
    let top = candidates
        .iter()
        .filter_map(|r| num(r, "mu"))
        .fold(f64::NAN, f64::max);
    let run = candidates
        .iter()
        .filter(|r| num(r, "mu") == Some(top))
        .min_by(|a, b| num(a, "b").unwrap_or(0.0).total_cmp(&num(b, "b").unwrap_or(0.0)))?;
    let this = spec.run_of(&run.label)?;
    let reference = super::exact::reference(spec, &this)?.ok()?;
    let (strain, ratio, corrected) = (
        run.series.column("axial_strain")?,
        run.series.column("stress_ratio")?,
        run.series.column("corrected_ratio")?,
    );
    let (at, _) = peak(spec, run)?;
    let end = homogeneous_until(run, kinetic_limit(spec)).min(strain.len());
    let r = rigid(run);
    // A log axis: a deviation of exactly zero is drawn at the floor.
    let floor = 1e-13;
    let dev = |i: usize, x: f64| (i, (ratio[i] / x - 1.0).abs().max(floor));
    let curve = |label: &str, colour: usize, style: Style, pts: Vec<(usize, f64)>| Curve {
        label: label.into(),
        colour,
        style,
        points: thin(pts.into_iter().map(|(i, d)| (strain[i], d)).collect()),
        legend: true,
    };
    let rigid_points: Vec<(usize, f64)> = if r.is_finite() {
        (at..end).map(|i| dev(i, r)).collect()
    } else {
        Vec::new()
    };
    let mut curves = vec![
        curve(
            "from the exact reference",
            0,
            Style::Markers,
            (0..end).map(|i| dev(i, reference.ratio_at(strain[i]))).collect(),
        ),
        curve(
            "from the deformed-cell mechanism",
            1,
            Style::Line,
            (at..end).map(|i| dev(i, corrected[i])).collect(),
        ),
    ];
    if !rigid_points.is_empty() {
        curves.push(curve(
            "from Thornton's rigid value",
            2,
            Style::Dashed,
            rigid_points,
        ));
    }
    Some(Figure {
        id: format!("exact-{}", mode_name.replace('_', "-")),
        title: format!("Where the run departs from each theory ({}, {})", mode_name.replace('_', " "), label(run)),
        caption: format!(
            "|σ_zz/σ_xx (run) / theory − 1| along the run, log scale. Thornton's value is for rigid spheres and the \
             deformed-cell mechanism assumes the friction aligned with the sliding direction; both are drawn from \
             the peak on, where they apply. The exact reference integrates the contact law over the affine lattice \
             in the run's strain per step ({}), solving the mode's stress conditions: what remains against it is \
             the servo and round-off. Deviations of exactly zero sit at {floor:e}.",
            sig(reference.increment, 3)
        ),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::log("relative deviation", "1"),
        curves,
        markers: vec![Marker::new(strain[at], "peak")],
        key: Vec::new(),
    })
}

/// Runs of one mode and μ at several sizes lie on each other at the ratio's scale: each smaller
/// one's |σzz/σxx / that of the largest − 1| along the strain, on a log axis.
pub(super) fn size_difference(outcome: &Outcome) -> Option<Figure> {
    const FLOOR: f64 = 1e-16;
    let sized: Vec<(usize, &Run)> = outcome
        .runs
        .iter()
        .enumerate()
        .filter(|(_, r)| num(r, "particles").is_some() && is_main(r))
        .collect();
    let (_, largest) = *sized.iter().max_by(|a, b| {
        num(a.1, "particles")
            .unwrap_or(0.0)
            .total_cmp(&num(b.1, "particles").unwrap_or(0.0))
    })?;
    let reference = points(largest, "axial_strain", "stress_ratio");
    let curves: Vec<Curve> = sized
        .iter()
        .filter(|(_, r)| {
            !std::ptr::eq(*r, largest) && num(r, "mu") == num(largest, "mu") && mode(r) == mode(largest)
        })
        .map(|&(k, r)| Curve {
            label: label(r),
            colour: k,
            style: Style::Markers,
            points: points(r, "axial_strain", "stress_ratio")
                .iter()
                .zip(&reference)
                .map(|(&(e, s), &(_, s_ref))| (e, (s / s_ref - 1.0).abs().max(FLOOR)))
                .collect(),
            legend: true,
        })
        .collect();
    if curves.is_empty() {
        return None;
    }
    let worst = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    Some(Figure {
        id: "ratio-size-difference".into(),
        title: "Stress ratio against the largest sample's, sample by sample".into(),
        caption: format!(
            "|σ_zz/σ_xx (N) / σ_zz/σ_xx ({}) − 1| at each output sample, log scale (values under {FLOOR:e} drawn at \
             {FLOOR:e}): the runs that lie on each other in the stress-ratio figure, told apart. At most {}.",
            label(largest),
            sci(worst)
        ),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::log("relative difference", "1"),
        curves,
        markers: Vec::new(),
        key: Vec::new(),
    })
}

/// The runs of a mode that lie on each other at the ratio's scale, told apart: each one's
/// |σzz/σxx / deformed-cell value − 1| from its peak on, while the lattice stays homogeneous.
pub(super) fn ratio_deviation(spec: &FccSpec, outcome: &Outcome, runs: &[usize], id: &str) -> Option<Figure> {
    const FLOOR: f64 = 1e-16;
    let curves: Vec<Curve> = runs
        .iter()
        .filter_map(|&k| {
            let run = &outcome.runs[k];
            let (at, _) = peak(spec, run)?;
            let end = homogeneous_until(run, kinetic_limit(spec));
            let sim = points(run, "axial_strain", "stress_ratio");
            let cell = run.series.column("corrected_ratio")?;
            let pts: Vec<(f64, f64)> = (at..end.min(sim.len()))
                .map(|i| (sim[i].0, (sim[i].1 / cell[i] - 1.0).abs().max(FLOOR)))
                .collect();
            Some(Curve {
                label: label(run),
                colour: k,
                style: Style::Markers,
                points: thin(pts),
                legend: true,
            })
        })
        .collect();
    (curves.len() > 1).then(|| Figure {
        id: id.into(),
        title: "Stress ratio against the deformed-cell mechanism, from the peak on".into(),
        caption: format!(
            "|σ_zz/σ_xx / deformed-cell value − 1| of each run from its peak for as long as the lattice stays \
             homogeneous, log scale (values under {FLOOR:e} drawn at {FLOOR:e}): the runs that lie on each other \
             in the stress-ratio figure, told apart."
        ),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::log("|ratio / deformed-cell value − 1|", "1"),
        curves,
        markers: Vec::new(),
        key: Vec::new(),
    })
}
