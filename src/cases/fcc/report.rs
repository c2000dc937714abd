//! What the FCC case shows in the report.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::{
    homogeneous_until, Boundary, FccSpec, BASIS_CORRECTED, BASIS_INTERMEDIATE, BASIS_PLATEAU, BASIS_RIGID,
    BASIS_SERVO,
};
use crate::analytic::thornton;
use crate::check::Check;
use crate::outcome::{Outcome, Run};
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::{sci, sig};
use crate::report::{Presentation, Table};

const MARKERS: usize = 25;

fn num(run: &Run, key: &str) -> Option<f64> {
    run.params.get(key).and_then(Value::as_f64)
}

fn mode(run: &Run) -> &str {
    run.params.get("mode").and_then(Value::as_str).unwrap_or("")
}

fn label(run: &Run) -> String {
    let mut s = format!("μ = {}", sig(num(run, "mu").unwrap_or(f64::NAN), 3));
    if let Some(b) = num(run, "b") {
        s.push_str(&format!(", b = {}", sig(b, 3)));
    }
    if let Some(n) = num(run, "particles") {
        s.push_str(&format!(", N = {n}"));
    }
    s
}

fn points(run: &Run, x: &str, y: &str) -> Vec<(f64, f64)> {
    match (run.series.column(x), run.series.column(y)) {
        (Some(a), Some(b)) => a.into_iter().zip(b).collect(),
        _ => Vec::new(),
    }
}

fn thin(p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    if p.len() <= MARKERS {
        return p;
    }
    let step = (p.len() - 1) as f64 / (MARKERS - 1) as f64;
    (0..MARKERS)
        .map(|k| p[(k as f64 * step).round() as usize])
        .collect()
}

