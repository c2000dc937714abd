//! What the FCC case shows in the report.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::{homogeneous_until, kinetic_limit, Boundary, FccSpec};
use crate::analytic::thornton;
use crate::check::Check;
use crate::outcome::Outcome;
use crate::report::format::{sci, sig};
use crate::report::{Presentation, Table};

use super::figures::*;
use crate::report::row;

fn tables(spec: &FccSpec, outcome: &Outcome) -> BTreeMap<String, Table> {
    let p = &outcome.parameters;
    let f = |k: &str| p.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    // A bounded block has every other site of its k × k layers.
    let count = |&(k, l): &(usize, usize)| match spec.boundary {
        Boundary::Bounded => format!("{k} × {k} × {l} / 2 = {}", spec.spheres((k, l))),
        _ => format!("{k} × {k} × {l} = {}", k * k * l),
    };
    let sizes: Vec<String> = spec.sizes().iter().map(count).collect();
    let study: Vec<String> = spec.sizes_full.iter().map(count).collect();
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
                    Boundary::Bounded => {
                        "rigid frictionless walls; free lateral faces carrying p0 as forces on their spheres"
                    }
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
            row(&[
                "Δt / this engine's critical step",
                &sig(spec.timestep / f("engine_critical_step_s"), 3),
                &if spec.local_damping > 0.0 || spec.restitution < 1.0 {
                    format!("{} s: local damping and dashpots make the engine predict the velocity its contacts see, which counts k_t twice, and Cundall's damping adds α of the force in the mode that flips sign each step", sig(f("engine_critical_step_s"), 4))
                } else {
                    format!("{} s: without local damping or dashpots, Δt_crit", sig(f("engine_critical_step_s"), 4))
                },
            ]),
            row(&[
                "Largest Δt / this engine's critical step in shear",
                &sig(
                    outcome
                        .runs
                        .iter()
                        .filter(|r| spec.run_of(&r.label).is_some_and(|run| run.timestep_fraction.is_none()))
                        .filter_map(|r| r.summary.get("max_timestep_over_critical").and_then(Value::as_f64))
                        .fold(0.0, f64::max),
                    3,
                ),
                "at the stiffest contact of any run at the case's step (the time-step study's have their figure)",
            ]),
            row(&[
                "Inertial number I = ε̇ d √(ρ/p0)",
                &sci(f("inertial_number")),
                if spec.boundary != Boundary::Periodic {
                    "the walls load the sample through waves: their speed ramps up over 50 transits"
                } else {
                    "the homogeneous lattice has no fluctuating motion: rate-independent"
                },
            ]),
            row(&["Rotations", "blocked", "ω stays exactly 0"]),
            row(&["Local damping", &sig(spec.local_damping, 3), "Cundall's, on out-of-balance forces only"]),
            row(&["Viscous contact damping", if spec.restitution < 1.0 { "from e" } else { "none" }, ""]),
            if spec.boundary == Boundary::Bounded {
                row(&["Consolidation", "faces carry p0, walls fixed", "until the kinetic energy stays under 1e-9 of the elastic for 50 steps (the perfect block starts in equilibrium)"])
            } else if walls {
                row(&["Consolidation", "servo on x and y, walls fixed", "until |σ_xx/p0 − 1|, |σ_yy/p0 − 1| < 1e-9 for 50 steps"])
            } else {
                row(&["Consolidation", "servo on all axes", "until every |σ_ii/p0 − 1| < 1e-9 for 50 steps"])
            },
            row(&["Shear steps per run", &format!("{}", spec.steps()), &format!("after a {ramp}-step ramp of the axial rate")]),
            if spec.boundary == Boundary::Bounded {
                row(&["Lateral loading", "forces on the face spheres", "p0 on the Voronoi facets facing missing neighbours, recomputed every step from the outer planes' spacings; no servo"])
            } else {
                row(&["Servo", "Newton step on the affine stiffness", "gains 0.9 (proportional), 0.3 (integral); stiffness refreshed every 8 steps"])
            },
        ],
    };
    BTreeMap::from([
        ("parameters".to_string(), parameters),
        ("numerics".to_string(), numerics),
    ])
}

