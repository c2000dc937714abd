//! The exported LIGGGHTS decks: written for every run, refused where they cannot run the case, and
//! run through real `liggghts` and graded (a short incline of the sphere and of the 2D disk, a small
//! FCC cell on 1 and 2 MPI ranks). CI installs LIGGGHTS, so there a missing `liggghts` fails
//! instead of skipping.

use std::process::Command;

mod common;
use common::on_path;

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

const INCLINE: &str = "tests/fixtures/lammps-incline-short.toml";
const FCC: &str = "tests/fixtures/lammps-fcc-small.toml";
/// Ke & Bray's disk for 0.2 s, sliding at 15° and rolling at 30°.
const DISK: &str = "tests/fixtures/incline-disk-engines-short.toml";
/// The same for 10° and 30°: at 10° the code's cap rule shows (see the README).
const DISK_10: &str = "tests/fixtures/lammps-incline-disk-short.toml";

fn liggghts() -> bool {
    common::engine_available("liggghts", "liggghts")
}

#[test]
fn export_writes_every_run_s_deck_with_the_traps_said() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    assert!(common::export("liggghts", &[INCLINE, FCC], &out).status.success());
    let incline = std::fs::read_to_string(out.join("incline-sphere-short/friction_20deg.in")).unwrap();
    assert!(incline.contains("hard_particles yes\n"), "{incline}");
    assert!(incline.contains("youngsModulus peratomtype 6e10\n"));
    assert!(incline.contains("coefficientRestitution peratomtypepair 1 5.1e-2\n"));
    assert!(incline.contains("primitive type 1 zplane 0.0 limitForce on\n"));
    // The step-0 row, and the fix appending rather than truncating.
    assert!(incline.contains("run 0\n"));
    assert!(incline.contains("append friction_20deg.txt screen no\nrun 200000\n"));
    let fcc = std::fs::read_to_string(out.join("fcc-triaxial-small/axisymmetric_mu0p3.in")).unwrap();
    assert!(fcc.contains("remap v\n") && !fcc.contains("remap x\n"));
    assert!(fcc.contains("fix move all nve\n"), "rotations blocked");
    assert!(fcc.contains("fix kick all addforce"));
    assert!(fcc.contains("compute p all pressure temp virial\n"));
    assert!(fcc.contains("region box block 0 4 0 4 0 2 units lattice\n"));
    // No fix halt in LIGGGHTS: runs of one sample, each followed by the catch.
    assert!(!fcc.contains("all halt") && !fcc.contains("elapsed>"));
    assert!(fcc.contains("pre no post no\n"));
    for case in ["incline-sphere-short", "fcc-triaxial-small"] {
        assert!(out.join(case).join("submission.toml").is_file());
    }
    let script = std::fs::read_to_string(out.join("run-all.sh")).unwrap();
    assert!(script.contains("LIGGGHTS=${LIGGGHTS:-liggghts}"), "{script}");
    assert!(script.contains("run incline-sphere-short friction_10deg.in"));
    assert!(script.contains("run fcc-triaxial-small axisymmetric_mu0p3.in"));
}

#[test]
fn the_disk_case_exports_a_2d_deck_per_friction_angle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    let o = common::export("liggghts", &["cases/incline-disk-kebray1995.toml"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for phi in ["5", "10", "15", "18", "19", "20", "25", "30"] {
        let deck = std::fs::read_to_string(out.join(format!("incline-disk-kebray1995/friction_{phi}deg.in")))
            .unwrap();
        assert!(deck.contains("dimension 2\n") && deck.contains("fix flat all enforce2d\n"));
        // LIGGGHTS' own 2D rules: set density is ρ π r², nve/sphere ½ m r² (no density/disc, no disc).
        assert!(deck.contains("density 2.65e3\n") && deck.contains("fix move all nve/sphere\n"));
        assert!(
            deck.contains("model hooke/stiffness tangential history primitive type 1 yplane 0.0 absolute_damping on limitForce on\n"),
            "{deck}"
        );
    }
    let submission = std::fs::read_to_string(out.join("incline-disk-kebray1995/submission.toml")).unwrap();
    assert!(submission.contains("unit = \"N m/m\""), "{submission}");
}

#[test]
fn a_case_the_decks_cannot_run_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (case, why) in [
        ("cases/fcc-walls-otsubo2016.toml", "walls-z"),
        ("cases/fcc-truetriaxial-barreto2009.toml", "elastic one"),
    ] {
        let out = dir.path().join("x");
        let o = common::export("liggghts", &[case], &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(case) && err.contains(why), "{err}");
        assert!(!out.exists(), "nothing written");
    }
}

#[test]
fn liggghts_runs_the_exported_decks_and_they_pass() {
    if !liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("liggghts", &[INCLINE, FCC], &out);
    assert!(r["code"]["name"] == "LIGGGHTS");
    assert!(
        r["code"]["version"].as_str().unwrap().contains("3.8"),
        "{}",
        r["code"]
    );
    assert!(out
        .join("liggghts/incline-sphere-short/friction_10deg.log")
        .is_file());
    let fcc = r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "fcc-triaxial-small")
        .unwrap();
    let quantities: Vec<&str> = fcc["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["quantity"].as_str().unwrap())
        .collect();
    for q in [
        "peak_stress_ratio_exact",
        "stress_strain_driven",
        "servo_stress_error",
    ] {
        assert!(quantities.contains(&q), "{quantities:?}");
    }
    let peak = |case: &serde_json::Value| {
        case["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["quantity"] == "peak_stress_ratio_exact")
            .unwrap()["simulated"]
            .as_f64()
            .unwrap()
    };
    if on_path("mpirun") {
        // Two ranks grade the same as one, to round-off.
        let out2 = dir.path().join("report2");
        let r2 = common::run_engine_passing("liggghts", &["--np", "2", FCC], &out2);
        let (one, two) = (peak(fcc), peak(&r2["cases"][0]));
        assert!((one / two - 1.0).abs() < 1e-10, "{one} {two}");
    }
}

#[test]
fn liggghts_runs_the_exported_disk_decks_and_they_pass() {
    if !liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("liggghts", &[DISK], &out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    // Five checks per friction angle, each passing: θ, ω and v at the end, the torque, the slip.
    assert_eq!(checks.len(), 10, "{checks:?}");
    assert!(checks.iter().all(|c| c["passed"] == true));
    assert!(out
        .join("liggghts/incline-disk-engines-short/friction_30deg.in")
        .is_file());
}

/// LIGGGHTS caps the tangential spring alone and, below the cap, adds the dashpot beyond it (the
/// case caps the two together): released from touching at 10°, the disk gains a fixed friction
/// impulse in its first contact periods, and ω(0.2 s) ends 5.9e-3 high (1.2e-3 at 1 s). The
/// rolling run at 30° and the sliding torque pass; the README gives the numbers.
#[test]
fn liggghts_s_cap_rule_puts_the_disk_s_spin_high_at_10_degrees() {
    if !liggghts() {
        return;
    }
    common::assert_spring_only_cap_at_10_degrees("liggghts", DISK_10, "LIGGGHTS");
}

#[test]
fn run_engine_without_liggghts_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = demverify()
        .args(["run", "--engine", "liggghts", INCLINE, "--out"])
        .arg(dir.path().join("r"))
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("apt-get install liggghts"), "{err}");
}
