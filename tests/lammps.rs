//! The exported LAMMPS decks: written for every run, refused where they cannot run the case, and
//! run through real `lmp` and graded (a short incline of the sphere and of the 2D disk, a small FCC
//! cell on 1 and 2 MPI ranks, and a small one in plane strain and true triaxial). CI installs
//! LAMMPS, so there a missing `lmp` fails instead of skipping.

use std::process::Command;

mod common;
use common::{on_path, results};

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

const INCLINE: &str = "tests/fixtures/lammps-incline-short.toml";
const FCC: &str = "tests/fixtures/lammps-fcc-small.toml";
/// Barreto's material on 64 spheres: a plane-strain run and a true-triaxial one at b = 0.1, μ = 0.3.
const FCC_MODES: &str = "tests/fixtures/fcc-modes-small.toml";
/// Ke & Bray's disk for 0.2 s, one sliding and one rolling friction angle.
const DISK: &str = "tests/fixtures/lammps-incline-disk-short.toml";
/// The same springs on a sphere: the linear contact on the 3D deck.
const SPHERE_LINEAR: &str = "tests/fixtures/lammps-incline-sphere-linear-short.toml";

fn lammps() -> bool {
    common::engine_available("lmp", "lammps")
}

#[test]
fn export_writes_every_run_s_deck_with_the_traps_said() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    assert!(common::export("lammps", &[INCLINE, FCC], &out).status.success());
    let incline = std::fs::read_to_string(out.join("incline-sphere-short/friction_20deg.in")).unwrap();
    // The wall's E/(1 + ν) = 5e10 Pa, 8 G* explicitly, the solved tsuji argument.
    assert!(
        incline.contains("wall/gran granular hertz/material 5e10 -5.36"),
        "{incline}"
    );
    assert!(incline.contains("tangential mindlin 5.5555555555555"));
    assert!(incline.contains("damping tsuji limit_damping"));
    let fcc = std::fs::read_to_string(out.join("fcc-triaxial-small/axisymmetric_mu0p3.in")).unwrap();
    assert!(fcc.contains("remap v") && !fcc.contains("remap x\n"));
    assert!(fcc.contains("fix move all nve\n"), "rotations blocked");
    assert!(fcc.contains("fix kick all addforce"));
    for case in ["incline-sphere-short", "fcc-triaxial-small"] {
        assert!(out.join(case).join("submission.toml").is_file());
    }
    let script = std::fs::read_to_string(out.join("run-all.sh")).unwrap();
    assert!(script.contains("run incline-sphere-short friction_10deg.in"));
    assert!(script.contains("run fcc-triaxial-small axisymmetric_mu0p3.in"));
}

#[test]
fn the_disk_case_exports_a_2d_deck_per_friction_angle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    let case = "cases/incline-disk-kebray1995.toml";
    let o = common::export("lammps", &[case], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for phi in ["5", "10", "15", "18", "19", "20", "25", "30"] {
        let deck = std::fs::read_to_string(out.join(format!("incline-disk-kebray1995/friction_{phi}deg.in")))
            .unwrap();
        assert!(deck.contains("dimension 2\n") && deck.contains("fix move all nve/sphere disc\n"));
        assert!(deck.contains("density/disc") && deck.contains("fix flat all enforce2d\n"));
        assert!(
            deck.contains("wall/gran granular hooke 1e10 2.75545145115199"),
            "{deck}"
        );
    }
    let submission = std::fs::read_to_string(out.join("incline-disk-kebray1995/submission.toml")).unwrap();
    assert!(submission.contains("unit = \"N m/m\""), "{submission}");
}

