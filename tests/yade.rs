//! The exported YADE scripts: written for every run, refused where they cannot run the case, and
//! run through real `yade` and graded (a 50 ms incline). CI installs YADE, so there a missing
//! `yade` fails instead of skipping.

use std::process::Command;

mod common;
use common::results;

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

const INCLINE: &str = "tests/fixtures/yade-incline-short.toml";
const FCC: &str = "tests/fixtures/yade-fcc-small.toml";

fn yade() -> bool {
    common::engine_available("yade", "yade")
}

#[test]
fn export_writes_every_run_s_script_with_the_traps_said() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scripts");
    assert!(common::export("yade", &[INCLINE, FCC], &out).status.success());
    let incline = std::fs::read_to_string(out.join("incline-sphere-short/friction_20deg.py")).unwrap();
    // √2 E for the wall's R = r/2, the betan/betas path, no local damping.
    assert!(incline.contains("young=math.sqrt(2.0) * E"), "{incline}");
    assert!(incline.contains("betan=BETAN, betas=BETAN"));
    assert!(incline.contains("NewtonIntegrator(damping=0.0"));
    assert!(incline.contains("E = 6e10"));
    let fcc = std::fs::read_to_string(out.join("fcc-triaxial-small/axisymmetric_mu0p3.py")).unwrap();
    assert!(fcc.contains("O.periodic = True") && fcc.contains("O.cell.homoDeform = 2"));
    assert!(fcc.contains("b.state.blockedDOFs = 'XYZ'"), "rotations blocked");
    assert!(fcc.contains("O.cell.velGrad = Matrix3(u, 0, 0, 0, u, 0, 0, 0, rz)"));
    for case in ["incline-sphere-short", "fcc-triaxial-small"] {
        assert!(out.join(case).join("submission.toml").is_file());
    }
    let script = std::fs::read_to_string(out.join("run-all.sh")).unwrap();
    assert!(script.contains("run incline-sphere-short friction_10deg.py"));
    assert!(script.contains("run fcc-triaxial-small axisymmetric_mu0p3.py"));
    assert!(script.contains("-n -x"));
}

#[test]
fn a_case_the_scripts_cannot_run_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    for (case, why) in [
        ("cases/incline-disk-kebray1995.toml", "2D disk"),
        ("cases/impact-chung-ooi2011.toml", "no YADE script"),
        ("cases/fcc-walls-otsubo2016.toml", "walls-z"),
        ("cases/fcc-truetriaxial-barreto2009.toml", "axisymmetric only"),
    ] {
        let out = dir.path().join("x");
        let o = common::export("yade", &[case], &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(case) && err.contains(why), "{err}");
        assert!(!out.exists(), "nothing written");
    }
}

#[test]
fn yade_runs_the_exported_incline_and_it_passes() {
    if !yade() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("yade", &[INCLINE], &out);
    assert_eq!(r["code"]["name"], "YADE");
    // The scripts, logs and series are kept in the report.
    for f in ["friction_10deg.py", "friction_10deg.log", "friction_10deg.csv"] {
        assert!(out.join("yade/incline-sphere-short").join(f).is_file(), "{f}");
    }
}

/// The FCC cell in YADE: its peak is the exact one and the servo holds p0, but YADE's incremental
/// tangential spring leaves the path before the peak off the case's (see the README): those two
/// checks fail, and only those.
#[test]
fn yade_runs_the_exported_fcc_cell_to_the_exact_peak() {
    if !yade() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let (code, text) = common::run_engine("yade", &[FCC], &out);
    let r = results(&out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    let passed = |q: &str| {
        checks
            .iter()
            .find(|c| c["quantity"] == q)
            .unwrap_or_else(|| panic!("no {q}: {text}"))["passed"]
            == true
    };
    for q in [
        "peak_stress_ratio",
        "peak_stress_ratio_corrected",
        "peak_stress_ratio_exact",
        "servo_stress_error",
    ] {
        assert!(passed(q), "{q}: {text}");
    }
    for q in ["stress_ratio_path_exact", "stress_strain_driven"] {
        assert!(
            !passed(q),
            "{q} passes now: the README's YADE section is out of date"
        );
    }
    assert_eq!(code, Some(1), "{text}");
    assert!(out
        .join("yade/fcc-triaxial-small/axisymmetric_mu0p3.csv")
        .is_file());
}

#[test]
fn run_engine_without_yade_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = demverify()
        .args(["run", "--engine", "yade", INCLINE, "--out"])
        .arg(dir.path().join("r"))
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("apt-get install yade"), "{err}");
}
