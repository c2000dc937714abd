//! The exported YADE scripts: written for every run, refused where they cannot run the case, and
//! run through real `yade` and graded (a 50 ms incline, a 0.2 s 2D disk, a small FCC cell). CI
//! installs YADE, so there a missing `yade` fails instead of skipping.

use std::process::Command;

mod common;
use common::results;

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

const INCLINE: &str = "tests/fixtures/yade-incline-short.toml";
const FCC: &str = "tests/fixtures/yade-fcc-small.toml";
/// Barreto's material on 64 spheres: a plane-strain run and a true-triaxial one at b = 0.1, μ = 0.3.
const FCC_MODES: &str = "tests/fixtures/fcc-modes-small.toml";
/// Otsubo's material, a 4 × 4 × 8 column between frictionless walls, μ = 0.3, to 1e-3 strain.
const WALLS: &str = "tests/fixtures/yade-walls-small.toml";
/// Ke & Bray's disk for 0.2 s, sliding at 15° and rolling at 30°.
const DISK: &str = "tests/fixtures/incline-disk-engines-short.toml";
/// The same for 10° and 30°: at 10° the code's cap rule shows (see the README).
const DISK_10: &str = "tests/fixtures/lammps-incline-disk-short.toml";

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
    assert!(fcc.contains("O.cell.velGrad = Matrix3(u, 0, 0, 0, uy, 0, 0, 0, rz)"));
    assert!(fcc.contains("MODE = 'axisymmetric'") && fcc.contains("        uy = u\n"));
    for case in ["incline-sphere-short", "fcc-triaxial-small"] {
        assert!(out.join(case).join("submission.toml").is_file());
    }
    let script = std::fs::read_to_string(out.join("run-all.sh")).unwrap();
    assert!(script.contains("run incline-sphere-short friction_10deg.py"));
    assert!(script.contains("run fcc-triaxial-small axisymmetric_mu0p3.py"));
    assert!(script.contains("-n -x"));
}

