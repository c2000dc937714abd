//! The particle-level impacts: the shipped case passes, a wrong material, friction or damping law
//! fails, the errors shrink at the order the tolerances are derived from, and bad files are
//! refused with the field.

use std::collections::BTreeMap;
use std::path::Path;

use demverify::cases::impact::{ImpactSpec, RunKind};
use demverify::cases::{self, Case};
use demverify::check::Check;
use demverify::outcome::Outcome;
use indicatif::ProgressBar;

const CASE: &str = "cases/impact-chung-ooi2011.toml";

fn text() -> String {
    std::fs::read_to_string(CASE).unwrap()
}

fn parse(text: &str) -> Result<Box<dyn Case>, String> {
    cases::parse(Path::new("impact.toml"), text).map_err(|e| e.to_string())
}

fn run(text: &str) -> (Box<dyn Case>, Outcome, Vec<Check>) {
    let case = parse(text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    (case, outcome, checks)
}

fn by_quantity(checks: &[Check]) -> BTreeMap<String, (usize, usize)> {
    let mut m = BTreeMap::new();
    for c in checks {
        let e = m.entry(c.quantity.clone()).or_insert((0, 0));
        e.0 += 1;
        e.1 += usize::from(c.passed);
    }
    m
}

#[test]
fn the_shipped_case_passes_every_family() {
    let (case, outcome, checks) = run(&text());
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| format!("{} {:?}: {} vs {}", c.quantity, c.params, c.simulated, c.analytic))
        .collect();
    assert!(failed.is_empty(), "{failed:#?}");
    let q = by_quantity(&checks);
    // 8 elastic impacts, 12 damped ones, 17 oblique, 6 spinning, 2 bouncing and 2 rolling runs.
    assert_eq!(outcome.runs.len(), 47);
    assert_eq!(q["apex_height"], (10, 10));
    // The elastic impacts and each bounce's first landing.
    assert_eq!(q["max_overlap"], (10, 10));
    assert_eq!(q["peak_force"], (8, 8));
    assert_eq!(q["contact_duration"], (20, 20));
    assert_eq!(q["restitution"], (43, 43));
    assert_eq!(q["slip_time"], (2, 2));
    // Gross sliding from 32.5°: 35° to 85° are checked, 5° to 30° only shown; the spinning
    // impacts slide throughout from |ω₀| = 51 rad/s: ±200 and ±400 are checked, ±50 shown.
    assert_eq!(q["spin"], (15, 15));
    let spec = case.as_any().downcast_ref::<ImpactSpec>().unwrap();
    assert_eq!(spec.runs().len(), 47);
    // The rows each run keeps are the rows the plan (the output bound) counts: a rolling sphere,
    // always touching, once kept every step, 500 times its plan.
    for (kind, run) in spec.runs().iter().zip(&outcome.runs) {
        let (rows, planned) = (run.series.rows.len() as f64, spec.setup(kind).planned_rows());
        assert!(
            rows <= 1.05 * planned && rows >= 0.5 * planned,
            "{}: {rows} rows against {planned} planned",
            run.label
        );
    }
    // Every check states the tolerance it applied.
    for c in &checks {
        let shown = demverify::report::format::tol(c.tolerance);
        assert!(
            c.basis.contains(&shown),
            "{}: {} not in {}",
            c.quantity,
            shown,
            c.basis
        );
    }
}

/// Judges the runs of `run_text` as if they were the series of `judged_text`'s case.
fn cross(run_text: &str, judged_text: &str) -> Vec<Check> {
    let (_, outcome, _) = run(run_text);
    parse(judged_text).unwrap().judge(&outcome).unwrap()
}