/// Where the deformed-cell value falls short, per run that slides off the elastic direction: the
/// peak against the exact reference and the deformed-cell mechanism, and the friction's angle to
/// the sliding direction at the peak, from the reference and from the run. `None` where no run
/// has an exact reference or every friction lies along its slip.
fn misalignment_table(checks: &[Check]) -> Option<Table> {
    let corrected = |params: &crate::outcome::Params| {
        checks
            .iter()
            .find(|c| c.quantity == "peak_stress_ratio_corrected" && &c.params == params)
            .map(|c| c.analytic)
    };
    let mut rows = Vec::new();
    for c in checks.iter().filter(|c| c.quantity == "peak_stress_ratio_exact") {
        let angles = c
            .detail
            .as_ref()
            .and_then(|d| d.pointer("/extra/friction_slip_angle_deg"));
        let reference = angles.and_then(|a| a["reference"].as_f64());
        let run = angles.and_then(|a| a["run"].as_f64());
        if reference.unwrap_or(0.0) < 1e-4 && run.unwrap_or(0.0) < 1e-4 {
            continue;
        }
        let get = |k: &str| c.params.get(k).and_then(Value::as_f64);
        let mode = c.params.get("mode").and_then(Value::as_str).unwrap_or("?");
        let what = match get("b") {
            Some(b) => format!(
                "{}, μ = {}, b = {}",
                mode.replace('_', " "),
                sig(get("mu").unwrap_or(f64::NAN), 3),
                sig(b, 3)
            ),
            None => format!(
                "{}, μ = {}",
                mode.replace('_', " "),
                sig(get("mu").unwrap_or(f64::NAN), 3)
            ),
        };
        let cell = corrected(&c.params);
        rows.push(row(&[
            &what,
            &format!("{:.6}", c.simulated),
            &format!("{:.6}", c.analytic),
            &cell.map(|v| format!("{v:.6}")).unwrap_or_else(|| "—".into()),
            &cell
                .map(|v| sci(v / c.analytic - 1.0))
                .unwrap_or_else(|| "—".into()),
            &reference
                .map(|a| format!("{a:.4}°"))
                .unwrap_or_else(|| "—".into()),
            &reference
                .map(|a| sci(get("mu").unwrap_or(f64::NAN) * a.to_radians().sin()))
                .unwrap_or_else(|| "—".into()),
            &run.map(|a| format!("{a:.4}°"))
                .unwrap_or_else(|| "not given".into()),
        ]));
    }
    (!rows.is_empty()).then(|| Table {
        caption: "Friction against slip at the peak. The deformed-cell mechanism takes each sliding \
                  contact's friction along its slip; the tangential spring remembers its earlier \
                  direction, so where the sliding direction turns (plane strain, true triaxial) the \
                  friction lags it by the angle shown. Its component across the slip, μ f_n sin α, \
                  acts where the mechanism has none: relative to the normal force it is μ sin α, of \
                  the order of the gap between the deformed-cell value and the exact one (the share \
                  that reaches σzz/σxx depends on the contact's orientation). The angle is the largest \
                  over the sliding contacts, the run's from its pair forces and the cell's rate in the \
                  step of the peak sample."
            .into(),
        header: row(&[
            "Run",
            "Peak σzz/σxx, run",
            "Exact reference",
            "Deformed cell",
            "Deformed cell / exact − 1",
            "Angle α, reference",
            "μ sin α",
            "Angle α, run",
        ]),
        math_columns: vec![],
        rows,
    })
}

/// Plan of a square layer and a side view of the ABAB stacking with the loading axes.
/// The lattice in plan and side view with the loading: geometry here, markup in
/// `templates/schematics/fcc-triaxial.svg`.
fn schematic(boundary: Boundary) -> String {
    let walls = boundary != Boundary::Periodic;
    let d = 36.0;
    let h = d / 2f64.sqrt();
    let grid = |n: usize, offset: f64| -> Vec<[String; 2]> {
        (0..n)
            .flat_map(|iy| {
                (0..n).map(move |ix| {
                    let (x, y): (f64, f64) =
                        (40.0 + (ix as f64 + offset) * d, 50.0 + (iy as f64 + offset) * d);
                    [format!("{x}"), format!("{y}")]
                })
            })
            .collect()
    };
    let side: Vec<[String; 3]> = (0..5)
        .flat_map(|layer| {
            (0..5).map(move |ix| {
                let shift = if layer % 2 == 1 { 0.5 * d } else { 0.0 };
                let (x, y) = (330.0 + ix as f64 * d + shift, 225.0 - layer as f64 * h);
                let colour = if layer % 2 == 1 { "#b3261e" } else { "#1d3b5a" };
                [format!("{x:.1}"), format!("{y:.1}"), colour.to_string()]
            })
        })
        .collect();
    let mut ctx = tera::Context::new();
    ctx.insert("layer_a", &grid(4, 0.0));
    ctx.insert("layer_b", &grid(3, 0.5));
    ctx.insert("side", &side);
    ctx.insert("walls", &walls);
    ctx.insert(
        "walls_label",
        if boundary == Boundary::Bounded {
            "free lateral faces, p0 as forces; rigid frictionless walls"
        } else {
            "x, y periodic; rigid frictionless walls"
        },
    );
    crate::report::schematic(SCHEMATIC, &ctx)
}

