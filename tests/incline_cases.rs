//! The incline case files run on our engine: every check of the case passes, and the engine
//! reaches the accuracy it is held to (tighter than the case files, which also grade other codes).

use std::path::Path;

use demverify::cases::{self, incline::InclineSpec};
use demverify::check::Check;

use indicatif::ProgressBar;

mod common;
use common::{failures, run_case};

fn friction(c: &Check) -> f64 {
    c.params["friction_deg"].as_f64().unwrap()
}

#[test]
fn sphere_case_passes_and_meets_the_engine_targets() {
    let (spec, checks) = run_case("cases/incline-sphere-artigaut2019.toml");
    assert!(failures(&checks).is_empty(), "{:#?}", failures(&checks));
    let spec = spec
        .as_any()
        .downcast_ref::<InclineSpec>()
        .expect("an incline case");
    let phi_l = spec.analytic(0.0).limiting_friction_angle().to_degrees();
    for c in &checks {
        let err = c.error();
        match c.quantity.as_str() {
            // Released just touching: against the rigid body, every φ at least 1° from φ_L.
            "rotation_at_end" if (friction(c) - phi_l).abs() >= 1.0 => assert!(err < 1e-7, "{c:?}"),
            "torque_plateau" => assert!(err < 1e-8, "{c:?}"),
            "transition_friction_deg" => assert!(err < 0.05, "{c:?}"),
            _ => {}
        }
    }
    assert!(checks.iter().any(|c| c.quantity == "transition_friction_deg"));
    assert_eq!(
        checks.iter().filter(|c| c.quantity == "rotation_at_end").count(),
        7
    );
}

#[test]
fn from_the_static_overlap_sliding_lags_by_the_friction_rise_and_the_closed_form_has_it() {
    // The same sphere released at the static overlap: the unloaded tangential spring takes about a
    // microsecond to reach μN, which the rigid body does not, and the compliant solution does.
    let text = std::fs::read_to_string("cases/incline-sphere-artigaut2019.toml")
        .unwrap()
        .replace(
            "initial_state = \"touching\"",
            "initial_state = \"static-overlap\"",
        )
        .replace(
            "friction_deg = [5.0, 10.0, 15.0, 17.0, 20.0, 25.0, 30.0]",
            "friction_deg = [0.0, 5.0, 10.0, 25.0]",
        );
    let spec = cases::parse(Path::new("static.toml"), &text).unwrap();
    let outcome = spec.run(&ProgressBar::hidden()).unwrap();
    let checks = spec.judge(&outcome).unwrap();
    assert!(failures(&checks).is_empty(), "{:#?}", failures(&checks));
    for c in &checks {
        match c.quantity.as_str() {
            "rotation_at_end" if friction(c) > 0.0 && friction(c) < 15.0 => {
                assert!(c.error() > 1e-6 && c.error() < 2e-5, "{c:?}")
            }
            // Frictionless: no torque, so exactly no turn (the closed form once left round-off
            // there, 1.8e-23 rad, and failed an exact zero by 100 %).
            "rotation_at_end_compliant" | "angular_velocity_at_end_compliant" if friction(c) == 0.0 => {
                assert!(c.analytic == 0.0 && c.simulated == 0.0, "{c:?}")
            }
            "rotation_at_end_compliant" => assert!(c.error() < 1e-7, "{c:?}"),
            _ => {}
        }
    }
    assert_eq!(
        checks
            .iter()
            .filter(|c| c.quantity == "rotation_at_end_compliant")
            .count(),
        4
    );
}

#[test]
fn disk_case_passes_and_finds_the_corrected_transition() {
    let (_, checks) = run_case("cases/incline-disk-kebray1995.toml");
    assert!(failures(&checks).is_empty(), "{:#?}", failures(&checks));
    let found = checks
        .iter()
        .find(|c| c.quantity == "transition_friction_deg")
        .unwrap();
    // The seed's eq. (2.1) gives 14.51°; the simulation must land near 18.43° and far from it.
    assert!((found.simulated - 18.435).abs() < 0.05);
    assert!((found.simulated - 14.51).abs() > 3.0);
}