fn only(text: &str, families: &[&str]) -> String {
    // Keeps the header and the named families' tables.
    let mut out = String::new();
    let mut keep = true;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix('[') {
            let name = name.split(']').next().unwrap();
            keep = ["particle", "material", "numerics", "notes"].contains(&name) || families.contains(&name);
        }
        if keep {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

#[test]
fn a_wall_of_the_spheres_material_fails_the_rigid_walls_checks() {
    let rigid = only(&text(), &["normal"]);
    let soft = rigid.replace("wall = \"rigid\"", "wall = \"same\"");
    let checks = cross(&soft, &rigid);
    let q = by_quantity(&checks);
    // The wall impacts last longer and peak lower; the pair impacts do not see the wall.
    assert_eq!(q["contact_duration"], (8, 4), "{q:?}");
    assert_eq!(q["peak_force"], (8, 4));
    assert_eq!(q["max_overlap"], (8, 4));
    assert_eq!(q["restitution"], (8, 8));
}

#[test]
fn a_wrong_friction_or_an_unclamped_restitution_fails() {
    let oblique = only(&text(), &["oblique"]);
    let rougher = oblique.replace("friction = 0.092", "friction = 0.1");
    let q = by_quantity(&cross(&rougher, &oblique));
    assert_eq!(q["tangential_velocity"].1, 0, "{q:?}");
    assert_eq!(q["spin"].1, 0);
    // A code whose damped force pulls rebounds at the nominal value: judged against the clamped
    // restitution it fails wherever the two differ by more than the tolerance.
    let case = parse(&only(&text(), &["restitution"])).unwrap();
    let mut outcome = case.run(&ProgressBar::hidden()).unwrap();
    for run in &mut outcome.runs {
        let nominal = run.params["nominal_restitution"].as_f64().unwrap();
        let vz = run.series.index("velocity_z").unwrap();
        let v0 = run.series.rows[0][vz];
        run.series.rows.last_mut().unwrap()[vz] = -nominal * v0;
    }
    let checks = case.judge(&outcome).unwrap();
    let failed: Vec<f64> = checks
        .iter()
        .filter(|c| c.quantity == "restitution" && !c.passed)
        .map(|c| c.params["nominal_restitution"].as_f64().unwrap())
        .collect();
    assert_eq!(
        failed,
        vec![0.1, 0.3, 0.5, 0.7, 0.9, 0.1, 0.3, 0.5, 0.7, 0.9],
        "0.98 is within 8e-5 of its clamped value"
    );
}

fn error_of(checks: &[Check], quantity: &str, key: &str, value: &str) -> f64 {
    checks
        .iter()
        .find(|c| {
            c.quantity == quantity && c.params.get(key).map(|v| v.to_string()) == Some(value.to_string())
        })
        .map(|c| c.rel_error.unwrap())
        .unwrap()
}

#[test]
fn the_errors_shrink_at_the_orders_the_tolerances_are_built_on() {
    let base = only(&text(), &["normal", "restitution"]);
    let at = |steps: u32| run(&base.replace("contact_steps = 1000", &format!("contact_steps = {steps}"))).2;
    let (coarse, fine) = (at(500), at(2000));
    // The linear dashpot's force jumps to c v at first touch: first order, π ζ Δt/T.
    let (a, b) = (
        error_of(&coarse, "restitution", "nominal_restitution", "0.1"),
        error_of(&fine, "restitution", "nominal_restitution", "0.1"),
    );
    // The first match is the Hertz–Mindlin run; find the linear one by its law.
    let linear = |checks: &[Check]| {
        checks
            .iter()
            .find(|c| {
                c.quantity == "restitution"
                    && c.params.get("law").is_some_and(|l| l == "linear")
                    && c.params.get("nominal_restitution").is_some_and(|e| e == 0.1)
            })
            .unwrap()
            .rel_error
            .unwrap()
    };
    let (la, lb) = (linear(&coarse), linear(&fine));
    assert!(
        (la / lb - 4.0).abs() < 0.3,
        "linear dashpot: {la:e} at 500 steps, {lb:e} at 2000"
    );
    let zeta = demverify::analytic::impact::LinearImpact::damping_for(0.1);
    assert!(
        (la / (std::f64::consts::PI * zeta / 500.0) - 1.0).abs() < 0.1,
        "{la:e} against π ζ Δt/T"
    );
    assert!(
        a < la && b < lb,
        "the Hertz–Mindlin dashpot rises as δ^(1/4), below the jump"
    );
    // The elastic impact is second order: (π Δt/T)²/24 times about 1.25.
    let (ea, eb) = (
        error_of(&coarse, "contact_duration", "speed_m_s", "3.9"),
        error_of(&fine, "contact_duration", "speed_m_s", "3.9"),
    );
    assert!((ea / eb - 16.0).abs() < 2.0, "elastic duration: {ea:e}, {eb:e}");
    let phase = (std::f64::consts::PI / 500.0).powi(2) / 24.0;
    assert!(ea > 0.5 * phase && ea < 2.0 * phase, "{ea:e} against {phase:e}");
}

#[test]
fn a_series_judged_for_another_run_is_refused() {
    let (case, mut outcome, _) = run(&only(&text(), &["rolling"]));
    outcome.runs[0]
        .params
        .insert("speed_m_s".into(), serde_json::json!(7.0));
    let e = case.judge(&outcome).unwrap_err();
    assert!(e.contains("not a run of this case"), "{e}");
    let spec = case.as_any().downcast_ref::<ImpactSpec>().unwrap();
    assert!(matches!(spec.runs()[0], RunKind::Rolling { .. }));
}

#[test]
fn bad_files_name_the_field_and_the_range() {
    let t = text();
    for (edit, field, says) in [
        (
            t.replace("linear_stiffness = 1e7    # N/m", ""),
            "restitution.linear_stiffness",
            "missing",
        ),
        (
            t.replace("speeds = [0.1, 0.39, 3.9, 20.0]", "speeds = [0.1, 60.0]"),
            "normal.speeds",
            "small-strain",
        ),
        (
            t.replace("contact_steps = 1000", "contact_steps = 10"),
            "numerics.contact_steps",
            "[50, ",
        ),
        (
            t.replace("contact_steps = 1000", "contact_steps = 1000.5"),
            "numerics.contact_steps",
            "whole number",
        ),
        (
            t.replace("incidence_deg = [5.0,", "incidence_deg = [95.0,"),
            "oblique.incidence_deg[0]",
            "89",
        ),
        (
            t.replace("friction = 0.092", "friction = 0.0"),
            "material.friction",
            "never stops slipping",
        ),
        (
            t.replace(
                "partners = [\"wall\", \"sphere\"]",
                "partners = [\"wall\", \"wall\"]",
            ),
            "normal.partners[1]",
            "twice",
        ),
        (only(&t, &[]), "normal", "no family"),
        (
            t.replace("linear_stiffness = 2e5", "linear_stiffness = 1e-3"),
            "bounce.linear_stiffness",
            "static sag",
        ),
        (
            t.replace("bounces = 5", "bounces = 0"),
            "bounce.bounces",
            "1 to 20",
        ),
        (
            t.replace("[numerics]", "[numerics]\nsubsteps = 3"),
            "numerics.substeps",
            "unknown",
        ),
    ] {
        let e = parse(&edit).unwrap_err();
        assert!(e.contains(field) && e.contains(says), "{field}: {e}");
    }
}

#[test]
fn a_heavily_damped_glass_sphere_slides_at_its_friction_cap() {
    // Glass on glass at a nominal e of 0.7: in the first steps of contact the dashpot alone
    // exceeds μN. A contact that held spring and dashpot together at the cap turned its spring
    // forward there and missed the friction impulse by 1–4 %.
    let glass = only(&text(), &["oblique", "spinning"])
        .replace("diameter = 5e-3", "diameter = 2e-2")
        .replace("density = 4000.0", "density = 2500.0")
        .replace("youngs_modulus = 3.8e11", "youngs_modulus = 7e10")
        .replace("poisson_ratio = 0.23", "poisson_ratio = 0.3")
        .replace("friction = 0.092", "friction = 0.3")
        .replace("wall = \"rigid\"", "wall = \"same\"")
        .replace("restitution = 0.98", "restitution = 0.7")
        .replace("contact_steps = 1000", "contact_steps = 400");
    assert_eq!(glass.matches("restitution = 0.7").count(), 2);
    let (_, _, checks) = run(&glass);
    let q = by_quantity(&checks);
    // The runs sliding throughout: 55° to 85° and the four fastest spins.
    assert_eq!(q["tangential_velocity"], (11, 11), "{q:?}");
    assert_eq!(q["spin"], (11, 11));
    for c in checks
        .iter()
        .filter(|c| c.quantity == "spin" || c.quantity == "tangential_velocity")
    {
        let e = ((c.simulated - c.analytic) / c.analytic).abs();
        assert!(e < 2e-4, "{} {:?}: {e:e}", c.quantity, c.params);
    }
}

/// Each family alone is a case: `[spinning]` and `[bounce]` were once refused as "no family".
#[test]
fn each_family_alone_is_a_case() {
    for family in [
        "normal",
        "restitution",
        "oblique",
        "spinning",
        "bounce",
        "rolling",
    ] {
        let text = only(&text(), &[family]);
        assert!(
            text.contains(&format!("[{family}]")),
            "{family} is not in the shipped case"
        );
        parse(&text).unwrap_or_else(|e| panic!("[{family}] alone: {e}"));
    }
    let (_, _, checks) = run(&only(&text(), &["spinning"]));
    assert!(
        !checks.is_empty() && checks.iter().all(|c| c.passed),
        "{checks:?}"
    );
}

/// A damped contact ends when its force vanishes, before its overlap does: at the overlap where the
/// dashpot's pull equals the spring's push. At 100 steps per contact that gap (2ζ/ω for the linear
/// law at e = 0.98) is under a step, and taking the overlap's zero for the end made the linear
/// contact 4.1e-3 long (tolerance 1e-3) and a damped Hertz–Mindlin one 1.3e-3.
#[test]
fn a_damped_contact_ends_where_its_force_vanishes() {
    // Without [rolling]: a rolling sphere at 100 steps per contact is refused (below).
    let families = ["normal", "restitution", "oblique", "spinning", "bounce"];
    let text = only(&text(), &families).replace("contact_steps = 1000", "contact_steps = 100");
    let (_, _, checks) = run(&text);
    let durations: Vec<&Check> = checks
        .iter()
        .filter(|c| c.quantity == "contact_duration")
        .collect();
    assert!(durations.len() >= 12, "{}", durations.len());
    for c in &durations {
        assert!(c.passed, "{:?}: {} vs {}", c.params, c.simulated, c.analytic);
    }
    let linear = durations
        .iter()
        .find(|c| {
            c.params.get("law").is_some_and(|l| l == "linear")
                && c.params.get("nominal_restitution").is_some_and(|e| e == 0.98)
        })
        .expect("the linear law at 0.98");
    assert!(linear.error() < 1e-4, "{linear:?}");
}

/// A rolling run takes a tenth of `contact_steps` per normal period at rest: below 109 steps per
/// contact its step is above the tangential–rotational limit at the resting overlap, and such a
/// file is refused before it runs; at 110 the run is clean. (With the spring advanced by the
/// predicted velocity the limit sat at 128, and near it the runs went erratic: at 90 the slip
/// never reached zero, 110 failed by 1.9 tolerances, 125 passed at 0.63 of it; the half-step
/// velocity leaves 110 at 4e-9 of it.)
#[test]
fn a_rolling_run_above_its_step_limit_is_refused() {
    let rolling = only(&text(), &["rolling"]);
    let err = parse(&rolling.replace("contact_steps = 1000", "contact_steps = 100")).unwrap_err();
    assert!(
        err.contains("numerics.contact_steps")
            && err.contains("≥ 109")
            && err.contains("tangential-rotational"),
        "{err}"
    );
    let (_, _, checks) = run(&rolling.replace("contact_steps = 1000", "contact_steps = 110"));
    assert!(!checks.is_empty());
    for c in &checks {
        assert!(c.passed && c.error() < 1e-6, "{c:?}");
    }
}

/// A soft sphere rolling at 2 m/s, its step set by its slow resting period, would move by 0.061 of
/// its radius a step (|v| + |ω| r reaches 10/7 of its speed once it rolls): the health check
/// stopped it mid-run and the whole case was lost. Such a file is refused before it runs, naming
/// the speed and the step count that resolves it; at that count the run is clean.
#[test]
fn a_run_faster_than_its_steps_resolve_is_refused_before_it_runs() {
    let text = r#"
id = "soft-fast-roll"
kind = "impact"
title = "A rubber-like sphere rolling fast"
reference = "test"
[particle]
diameter = 0.02
density = 1200.0
[material]
youngs_modulus = 1e7
poisson_ratio = 0.45
friction = 0.5
wall = "same"
[rolling]
speeds = [0.05, 2.0]
gravity = 9.81
restitution = 0.1
[numerics]
contact_steps = 300
"#;
    let err = parse(text).unwrap_err();
    assert!(
        err.contains("rolling.speeds") && err.contains("rolling_2ms") && err.contains("≥ 365"),
        "{err}"
    );
    let (_, _, checks) = run(&text.replace("contact_steps = 300", "contact_steps = 365"));
    assert!(!checks.is_empty());
    assert!(checks.iter().all(|c| c.passed), "{checks:?}");
}

/// Five bounces of restitution 0.6 from 2 cm: the run ends a tenth of the drop's fall time past
/// the last apex, by which the sphere has landed again. The first landing is read from the series
/// up to the first apex, so the later contact neither stops the judging nor enters it.
#[test]
fn a_bounce_series_that_ends_in_a_later_contact_is_judged() {
    let text = r#"
id = "bounce-into-contact"
kind = "impact"
title = "Five low bounces"
reference = "test"
[particle]
diameter = 5e-3
density = 4000.0
[material]
youngs_modulus = 3.8e11
poisson_ratio = 0.23
friction = 0.092
[bounce]
height = 0.02
nominal = [0.6]
linear_stiffness = 2e5
bounces = 5
[numerics]
contact_steps = 1000
"#;
    let (_, outcome, checks) = run(text);
    let force = outcome.runs[0].series.column("normal_force").unwrap();
    assert!(*force.last().unwrap() > 0.0, "the series ends in contact");
    let overlap = checks.iter().find(|c| c.quantity == "max_overlap").unwrap();
    assert!(overlap.passed, "{overlap:?}");
    assert_eq!(checks.iter().filter(|c| c.quantity == "apex_height").count(), 5);
    assert!(checks.iter().all(|c| c.passed), "{checks:?}");
}

/// A soft sphere (E = 10 MPa) launched sliding at 0.05 m/s: its tangential spring takes 85 µs to
/// reach the friction cap, and the slide lasts 1.4 % longer than 2 v₀/(7 μ g). The judge's slip time
/// includes that start-up and the run meets it; the rigid slide is beyond the tolerance.
#[test]
fn a_soft_sphere_slides_longer_by_its_springs_start_up() {
    let text = r#"
id = "soft-roll"
kind = "impact"
title = "A soft sphere slides to rolling"
reference = "test"
[particle]
diameter = 0.02
density = 1200.0
[material]
youngs_modulus = 1e7
poisson_ratio = 0.45
friction = 0.8
[rolling]
speeds = [0.05]
gravity = 9.81
restitution = 0.9
[numerics]
contact_steps = 2000
"#;
    let (_, _, checks) = run(text);
    let slip = checks.iter().find(|c| c.quantity == "slip_time").unwrap();
    assert!(slip.passed, "{slip:?}");
    let rigid = 2.0 * 0.05 / (7.0 * 0.8 * 9.81);
    assert!(
        slip.analytic / rigid - 1.0 > 0.01,
        "{} against {rigid}",
        slip.analytic
    );
    assert!(
        (slip.simulated / rigid - 1.0).abs() > 10.0 * slip.tolerance,
        "the rigid slide fails"
    );
    assert!(checks.iter().all(|c| c.passed), "{checks:?}");
}