#[test]
fn the_disk_case_exports_a_held_sphere_per_friction_angle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scripts");
    let o = common::export("yade", &["cases/incline-disk-kebray1995.toml"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for phi in ["5", "10", "15", "18", "19", "20", "25", "30"] {
        let script =
            std::fs::read_to_string(out.join(format!("incline-disk-kebray1995/friction_{phi}deg.py")))
                .unwrap();
        assert!(script.contains("DISK = True\n") && script.contains("b.state.blockedDOFs = 'yXZ'"));
        assert!(script.contains("b.state.inertia = Vector3(INERTIA, INERTIA, INERTIA)"));
        assert!(
            script.contains("[Ip2_ViscElMat_ViscElMat_ViscElPhys()]"),
            "{script}"
        );
    }
    let submission = std::fs::read_to_string(out.join("incline-disk-kebray1995/submission.toml")).unwrap();
    assert!(submission.contains("unit = \"N m/m\""), "{submission}");
}

#[test]
fn a_case_the_scripts_cannot_run_is_refused_naming_it() {
    // Every mode of the periodic cell and the walls-z column are written (tests below); the
    // bounded block is not.
    let dir = tempfile::tempdir().unwrap();
    for (case, why) in [
        ("cases/impact-chung-ooi2011.toml", "no YADE script"),
        ("cases/fcc-walls-odonovan2013.toml", "bounded"),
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

#[test]
fn yade_runs_the_exported_disk_and_it_passes() {
    if !yade() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("yade", &[DISK], &out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    // Five checks per friction angle, each passing: θ, ω and v at the end, the torque, the slip.
    assert_eq!(checks.len(), 10, "{checks:?}");
    assert!(checks.iter().all(|c| c["passed"] == true));
    assert!(out
        .join("yade/incline-disk-engines-short/friction_30deg.csv")
        .is_file());
}

/// YADE caps the tangential spring alone and, below the cap, adds the dashpot beyond it (the
/// case caps the two together): released from touching at 10°, the disk gains a fixed friction
/// impulse in its first contact periods, and ω(0.2 s) ends 5.9e-3 high (1.2e-3 at 1 s). The
/// rolling run at 30° and the sliding torque pass; the README gives the numbers.
#[test]
fn yade_s_cap_rule_puts_the_disk_s_spin_high_at_10_degrees() {
    if !yade() {
        return;
    }
    common::assert_spring_only_cap_at_10_degrees("yade", DISK_10, "YADE");
}

/// Runs `case` in YADE and checks that every check passes, the path and strain-driven ones
/// against the incremental tangential spring the exported submission declares; then grades the
/// same files as if YADE's spring were the case's total one, where those two checks fail for
/// every run of `modes` and only they (the check can tell the laws apart). Returns the results'
/// checks and the folder of the report.
fn yade_fcc_passes_on_its_own_spring(
    case: &str,
    case_id: &str,
    modes: &[&str],
) -> (Vec<serde_json::Value>, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("yade", &[case], &out);
    let checks = r["cases"][0]["checks"].as_array().unwrap().clone();
    let results_dir = out.join("yade").join(case_id);
    let submission = results_dir.join("submission.toml");
    let text = std::fs::read_to_string(&submission).unwrap();
    assert!(text.contains("tangential_spring = \"incremental\""), "{text}");
    std::fs::write(
        &submission,
        text.replace(
            "tangential_spring = \"incremental\"",
            "tangential_spring = \"total\"",
        ),
    )
    .unwrap();
    let regraded = dir.path().join("total");
    let o = demverify()
        .arg("grade")
        .arg(case)
        .arg(&results_dir)
        .arg("--out")
        .arg(&regraded)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    let total = results(&regraded);
    let total_checks = total["cases"][0]["checks"].as_array().unwrap();
    let path_checks = ["stress_ratio_path_exact", "stress_strain_driven"];
    for &mode in modes {
        for q in path_checks {
            let c = total_checks
                .iter()
                .find(|c| c["quantity"] == q && c["params"]["mode"] == mode)
                .unwrap_or_else(|| panic!("no {q} for {mode}"));
            assert_eq!(
                c["passed"], false,
                "{q} ({mode}) passes with the total spring: {c}"
            );
        }
    }
    assert!(total_checks
        .iter()
        .filter(|c| c["passed"] != true)
        .all(|c| path_checks.contains(&c["quantity"].as_str().unwrap())));
    (checks, dir)
}

/// The FCC cell in YADE: its peak is the exact one, the servo holds p0 and the path before the
/// peak is the exact one of YADE's incremental tangential spring (see the README).
#[test]
fn yade_runs_the_exported_fcc_cell_to_the_exact_peak() {
    if !yade() {
        return;
    }
    let (_, dir) = yade_fcc_passes_on_its_own_spring(FCC, "fcc-triaxial-small", &["axisymmetric"]);
    assert!(dir
        .path()
        .join("report/yade/fcc-triaxial-small/axisymmetric_mu0p3.csv")
        .is_file());
}

/// Plane strain and true triaxial: x servoed alone, y fixed or on its own loop at b; the energies
/// end the homogeneous path where the plane-strain lattice bifurcates, and the sliding fraction
/// finds the plateau, which is judged.
#[test]
fn yade_runs_the_plane_strain_and_true_triaxial_scripts_to_the_exact_peak() {
    if !yade() {
        return;
    }
    let (checks, dir) = yade_fcc_passes_on_its_own_spring(
        FCC_MODES,
        "fcc-truetriaxial-small",
        &["plane_strain", "true_triaxial"],
    );
    let find = |quantity: &str, mode: &str| {
        checks
            .iter()
            .find(|c| c["quantity"] == quantity && c["params"]["mode"] == mode)
            .unwrap_or_else(|| panic!("no {quantity} for {mode}: {checks:?}"))
            .clone()
    };
    let exact = find("intermediate_stress_ratio_exact", "plane_strain");
    assert_eq!(exact["passed"], true, "{exact}");
    let b = find("b_at_peak", "true_triaxial")["simulated"].as_f64().unwrap();
    assert!((b - 0.1).abs() < 1e-6, "{b}");
    for mode in ["plane_strain", "true_triaxial"] {
        assert_eq!(find("plateau_deviation", mode)["passed"], true);
    }
    // The energies are the lattice's: the plane-strain run leaves the homogeneous path after its
    // peak (its kinetic energy over 1e-9 of the elastic), the true-triaxial one at b = 0.1 does not.
    let ratio = |run: &str| -> Vec<f64> {
        let file = dir
            .path()
            .join(format!("report/yade/fcc-truetriaxial-small/{run}.csv"));
        let text = std::fs::read_to_string(file).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (k, e) = (at("kinetic_energy"), at("elastic_energy"));
        lines
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                v[k] / v[e]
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

/// The walls-z column in YADE: consolidated with the walls fixed, then closed by them. Between
/// walls the judge has no exact path to hold it to (only the peak, the plateau, the servo and the
/// walls' stress against the interior's), and every check passes; the peak is our engine's to
/// about 1e-8 (see the README).
#[test]
fn yade_runs_the_exported_walls_column_and_it_passes() {
    if !yade() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("yade", &[WALLS], &out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    let quantities: Vec<&str> = checks.iter().map(|c| c["quantity"].as_str().unwrap()).collect();
    assert_eq!(
        quantities,
        [
            "peak_stress_ratio",
            "peak_stress_ratio_corrected",
            "plateau_deviation",
            "servo_stress_error",
            "wall_stress_mismatch"
        ],
        "{checks:?}"
    );
    let peak = &checks[1];
    let error = peak["simulated"].as_f64().unwrap() / peak["analytic"].as_f64().unwrap() - 1.0;
    assert!(error.abs() < 1e-6, "{peak}");
    assert!(out.join("yade/fcc-walls-small/axisymmetric_mu0p3.csv").is_file());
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