/// An undamped glass sphere released touching a 60° plane: its normal force rings between 0 and
/// 2 m g cos β for the whole run, so the sliding torque μ N rings with it. The plateau is the
/// window's time mean from the angular impulse; the plain mean of the samples, which alias at the
/// output interval, was 1.3 % low at φ = 10° and 20° (a tolerance of 1e-3).
#[test]
fn an_undamped_sphere_s_ringing_torque_is_averaged_over_time() {
    let text = r#"
id = "undamped-glass"
kind = "incline"
title = "Undamped glass sphere on a 60 degree plane"
reference = "test"

[particle]
shape = "sphere"
diameter = 0.002
density = 2500.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 7e10
poisson_ratio = 0.25
restitution = 1.0

[incline]
angle_deg = 60.0
friction_deg = [10.0, 20.0]
duration = 0.05

[numerics]
rayleigh_fraction = 0.2
"#;
    let case = cases::parse(Path::new("undamped-glass.toml"), text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    let torques: Vec<&Check> = checks.iter().filter(|c| c.quantity == "torque_plateau").collect();
    assert_eq!(torques.len(), 2);
    for c in torques {
        // Both sliding (φ_L = 26.3°): what is left is the ringing of the window's last periods.
        assert!(c.passed && c.error() < 1e-4, "{c:?}");
    }
}

/// At β = 0.1° the sphere's transition is at 0.0286°: the default 0.05° tolerance could not
/// fail, so it is refused with its field and bound; a tolerance under half the angle is taken, and
/// the search brackets to 0.4 of it.
#[test]
fn a_transition_tolerance_wider_than_half_the_transition_is_refused() {
    let shipped = std::fs::read_to_string("cases/incline-sphere-artigaut2019.toml").unwrap();
    let flat = shipped.replace("angle_deg = 45.0", "angle_deg = 0.1").replace(
        "friction_deg = [5.0, 10.0, 15.0, 17.0, 20.0, 25.0, 30.0]",
        "friction_deg = [0.01, 0.05]",
    );
    assert!(flat.contains("angle_deg = 0.1") && flat.contains("[0.01, 0.05]"));
    let refused = match cases::parse(Path::new("flat.toml"), &flat) {
        Ok(_) => panic!("a 0.05° tolerance on a 0.0286° transition was accepted"),
        Err(e) => e.to_string(),
    };
    assert!(
        refused.contains("tolerances.transition_friction_deg") && refused.contains("0.0142857"),
        "{refused}"
    );
    let tight = format!(
        "{flat}\n[tolerances]\ntransition_friction_deg = {{ value = 0.01, reason = \"β = 0.1°\" }}\n"
    );
    let case = cases::parse(Path::new("flat.toml"), &tight).unwrap();
    let spec = case.as_any().downcast_ref::<InclineSpec>().unwrap();
    assert!((spec.transition_resolution() - 0.004).abs() < 1e-15);
}

/// A soft rubber sphere (E = 1 MPa, e = 0.9, 50 mm) on a 20° plane, at `rayleigh_fraction` of
/// the Rayleigh step: its tangential spring needs milliseconds to rise, a step is a sixth of its
/// period at 0.1.
fn rubber(initial_state: &str, friction_deg: &str, rayleigh_fraction: f64) -> Vec<Check> {
    rubber_with(initial_state, friction_deg, rayleigh_fraction, 0.9)
}

fn rubber_with(
    initial_state: &str,
    friction_deg: &str,
    rayleigh_fraction: f64,
    restitution: f64,
) -> Vec<Check> {
    let text = format!(
        r#"
id = "rubber"
kind = "incline"
title = "Soft rubber sphere on a 20 degree plane"
reference = "test"

[particle]
shape = "sphere"
diameter = 0.05
density = 1100.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 1e6
poisson_ratio = 0.45
restitution = {restitution}

[incline]
angle_deg = 20.0
friction_deg = {friction_deg}
duration = 0.5
initial_state = "{initial_state}"

[numerics]
rayleigh_fraction = {rayleigh_fraction}
"#
    );
    let spec = cases::parse(Path::new("rubber.toml"), &text).unwrap();
    let outcome = spec.run(&ProgressBar::hidden()).unwrap();
    spec.judge(&outcome).unwrap()
}

fn compliant_rotation(checks: &[Check], phi: f64) -> &Check {
    checks
        .iter()
        .find(|c| c.quantity == "rotation_at_end_compliant" && friction(c) == phi)
        .expect("a compliant rotation check")
}

/// The wall contact's spring advances by the half-step velocity, the bodies' own drift: the soft
/// sphere meets its compliant start-up at second order, and the rigid checks admit that start-up. Advanced by the velocity predicted for
/// the dashpots, it ran ahead by v_t Δt/2 and θ converged at first order: 6.3e-4 and 6.9e-4 at
/// 2° and 5° at 0.1 of the Rayleigh step, halving with the step.
#[test]
fn a_soft_damped_sphere_meets_its_compliant_start_up_at_second_order() {
    let coarse = rubber("static-overlap", "[2.0, 5.0, 1e-3]", 0.1);
    let fine = rubber("static-overlap", "[5.0]", 0.05);
    for c in coarse
        .iter()
        .chain(&fine)
        .filter(|c| c.quantity.ends_with("_compliant"))
    {
        assert!(c.passed, "{c:#?}");
    }
    // The first-order spring's errors would fail: by 1.9 tolerances at 2° (where the estimate of
    // the kink at the cap is 20 times the error) and by 4 at 5°.
    for (phi, first_order, margin) in [(2.0, 6.3e-4, 1.5), (5.0, 6.9e-4, 3.0)] {
        let c = compliant_rotation(&coarse, phi);
        assert!(c.error() < 2e-5, "{c:?}");
        assert!(first_order > margin * c.tolerance, "{c:?}");
    }
    // Against the rigid body a correct code lags by its start-up, about 2 lag/t_end of θ (5.4e-3
    // and 9.6e-3 here, which failed a tolerance of 1e-3): the closed form's departure is admitted
    // on top of the field, and nothing more.
    for c in coarse
        .iter()
        .filter(|c| c.quantity == "rotation_at_end" && friction(c) > 0.01)
    {
        let lag = compliant_rotation(&coarse, friction(c)).params["startup_lag_s"]
            .as_f64()
            .unwrap();
        assert!(c.passed, "{c:?}");
        let admitted = c.tolerance - 1e-3;
        assert!((admitted / (2.0 * lag / 0.5) - 1.0).abs() < 0.05, "{c:?}");
        assert!(c.error() > 0.9 * admitted, "{c:?}");
    }
    let (a, b) = (compliant_rotation(&coarse, 5.0), compliant_rotation(&fine, 5.0));
    assert!(
        a.error() / b.error() > 1.4 && b.tolerance < 0.3 * a.tolerance,
        "{a:?} {b:?}"
    );
    // A cap reached within the first step misses the first half kick's friction impulse, Δt/(2t)
    // of ω: stated, not an estimate of the kink that blows up for a tiny cap.
    let tiny = coarse
        .iter()
        .find(|c| c.quantity == "angular_velocity_at_end_compliant" && friction(c) == 1e-3)
        .unwrap();
    let half_kick = 0.5 * 0.1 * 4.669430367144766e-3 / 0.5;
    assert!((tiny.error() / half_kick - 1.0).abs() < 0.05, "{tiny:?}");
    // The same impulse is 2Δt/(2t) of θ, the largest of the three, allowed four times.
    assert!(tiny.tolerance < 10.0 * half_kick, "{tiny:?}");
}

/// Released touching, the lightly damped soft contact rings for the whole run (its normal
/// momentum decays over 0.15 s). The plateau is I times the least-squares slope of ω over the
/// window; the difference quotient I Δω/Δt took the normal momentum held at the window's ends
/// whole and read the sliding torque 0.9 % low (tolerance 1e-3), at 2° and 5° alike.
#[test]
fn a_ringing_soft_contact_s_torque_is_the_slope_of_its_spin() {
    let checks = rubber("touching", "[2.0, 5.0, 30.0]", 0.1);
    let plateaus: Vec<&Check> = checks.iter().filter(|c| c.quantity == "torque_plateau").collect();
    assert_eq!(plateaus.len(), 3);
    for c in plateaus {
        assert!(c.passed && c.error() < 5e-4, "{c:?}");
    }
}

fn note(c: &Check) -> Option<&str> {
    c.detail.as_ref()?.get("note")?.as_str()
}

/// Released touching, a soft contact rings as it settles, and where that fails a rigid check the
/// check says why. Rolling at 10° (φ_L = 5.94°), the lightly damped rubber's normal force dips
/// under the rolling need (0.59 of m g cos β) until about 0.13 s, and the contact slips: θ is
/// 3.6e-3 short. Undamped, the sliding body's normal momentum never settles, and ∫N dt misses it
/// by up to m V/(N t) of ω, and the friction lags its rising cap at first: ω is 1.8e-3 off at 2°,
/// estimated at up to 1.5e-2 (an upper estimate). Checks that pass carry no note.
#[test]
fn a_ringing_release_says_why_its_rigid_checks_fail() {
    let damped = rubber("touching", "[10.0]", 0.1);
    let rotation = damped.iter().find(|c| c.quantity == "rotation_at_end").unwrap();
    assert!(!rotation.passed, "{rotation:?}");
    let text = note(rotation).expect("a note");
    assert!(
        text.contains("0.59 of m g cos β") && text.contains("until about 0.13 s"),
        "{text}"
    );
    let undamped = rubber_with("touching", "[2.0]", 0.1, 1.0);
    let spin = undamped
        .iter()
        .find(|c| c.quantity == "angular_velocity_at_end")
        .unwrap();
    assert!(!spin.passed, "{spin:?}");
    assert!(note(spin).unwrap().contains("never decays"), "{spin:?}");
    let estimate = spin.detail.as_ref().unwrap()["elastic_cost"].as_f64().unwrap();
    assert!(
        estimate > spin.error() && estimate < 10.0 * spin.error(),
        "{estimate} {spin:?}"
    );
    for c in damped.iter().chain(&undamped).filter(|c| c.passed) {
        assert!(note(c).is_none(), "{c:?}");
    }
}

/// An undamped tangential spring (e = 1) released at the static overlap: its roots' real part is
/// −0, and −40/0 = −∞ once skipped the search for the cap, so the sliding runs had no compliant
/// solution and a rolling run whose ring overshoots the cap kept one that does not apply. The
/// sliding runs (2°, 5°) and the rolling run that stays stuck (30°) meet their solution; the one
/// whose ring reaches the cap (10°: twice the rolling need is 1.18 of μN) has none.
#[test]
fn an_undamped_spring_released_at_the_static_overlap_has_its_start_up() {
    let checks = rubber_with("static-overlap", "[2.0, 5.0, 10.0, 30.0]", 0.1, 1.0);
    for phi in [2.0, 5.0, 10.0, 30.0] {
        let compliant: Vec<&Check> = checks
            .iter()
            .filter(|c| c.quantity.ends_with("_compliant") && friction(c) == phi)
            .collect();
        assert_eq!(compliant.len(), if phi == 10.0 { 0 } else { 3 }, "{phi}");
        for c in compliant {
            assert!(c.passed, "{c:?}");
        }
    }
}