/// Index of the peak within the homogeneous part of a run.
fn peak(run: &Run) -> Option<(usize, f64)> {
    let ratio = run.series.column("stress_ratio")?;
    if ratio.is_empty() {
        return None;
    }
    let end = homogeneous_until(run);
    (0..end.max(1))
        .map(|i| (i, ratio[i]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

fn rigid(run: &Run) -> f64 {
    let mu = num(run, "mu").unwrap_or(f64::NAN);
    match mode(run) {
        "axisymmetric" => thornton::axisymmetric_ratio(mu),
        "plane_strain" => thornton::plane_strain_ratios(mu).0,
        _ => thornton::true_triaxial_ratio(mu, num(run, "b").unwrap_or(0.0)),
    }
}

/// σzz/σxx against axial strain: simulation (circles), the sliding mechanism for the deformed cell
/// where it applies (line), Thornton's rigid value (dashed).
fn ratio_figure(outcome: &Outcome, runs: &[usize], id: &str, title: &str) -> Figure {
    let mut curves = Vec::new();
    for &k in runs {
        let run = &outcome.runs[k];
        let sim = points(run, "axial_strain", "stress_ratio");
        let strain_max = sim.last().map(|p| p.0).unwrap_or(0.0);
        curves.push(Curve {
            label: label(run),
            colour: k,
            style: Style::Markers,
            points: thin(sim),
            legend: true,
        });
        if let Some((at, _)) = peak(run) {
            let corrected = points(run, "axial_strain", "corrected_ratio");
            let end = homogeneous_until(run);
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
            "Circles: simulation. Solid: the sliding mechanism evaluated for the deformed cell, from the \
                  peak for as long as the lattice stays homogeneous. Dashed: Thornton's rigid-sphere value."
                .into(),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::linear("stress ratio σzz / σxx", "1"),
        curves,
        markers: Vec::new(),
        key: vec!["circles: simulation, solid: deformed-cell mechanism, dashed: rigid".into()],
    }
}

/// Peak ratio against μ, for the modes present: the seed's Figures 3.3 and 3.4.
fn peak_vs_friction(outcome: &Outcome) -> Option<Figure> {
    let mut curves = Vec::new();
    let mut any = false;
    let grid: Vec<f64> = (0..=60).map(|k| 0.6 * k as f64 / 60.0).collect();
    let mut seen_modes: Vec<String> = Vec::new();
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
        curves.push(Curve {
            label: name,
            colour: c,
            style: Style::Line,
            points: grid
                .iter()
                .map(|&mu| (mu, theory(mu)))
                .filter(|p| p.1.is_finite() && p.1 > 0.0 && p.1 < 40.0)
                .collect(),
            legend: true,
        });
        let sims: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter(|r| is_main(r))
            .filter(|r| match num(r, "b") {
                Some(b) => *key == format!("true_triaxial b={b}"),
                None => mode(r) == key,
            })
            .filter_map(|r| peak(r).map(|(_, p)| (num(r, "mu").unwrap_or(f64::NAN), p)))
            .collect();
        any |= sims.len() > 1;
        curves.push(Curve {
            label: String::new(),
            colour: c,
            style: Style::Markers,
            points: sims,
            legend: false,
        });
    }
    any.then(|| Figure {
        id: "peak-vs-friction".into(),
        title: "Peak stress ratio against the friction coefficient".into(),
        caption: "The seed's Figures 3.3 and 3.4. Lines: Thornton (1979) for rigid spheres, 2(1+μ)/(1−μ) in \
                  axisymmetric compression, the (a, b) failure modes in true-triaxial compression, \
                  2(√3+√2μ)/(√3−2√2μ) in plane strain. Circles: peaks simulated."
            .into(),
        x: Axis::linear("friction coefficient μ", "1"),
        y: Axis::linear("peak σzz / σxx", "1"),
        curves,
        markers: Vec::new(),
        key: vec!["lines: rigid-sphere theory, circles: simulation".into()],
    })
}

/// True triaxial: peak against b per μ, with b_max marked.
fn peak_vs_b(outcome: &Outcome) -> Option<Figure> {
    let mut mus: Vec<f64> = outcome
        .runs
        .iter()
        .filter(|r| num(r, "b").is_some())
        .filter_map(|r| num(r, "mu"))
        .collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();
    if mus.is_empty() {
        return None;
    }
    let mut curves = Vec::new();
    let mut markers = Vec::new();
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
            .filter_map(|r| peak(r).map(|(_, p)| (num(r, "b").unwrap_or(0.0), p)))
            .collect();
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
            if let Some((_, p)) = peak(ps) {
                curves.push(Curve {
                    label: String::new(),
                    colour: c,
                    style: Style::Dashed,
                    points: vec![(0.0, p), (1.0, p)],
                    legend: false,
                });
            }
        }
        markers.push(Marker {
            x: thornton::b_max(mu),
            label: format!("b_max({}) = {}", sig(mu, 2), sig(thornton::b_max(mu), 3)),
        });
    }
    Some(Figure {
        id: "peak-vs-b".into(),
        title: "True-triaxial peak stress ratio against b = (σ2 − σ3)/(σ1 − σ3)".into(),
        caption: "Lines: the (a, b) failure modes up to b_max and, beyond it, the plane-strain value (our reading, \
                  tested here). Circles: simulated peaks. Dashed: the simulated plane-strain peak at the same μ."
            .into(),
        x: Axis::linear("b", "1"),
        y: Axis::linear("peak σzz / σxx", "1"),
        curves,
        markers,
        key: vec!["lines: theory, circles: simulation, dashed: simulated plane strain".into()],
    })
}

fn peak_vs_size(outcome: &Outcome) -> Option<Figure> {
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
        .filter_map(|r| peak(r).map(|(_, p)| (num(r, "particles").unwrap_or(0.0), p)))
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
        y: Axis::linear("peak σzz / σxx", "1"),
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
fn is_main(run: &Run) -> bool {
    num(run, "dt_over_crit").is_none() && num(run, "p0").is_none()
}

/// Confining-stress study: how far the peak falls below the rigid value (∝ δ/d ∝ p0^(2/3)) and
/// how far it is from the deformed-cell value, against p0.
fn confining_figure(outcome: &Outcome) -> Option<Figure> {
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
        let Some((at, p)) = peak(run) else { continue };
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
            "μ = {}: how far the peak falls below Thornton's rigid value, and how far it is from the deformed-cell value (values under 1e-16 drawn at 1e-16), against p0. The line is δ/d ∝ p0^(2/3) through the case's own p0: the rigid deviation is the overlap's, the mechanism holds at every p0.",
            sig(mu, 3)
        ),
        x: Axis::log("confining stress p0", "Pa"),
        y: Axis::log("|relative deviation|", "1"),
        curves: vec![
            Curve { label: "from the rigid value".into(), colour: 0, style: Style::Markers, points: rigid_pts, legend: true },
            Curve { label: "∝ p0^(2/3)".into(), colour: 0, style: Style::Dashed, points: scaling, legend: true },
            Curve { label: "from the deformed-cell value".into(), colour: 1, style: Style::Markers, points: corrected_pts, legend: true },
        ],
        markers: Vec::new(),
        key: Vec::new(),
    })
}

