//! The exported LIGGGHTS decks: written for every run, refused where they cannot run the case, and
//! run through real `liggghts` and graded (a short incline, a small FCC cell on 1 and 2 MPI ranks). CI installs LIGGGHTS, so there a
//! missing `liggghts` fails instead of skipping.

use std::process::Command;

mod common;
use common::on_path;

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

const INCLINE: &str = "tests/fixtures/lammps-incline-short.toml";
const FCC: &str = "tests/fixtures/lammps-fcc-small.toml";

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
fn a_case_the_decks_cannot_run_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (case, why) in [
        ("cases/incline-disk-kebray1995.toml", "2D disk"),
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
