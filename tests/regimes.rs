//! Regimes from the contact's state: an undamped soft disk, whose kinematic slip never settles,
//! still finds its transition; a search without both regimes says so instead of a value.

mod common;

use std::path::Path;

use demverify::cases;
use demverify::grade;
use indicatif::ProgressBar;

const SOFT: &str = "tests/fixtures/incline-disk-soft-undamped.toml";

#[test]
fn an_undamped_soft_disk_finds_its_transition_from_the_contact() {
    let file = cases::load(Path::new(SOFT)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let found = outcome.scalar("transition_friction_deg").unwrap();
    let limit = (30f64.to_radians().tan() / 3.0).atan().to_degrees();
    assert!((found.value - limit).abs() < 0.05, "{} vs {limit}", found.value);
    for run in &outcome.runs {
        let phi = run.params["friction_deg"].as_f64().unwrap();
        let sticking = run.summary["sticking_fraction"].as_f64().unwrap();
        if phi > limit {
            // Above φ_L the contact sticks at times and slips while N passes through zero.
            assert_eq!(run.summary["regime"], "rolling", "φ = {phi}");
            assert!(sticking > 0.0 && sticking < 1.0, "φ = {phi}: {sticking}");
        } else {
            assert_eq!(run.summary["regime"], "sliding", "φ = {phi}");
            assert_eq!(sticking, 0.0);
        }
        // The kinematic slip ratio, which the regimes were once read from, never settles here.
        assert!(
            run.summary["slip_ratio_at_end"].as_f64().unwrap().abs() > 1e-3,
            "φ = {phi}"
        );
    }
    let checks = file.spec.judge(&outcome).unwrap();
    let transition = checks
        .iter()
        .find(|c| c.quantity == "transition_friction_deg")
        .unwrap();
    assert!(transition.passed, "{transition:#?}");
    // The rigid checks fail, and say why: the undamped contact, estimated from the case.
    for c in checks.iter().filter(|c| c.quantity == "angular_velocity_at_end") {
        assert!(!c.passed, "{c:#?}");
        let v = demverify::report::verdict(c, "ω at the end");
        assert!(
            v.contains("undamped contact") && !v.contains("does not reproduce"),
            "{v}"
        );
        // Sliding: the estimate is an upper bound on what the run shows.
        if let Some(cost) = c.detail.as_ref().unwrap()["elastic_cost"].as_f64() {
            assert!(c.rel_error.unwrap() <= cost, "{c:#?}");
        }
    }
}

/// The undamped contact's exact motion (normal force 1 − cos ω_n t, the friction elastic or at
/// its cap, in closed form phase by phase) is what such a run measures the integrator against:
/// the `*_compliant` checks pass at velocity Verlet's (ω Δt)²/24, and a friction one step off
/// (what a first-order spring update does) fails them.
#[test]
fn an_undamped_soft_disk_meets_its_exact_motion() {
    let file = cases::load(Path::new(SOFT)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let checks = file.spec.judge(&outcome).unwrap();
    let compliant: Vec<_> = checks
        .iter()
        .filter(|c| c.quantity.ends_with("_compliant"))
        .collect();
    // Three per run, every run: sliding and rolling with intermittent slip alike.
    assert_eq!(compliant.len(), 3 * outcome.runs.len());
    // ω_n = √(1e8/8325.0), Ω = √(3e7/8325.0), Δt = 2e-5: 2 ((ω_n Δt)² + (Ω Δt)²)/24 + 1e-10.
    let mass = 2650.0 * std::f64::consts::PI;
    let expected = 2.0 * (1e8 / mass + 3e7 / mass) * 4e-10 / 24.0 + 1e-10;
    for c in &compliant {
        assert!(c.passed, "{c:#?}");
        assert!((c.tolerance / expected - 1.0).abs() < 1e-12, "{c:#?}");
        assert!(c.basis.contains("(ω Δt)²/24"), "{}", c.basis);
    }
    // Worst measured: ω at 5°, 10.8° and 10°, about 0.37 of the estimate, 0.18 of the tolerance.
    let worst = compliant
        .iter()
        .map(|c| c.rel_error.unwrap() / c.tolerance)
        .fold(0.0, f64::max);
    assert!(worst > 0.03 && worst < 0.3, "{worst}");

    // The same runs with the friction acting one step early: ω and θ gain Δt/t and 2Δt/t.
    let mut early = outcome.clone();
    for run in &mut early.runs {
        let t_end = run.series.column("time").unwrap().last().copied().unwrap();
        let lead = 2e-5 / t_end;
        for (name, factor) in [("angular_velocity", 1.0 + lead), ("rotation", 1.0 + 2.0 * lead)] {
            let col = run.series.columns.iter().position(|c| c.name == name).unwrap();
            for row in &mut run.series.rows {
                row[col] *= factor;
            }
        }
    }
    let checks = file.spec.judge(&early).unwrap();
    for c in checks.iter().filter(|c| {
        c.quantity == "angular_velocity_at_end_compliant" || c.quantity == "rotation_at_end_compliant"
    }) {
        assert!(!c.passed, "{c:#?}");
    }
}

/// A damped contact's checks carry no such note.
#[test]
fn a_damped_disk_has_no_elastic_note() {
    let (_, checks) = common::run_case("cases/incline-disk-kebray1995.toml");
    assert!(checks
        .iter()
        .all(|c| c.detail.as_ref().is_none_or(|d| d.get("note").is_none())));
}

/// A submitted sweep that only ever slides bounds no transition: no value, and the sentence.
#[test]
fn a_sweep_of_one_regime_reports_no_transition() {
    let text = std::fs::read_to_string(SOFT).unwrap().replace(
        "friction_deg = [5.0, 10.0, 10.8, 10.95, 15.0, 20.0, 25.0]",
        "friction_deg = [5.0, 10.0]",
    );
    let dir = tempfile::tempdir().unwrap();
    let case_path = dir.path().join("case.toml");
    std::fs::write(&case_path, text).unwrap();
    let file = cases::load(&case_path).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let results = dir.path().join("results");
    std::fs::create_dir(&results).unwrap();
    for r in &outcome.runs {
        std::fs::write(results.join(format!("{}.csv", r.label)), r.series.to_csv()).unwrap();
    }
    // Another code's submission: no transition search of its own.
    std::fs::write(
        results.join(grade::SUBMISSION),
        "[code]\nname = \"other\"\nversion = \"1\"\n",
    )
    .unwrap();
    let (_, graded) = grade::outcome(file.spec.as_ref(), &case_path, &results).unwrap();
    let bracket = graded.scalar("transition_friction_bracket_deg").unwrap();
    assert!(bracket.value.is_nan() && bracket.uncertainty.is_none());
    assert_eq!(
        bracket.detail["finding"],
        "no transition within [0°, 30°]: every run slid"
    );

    // The same sentence is a search's failed check, never a bound printed as a value.
    let mut ours = outcome.clone();
    let scalar = ours
        .scalars
        .iter_mut()
        .find(|s| s.quantity == "transition_friction_deg")
        .unwrap();
    scalar.value = f64::NAN;
    scalar.uncertainty = None;
    scalar.detail["finding"] = "no transition within [0°, 30°]: every run slid".into();
    let checks = file.spec.judge(&ours).unwrap();
    let check = checks
        .iter()
        .find(|c| c.quantity == "transition_friction_deg")
        .unwrap();
    assert!(!check.passed);
    assert_eq!(
        demverify::report::verdict(check, "the transition"),
        "Fails: no transition within [0°, 30°]: every run slid."
    );
}