/// Time-step study: the peak's error against Δt/Δt_crit, with the critical step marked.
fn timestep_figure(outcome: &Outcome) -> Option<Figure> {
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
            let (at, p) = peak(r)?;
            let corrected = r.series.column("corrected_ratio")?[at];
            Some((num(r, "dt_over_crit")?, (p / corrected - 1.0).abs().max(1e-16)))
        })
        .collect();
    let caught: Vec<String> = study
        .iter()
        .filter(|r| {
            r.summary
                .get("unstable")
                .and_then(Value::as_bool)
                .unwrap_or(false)
        })
        .filter_map(|r| num(r, "dt_over_crit").map(|f| sig(f, 2)))
        .collect();
    Some(Figure {
        id: "timestep-study".into(),
        title: "Peak error against the time step".into(),
        caption: format!(
            "|peak / deformed-cell value − 1| for the runs of the time-step study (values under 1e-16 drawn at 1e-16). Runs at Δt/Δt_crit = {} went unstable and were caught: no result is drawn for them.",
            if caught.is_empty() { "—".to_string() } else { caught.join(", ") }
        ),
        x: Axis::linear("Δt / Δt_crit", "1"),
        y: Axis::log("peak error", "1"),
        curves: vec![Curve { label: "stable runs".into(), colour: 0, style: Style::Markers, points: pts, legend: true }],
        markers: vec![Marker { x: 1.0, label: "Δt_crit".into() }],
        key: Vec::new(),
    })
}

fn servo_figure(outcome: &Outcome) -> Figure {
    let curves = outcome
        .runs
        .iter()
        .enumerate()
        .map(|(k, run)| Curve {
            label: label(run) + &format!(" ({})", mode(run).replace('_', " ")),
            colour: k,
            style: Style::Line,
            points: points(run, "axial_strain", "servo_error_max")
                .into_iter()
                .skip(1)
                .collect(),
            legend: outcome.runs.len() <= 12,
        })
        .collect();
    Figure {
        id: "servo-error".into(),
        title: "Servo error of the lateral stress".into(),
        caption: "Largest |σxx/p0 − 1| over each output interval. The peaks mark the onset of sliding, where the \
                  cell's tangent stiffness drops and the servo, which steps on the sticking stiffness, catches up."
            .into(),
        x: Axis::linear("axial strain ε_zz", "1"),
        y: Axis::log("|σxx / p0 − 1|", "1"),
        curves,
        markers: Vec::new(),
        key: Vec::new(),
    }
}