#[test]
fn a_case_the_decks_cannot_run_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    // The wall-bounded column (the plane-strain and true-triaxial modes are written).
    let (case, why) = ("cases/fcc-walls-otsubo2016.toml", "walls-z");
    let out = dir.path().join("x");
    let o = common::export("lammps", &[case], &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(case) && err.contains(why), "{err}");
    assert!(!out.exists(), "nothing written");
    let o = demverify()
        .args(["export", "--engine", "fluent", INCLINE, "--out"])
        .arg(dir.path().join("y"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn lammps_runs_the_exported_decks_and_they_pass() {
    if !lammps() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("lammps", &[INCLINE, FCC], &out);
    assert!(r["code"]["name"] == "LAMMPS");
    // The decks, logs and series are kept in the report.
    assert!(out
        .join("lammps/fcc-triaxial-small/axisymmetric_mu0p3.in")
        .is_file());
    assert!(out
        .join("lammps/fcc-triaxial-small/axisymmetric_mu0p3.log")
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
    if on_path("mpirun") {
        // Two ranks grade the same as one, to round-off.
        let out2 = dir.path().join("report2");
        common::run_engine_passing("lammps", &["--np", "2", FCC], &out2);
        let peak = |r: &serde_json::Value| {
            r["cases"][0]["checks"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["quantity"] == "peak_stress_ratio_exact")
                .unwrap()["simulated"]
                .as_f64()
                .unwrap()
        };
        let (one, two) = (peak(fcc_only(&r)), peak(&results(&out2)));
        assert!((one / two - 1.0).abs() < 1e-10, "{one} {two}");
    }
}

#[test]
fn the_barreto_case_exports_a_deck_per_mode_b_value_and_friction() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    let case = "cases/fcc-truetriaxial-barreto2009.toml";
    let o = common::export("lammps", &[case], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let folder = out.join("fcc-truetriaxial-barreto2009");
    let decks = std::fs::read_dir(&folder)
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "in"))
        .count();
    assert_eq!(decks, 14, "2 frictions × (plane strain + 6 b-values)");
    let tt = std::fs::read_to_string(folder.join("true_triaxial_mu0p1_b0p75.in")).unwrap();
    assert!(
        tt.contains("variable ty equal ${p0}+7.5e-1*(c_p[3]-${p0})\n"),
        "{tt}"
    );
    let ps = std::fs::read_to_string(folder.join("plane_strain_mu0p3.in")).unwrap();
    assert!(ps.contains("x variable v_dlx v_vlx z variable v_dlz v_vlz remap v\n"));
}

#[test]
fn lammps_runs_the_plane_strain_and_true_triaxial_decks_and_they_pass() {
    if !lammps() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("lammps", &[FCC_MODES], &out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    let find = |quantity: &str, mode: &str| {
        checks
            .iter()
            .find(|c| c["quantity"] == quantity && c["params"]["mode"] == mode)
            .unwrap_or_else(|| panic!("no {quantity} for {mode}: {checks:?}"))
    };
    for mode in ["plane_strain", "true_triaxial"] {
        for q in [
            "peak_stress_ratio",
            "peak_stress_ratio_exact",
            "stress_ratio_path_exact",
            "stress_strain_driven",
            "servo_stress_error",
        ] {
            find(q, mode);
        }
    }
    find("intermediate_stress_ratio_exact", "plane_strain");
    // σyy follows b from the current σzz and σxx.
    let b = find("b_at_peak", "true_triaxial")["simulated"].as_f64().unwrap();
    assert!((b - 0.1).abs() < 1e-9, "{b}");
    // The sliding fraction finds the plateau, which is judged (and passes, as everything here).
    for mode in ["plane_strain", "true_triaxial"] {
        find("plateau_deviation", mode);
    }
    let fraction = |run: &str| -> Vec<f64> {
        let text =
            std::fs::read_to_string(out.join(format!("lammps/fcc-truetriaxial-small/{run}.txt"))).unwrap();
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split_whitespace().nth(13).unwrap().parse().unwrap())
            .collect()
    };
    // In plane strain a sphere's eight inter-layer contacts slide and its two in-layer y ones stay
    // stuck (the in-layer x ones have opened): 0.8 at most, as in our runs.
    let most = fraction("plane_strain_mu0p3").into_iter().fold(0.0, f64::max);
    assert!((most - 0.8).abs() < 1e-12, "{most}");
    let most = fraction("true_triaxial_mu0p3_b0p1")
        .into_iter()
        .fold(0.0, f64::max);
    assert!((most - 1.0).abs() < 1e-12, "{most}");
    // The energies are the lattice's: the plane-strain run leaves the homogeneous path after its
    // peak (its kinetic energy jumps over 1e-9 of the elastic), the true-triaxial one at b = 0.1 does not.
    let ratio = |run: &str| -> Vec<f64> {
        let text =
            std::fs::read_to_string(out.join(format!("lammps/fcc-truetriaxial-small/{run}.txt"))).unwrap();
        text.lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                v[11] / v[12]
            })
            .collect()
    };
    let plane = ratio("plane_strain_mu0p3");
    let left = plane.iter().position(|q| *q > 1e-9).expect("a bifurcation");
    assert!(
        left > plane.len() / 2 && plane[..plane.len() / 2].iter().all(|q| *q < 1e-15),
        "{plane:?}"
    );
    assert!(ratio("true_triaxial_mu0p3_b0p1").iter().all(|q| *q < 1e-15));
}

#[test]
fn lammps_runs_the_exported_disk_and_linear_sphere_decks_and_they_pass() {
    if !lammps() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("lammps", &[DISK, SPHERE_LINEAR], &out);
    assert_eq!(r["cases"].as_array().unwrap().len(), 2);
    for case in r["cases"].as_array().unwrap() {
        let checks = case["checks"].as_array().unwrap();
        // Five checks per friction angle, each passing: θ, ω and v at the end, the torque, the slip.
        assert_eq!(checks.len(), 10, "{}", case["id"]);
        assert!(checks.iter().all(|c| c["passed"] == true), "{}", case["id"]);
    }
    assert!(out.join("lammps/incline-disk-short/friction_30deg.in").is_file());
}

/// The results with only the FCC case, as a one-case report holds it.
fn fcc_only(r: &serde_json::Value) -> &serde_json::Value {
    // The FCC case is second in the two-case report; compare its checks directly.
    static EMPTY: std::sync::OnceLock<serde_json::Value> = std::sync::OnceLock::new();
    let case = r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "fcc-triaxial-small")
        .unwrap()
        .clone();
    EMPTY.get_or_init(|| serde_json::json!({"cases": [case]}))
}

#[test]
fn run_engine_without_lmp_says_how_to_install_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = demverify()
        .args(["run", "--engine", "lammps", INCLINE, "--out"])
        .arg(dir.path().join("r"))
        .env("PATH", dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("apt-get install lammps"), "{err}");
}