const SCHEMATIC: &str = include_str!("../../../templates/schematics/fcc-triaxial.svg");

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
            figures.push(ratio_figure(spec, outcome, &runs, id, title));
        }
        if m == "axisymmetric" {
            figures.extend(size_difference(outcome));
        }
        // Beyond b_max the true-triaxial runs lie on each other.
        if m == "true_triaxial" {
            figures.extend(ratio_deviation(
                spec,
                outcome,
                &runs,
                "ratio-true-triaxial-deviation",
            ));
        }
    }
    for m in ["axisymmetric", "plane_strain", "true_triaxial"] {
        figures.extend(exact_figure(spec, outcome, m));
    }
    figures.extend(peak_vs_friction(spec, outcome));
    figures.extend(peak_vs_b(spec, outcome));
    figures.extend(peak_vs_size(spec, outcome));
    figures.extend(timestep_figure(spec, outcome));
    figures.extend(confining_figure(spec, outcome));
    if spec.boundary == Boundary::Bounded {
        figures.extend(super::bounded::present::figures(spec, outcome));
    } else {
        figures.push(servo_figure(outcome));
    }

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
            .and_then(|r| peak(spec, r));
        if let (Some((_, p)), Some((_, q))) = (peak(spec, run), plane) {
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
            let end = homogeneous_until(r, kinetic_limit(spec));
            (end < kin.len()).then(|| {
                let strain = r
                    .series
                    .column("axial_strain")
                    .map(|e| e[end])
                    .unwrap_or(f64::NAN);
                let ended = r
                    .summary
                    .get("ended_early")
                    .and_then(Value::as_str)
                    .map_or(String::new(), |why| format!(" ({why}, where the run ends)"));
                format!(
                    "{} ({}) at ε_zz = {}{ended}",
                    label(r),
                    mode(r).replace('_', " "),
                    sci(strain)
                )
            })
        })
        .collect();
    let mut bases = crate::report::bases(checks);
    crate::cases::common::unlisted_reasons(&spec.tolerances, &mut bases);
    let mut tables = tables(spec, outcome);
    if spec.boundary == Boundary::Bounded {
        tables.insert("bounded".into(), super::bounded::present::table(spec, outcome));
    }
    if let Some(t) = misalignment_table(checks) {
        tables.insert("misalignment".into(), t);
    }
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
                "isotropic_stress_inner",
                "the inner part's stress under isotropic p0",
            ),
            (
                "wall_stress_mismatch",
                "the wall stress against the interior's σzz",
            ),
            ("b_at_peak", "the b value held at the peak"),
            ("peak_stress_ratio_exact", "the peak ratio against the exact affine reference"),
            (
                "stress_ratio_path_exact",
                "the ratio along the path, beyond twice the sample's servo error, against the exact reference",
            ),
            (
                "stress_strain_driven",
                "each stress, the run's recorded cell fed through the contact law,",
            ),
            (
                "intermediate_stress_ratio_exact",
                "σyy/σxx at the peak against the exact reference",
            ),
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
        "kinetic_limit": sci(kinetic_limit(spec)),
        "bases": bases,
        "notes": spec.notes.iter().map(|(k, v)| json!({"key": k, "text": v})).collect::<Vec<_>>(),
        "reduced": !spec.full,
        "walls": spec.boundary == Boundary::WallsZ,
        "bounded": spec.boundary == Boundary::Bounded,
    });
    Presentation {
        template: super::TEMPLATE,
        symbols: [("mu", ("μ", ""))].into_iter().collect(),
        schematic: schematic(spec.boundary),
        figures,
        tables,
        quantities,
        context,
    }
}