fn row(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

fn tables(spec: &FccSpec, outcome: &Outcome) -> BTreeMap<String, Table> {
    let p = &outcome.parameters;
    let f = |k: &str| p.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let sizes: Vec<String> = spec
        .sizes()
        .iter()
        .map(|(k, l)| format!("{k} × {k} × {l} = {}", k * k * l))
        .collect();
    let study: Vec<String> = spec
        .sizes_full
        .iter()
        .map(|(k, l)| format!("{k} × {k} × {l} = {}", k * k * l))
        .collect();
    let parameters = Table {
        caption: format!("Physical parameters. Study: {}.", spec.common.reference),
        header: row(&["Quantity", "Symbol", "Value", "Unit", "Source"]),
        rows: vec![
            row(&["Diameter", "d", &sig(spec.diameter, 6), "m", "study"]),
            row(&[
                "Density",
                r"\rho",
                &sig(spec.density, 6),
                "kg/m³",
                "study (see notes)",
            ]),
            row(&[
                "Young's modulus",
                "E",
                &sig(spec.youngs_modulus, 6),
                "Pa",
                "study, or from G and ν",
            ]),
            row(&[
                "Shear modulus",
                "G",
                &sig(spec.shear_modulus(), 6),
                "Pa",
                "study, or from E and ν",
            ]),
            row(&[
                "Poisson's ratio",
                r"\nu",
                &sig(spec.poisson_ratio, 6),
                "",
                "study",
            ]),
            row(&[
                "Coefficient of restitution",
                "e",
                &sig(spec.restitution, 3),
                "",
                if spec.restitution == 1.0 {
                    "none given: no viscous damping"
                } else {
                    "study"
                },
            ]),
            row(&[
                "Friction coefficients",
                r"\mu",
                &spec
                    .friction
                    .iter()
                    .map(|m| sig(*m, 3))
                    .collect::<Vec<_>>()
                    .join(", "),
                "",
                "sweep",
            ]),
            row(&[
                "Sample (per layer × per layer × layers)",
                "",
                &sizes.join("; "),
                "spheres",
                if spec.full {
                    "study"
                } else {
                    "reduced (study: --full)"
                },
            ]),
            row(&["Study's sample", "", &study.join("; "), "spheres", "study"]),
            row(&[
                "Boundary along z",
                "",
                match spec.boundary {
                    Boundary::Periodic => "periodic",
                    Boundary::WallsZ => "rigid frictionless walls (x, y periodic)",
                },
                "",
                "study",
            ]),
            row(&[
                "Confining stress",
                "p_0",
                &sig(spec.confining_stress, 6),
                "Pa",
                "chosen",
            ]),
            row(&[
                "Isotropic contact force",
                "f_0",
                &sig(f("isotropic_contact_force_n"), 5),
                "N",
                "derived",
            ]),
            row(&[
                "Isotropic overlap",
                r"\delta_0/d",
                &sig(f("isotropic_overlap_m") / spec.diameter, 4),
                "",
                "derived",
            ]),
            row(&[
                "Axial strain rate",
                r"\dot\varepsilon_{zz}",
                &sig(spec.rate(), 4),
                "1/s",
                "chosen (see notes)",
            ]),
            row(&[
                "Axial strain",
                r"\varepsilon_{zz}",
                &sig(spec.axial_strain, 4),
                "",
                "chosen",
            ]),
        ],
        math_columns: vec![1],
    };
    let walls = spec.boundary == Boundary::WallsZ;
    let ramp = outcome
        .runs
        .iter()
        .filter_map(|r| r.summary.get("ramp_steps").and_then(Value::as_u64))
        .max()
        .unwrap_or(100);
    let numerics = Table {
        caption: "Time integration, damping and servo".into(),
        header: row(&["Quantity", "Value", "Note"]),
        math_columns: vec![],
        rows: vec![
            row(&["Time step Δt", &format!("{} s", sig(spec.timestep, 4)), ""]),
            row(&["Δt / Rayleigh step", &sig(f("timestep_over_rayleigh"), 3), &format!("Δt_R = {} s", sig(f("rayleigh_step_s"), 4))]),
            row(&[
                "Δt / Δt_crit",
                &sig(f("timestep_over_critical"), 3),
                &format!("Δt_crit = 2/ω_max = {} s, ω_max² = 8(k_n + k_t)/m, rotations blocked, stiffness at 3 f_0", sig(f("critical_step_s"), 4)),
            ]),
            row(&["Largest Δt ω/2 in shear", &sig(outcome.runs.iter().filter_map(|r| r.summary.get("max_timestep_over_critical").and_then(Value::as_f64)).fold(0.0, f64::max), 3), "at the stiffest contact of any run"]),
            row(&[
                "Inertial number I = ε̇ d √(ρ/p0)",
                &sci(f("inertial_number")),
                if spec.boundary == Boundary::WallsZ {
                    "the walls load the column through waves: their speed ramps up over 50 transits"
                } else {
                    "the homogeneous lattice has no fluctuating motion: rate-independent"
                },
            ]),
            row(&["Rotations", "blocked", "ω stays exactly 0"]),
            row(&["Local damping", &sig(spec.local_damping, 3), "Cundall's, on out-of-balance forces only"]),
            row(&["Viscous contact damping", if spec.restitution < 1.0 { "from e" } else { "none" }, ""]),
            if walls {
                row(&["Consolidation", "servo on x and y, walls fixed", "until |σ_xx/p0 − 1|, |σ_yy/p0 − 1| < 1e-9 for 50 steps"])
            } else {
                row(&["Consolidation", "servo on all axes", "until every |σ_ii/p0 − 1| < 1e-9 for 50 steps"])
            },
            row(&["Shear steps per run", &format!("{}", spec.steps()), &format!("after a {ramp}-step ramp of the axial rate")]),
            row(&["Servo", "Newton step on the affine stiffness", "gains 0.9 (proportional), 0.3 (integral); stiffness refreshed every 8 steps"]),
        ],
    };
    BTreeMap::from([
        ("parameters".to_string(), parameters),
        ("numerics".to_string(), numerics),
    ])
}

/// Plan of a square layer and a side view of the ABAB stacking with the loading axes.
fn schematic(walls: bool) -> String {
    let mut s = String::from(
        r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 560 270" role="img" aria-label="Layered FCC lattice and loading axes">
<defs><marker id="fcc-head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse"><path d="M 0 0 L 10 5 L 0 10 z" fill="#333"/></marker></defs>
<text x="20" y="22" font-size="14" font-weight="600">Plan of two layers</text>
<text x="300" y="22" font-size="14" font-weight="600">Side view (x–z), loading</text>
"##,
    );
    let d = 36.0;
    for iy in 0..4 {
        for ix in 0..4 {
            let (x, y) = (40.0 + ix as f64 * d, 50.0 + iy as f64 * d);
            s.push_str(&format!(
                r##"<circle cx="{x}" cy="{y}" r="17" fill="#dfe8f3" stroke="#1d3b5a"/>"##
            ));
        }
    }
    for iy in 0..3 {
        for ix in 0..3 {
            let (x, y) = (40.0 + (ix as f64 + 0.5) * d, 50.0 + (iy as f64 + 0.5) * d);
            s.push_str(&format!(
                r##"<circle cx="{x}" cy="{y}" r="17" fill="none" stroke="#b3261e" stroke-dasharray="3 2"/>"##
            ));
        }
    }
    s.push_str(r##"<text x="20" y="215" font-size="12" fill="#1d3b5a">layer A (k × k, spacing d)</text><text x="20" y="232" font-size="12" fill="#b3261e">layer B, shifted (d/2, d/2)</text>"##);
    let h = d / 2f64.sqrt();
    for layer in 0..5 {
        for ix in 0..5 {
            let shift = if layer % 2 == 1 { 0.5 * d } else { 0.0 };
            let (x, y) = (330.0 + ix as f64 * d + shift, 225.0 - layer as f64 * h);
            let colour = if layer % 2 == 1 { "#b3261e" } else { "#1d3b5a" };
            s.push_str(&format!(
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="17" fill="#f4f6f9" stroke="{colour}"/>"##
            ));
        }
    }
    // The loading arrow ends on the top wall, or above the top layer.
    let arrow_end = if walls { 98 } else { 64 };
    s.push_str(&format!(r##"<line x1="410" y1="40" x2="410" y2="{arrow_end}" stroke="#333" stroke-width="2.2" marker-end="url(#fcc-head)"/><text x="402" y="50" font-size="14" font-style="italic" text-anchor="end">σ1 = σzz, ε̇zz imposed</text>"##));
    s.push_str(r##"<line x1="546" y1="160" x2="528" y2="160" stroke="#333" stroke-width="2.2" marker-end="url(#fcc-head)"/><text x="552" y="150" font-size="14" font-style="italic" text-anchor="end">σxx = p0</text>"##);
    if walls {
        // The column's end layers on the two walls.
        s.push_str(r##"<line x1="305" y1="243" x2="530" y2="243" stroke="#333" stroke-width="4"/><line x1="305" y1="104" x2="530" y2="104" stroke="#333" stroke-width="4"/><text x="300" y="262" font-size="12">x, y periodic; rigid frictionless walls</text></svg>"##);
    } else {
        s.push_str(r##"<text x="300" y="262" font-size="12">periodic cell; layers d/√2 apart; 12 contacts per sphere</text></svg>"##);
    }
    s
}

pub fn present(spec: &FccSpec, outcome: &Outcome, checks: &[Check]) -> Presentation {
    let mut figures = Vec::new();
    // One stress-strain figure per mode; the time-step study has its own figure.
    for (m, id, title) in [
        (
            "axisymmetric",
            "ratio-axisymmetric",
            "Stress ratio against axial strain, axisymmetric compression (the seed's Figure 3.2)",
        ),
        (
            "plane_strain",
            "ratio-plane-strain",
            "Stress ratio against axial strain, plane strain",
        ),
        (
            "true_triaxial",
            "ratio-true-triaxial",
            "Stress ratio against axial strain, true-triaxial compression",
        ),
    ] {
        let runs: Vec<usize> = (0..outcome.runs.len())
            .filter(|&k| mode(&outcome.runs[k]) == m && is_main(&outcome.runs[k]))
            .collect();
        if !runs.is_empty() {
            figures.push(ratio_figure(outcome, &runs, id, title));
        }
    }
    figures.extend(peak_vs_friction(outcome));
    figures.extend(peak_vs_b(outcome));
    figures.extend(peak_vs_size(outcome));
    figures.extend(timestep_figure(outcome));
    figures.extend(confining_figure(outcome));
    figures.push(servo_figure(outcome));

    // The b ≥ b_max reading, judged against the simulated plane-strain peaks.
    let mut findings = Vec::new();
    for run in outcome.runs.iter().filter(|r| num(r, "b").is_some()) {
        let (mu, b) = (
            num(run, "mu").unwrap_or(f64::NAN),
            num(run, "b").unwrap_or(f64::NAN),
        );
        if b < thornton::b_max(mu) {
            continue;
        }
        let plane = outcome
            .runs
            .iter()
            .find(|r| mode(r) == "plane_strain" && num(r, "mu") == Some(mu))
            .and_then(peak);
        if let (Some((_, p)), Some((_, q))) = (peak(run), plane) {
            findings.push(format!(
                "μ = {}, b = {}: {} % from the plane-strain peak",
                sig(mu, 2),
                sig(b, 2),
                sig(100.0 * (p / q - 1.0), 2)
            ));
        }
    }
    let bifurcated: Vec<String> = outcome
        .runs
        .iter()
        .filter_map(|r| {
            let kin = r.series.column("kinetic_energy")?;
            let end = homogeneous_until(r);
            (end < kin.len()).then(|| {
                let strain = r
                    .series
                    .column("axial_strain")
                    .map(|e| e[end])
                    .unwrap_or(f64::NAN);
                format!(
                    "{} ({}) at ε_zz = {}",
                    label(r),
                    mode(r).replace('_', " "),
                    sci(strain)
                )
            })
        })
        .collect();
    let bases = [
        ("peak_stress_ratio", BASIS_RIGID),
        ("peak_stress_ratio_corrected", BASIS_CORRECTED),
        ("plateau_deviation", BASIS_PLATEAU),
        ("intermediate_stress_ratio", BASIS_INTERMEDIATE),
        ("servo_stress_error, b_at_peak", BASIS_SERVO),
        ("instability_detected", super::BASIS_INSTABILITY),
    ]
    .iter()
    .map(|(q, b)| json!({"quantity": q, "basis": b}))
    .collect::<Vec<_>>();
    let _ = checks;
    let quantities = BTreeMap::from(
        [
            (
                "peak_stress_ratio",
                "the peak stress ratio, against rigid spheres,",
            ),
            (
                "peak_stress_ratio_corrected",
                "the peak stress ratio, against the mechanism in the deformed cell,",
            ),
            ("plateau_deviation", "the ratio along the sliding plateau"),
            ("intermediate_stress_ratio", "σyy/σxx at the peak"),
            ("servo_stress_error", "the lateral stress held by the servo"),
            (
                "wall_stress_mismatch",
                "the wall stress against the interior's σzz",
            ),
            ("b_at_peak", "the b value held at the peak"),
            (
                "instability_detected",
                "the run above the critical step, which was not caught,",
            ),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string())),
    );
    let context = json!({
        "modes": spec.modes.iter().map(|m| m.name().replace('_', " ")).collect::<Vec<_>>().join(", "),
        "n_runs": outcome.runs.len(),
        "findings": findings,
        "bifurcated": bifurcated,
        "bases": bases,
        "notes": spec.notes.iter().map(|(k, v)| json!({"key": k, "text": v})).collect::<Vec<_>>(),
        "reduced": !spec.full,
        "walls": spec.boundary == Boundary::WallsZ,
    });
    Presentation {
        template: super::TEMPLATE,
        symbols: [("mu", ("μ", ""))].into_iter().collect(),
        schematic: schematic(spec.boundary == Boundary::WallsZ),
        figures,
        tables: tables(spec, outcome),
        quantities,
        context,
    }
}
