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
/// Plane strain and true triaxial at b = 0.1, 64 spheres (the LAMMPS test's).
const FCC_MODES: &str = "tests/fixtures/fcc-modes-small.toml";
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
        ("cases/fcc-walls-odonovan2013.toml", "bounded"),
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
fn plane_strain_and_true_triaxial_are_exported_with_their_servo_and_contacts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("decks");
    let o = common::export("liggghts", &[FCC_MODES], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let folder = out.join("fcc-truetriaxial-small");
    let ps = std::fs::read_to_string(folder.join("plane_strain_mu0p3.in")).unwrap();
    // y held: out of fix deform, no kick, σxx alone servoed; the servo counts `step`.
    assert!(
        ps.contains("x variable v_dlx v_vlx z variable v_dlz v_vlz remap v\n"),
        "{ps}"
    );
    assert!(ps.contains("variable ky atom 0.0\n") && ps.contains("variable e equal c_p[1]/${p0}-1\n"));
    assert!(!ps.contains("elapsed>") && !ps.contains("elapsed<"));
    let tt = std::fs::read_to_string(folder.join("true_triaxial_mu0p3_b0p1.in")).unwrap();
    assert!(
        tt.contains("variable ty equal ${p0}+1e-1*(c_p[3]-${p0})\n"),
        "{tt}"
    );
    assert!(tt.contains("fix snap all ave/time 1 1 1 v_r v_e v_s v_ey\n"));
    for d in [&ps, &tt] {
        assert!(d.contains("compute pairs all pair/gran/local force_normal force_tangential delta\n"));
        assert!(d.contains("dump contacts all local "));
        // The dump is set up before the step-0 row, so that snapshot k is row k.
        assert!(d.find("dump contacts").unwrap() < d.find("run 0\n").unwrap());
        assert!(d.contains("variable kin atom 0.5*mass*((vx-v_wx*(x-v_cx))^2"));
    }
    let sub = std::fs::read_to_string(folder.join("submission.toml")).unwrap();
    assert!(
        sub.contains("[files.contacts]\noverlap = \"c_pairs[7]\"\n"),
        "{sub}"
    );
    assert!(sub.contains("plane_strain_mu0p3 = \"plane_strain_mu0p3.contacts\"\n"));
    assert!(sub.contains("[columns.kinetic_energy]"));
}

/// Plane strain and true triaxial at b = 0.1 and μ = 0.3, as the LAMMPS test runs them: every
/// check passes, the plateau included (its sliding fraction from the dumped contacts), and the
/// plane-strain run leaves the homogeneous path after its peak.
#[test]
fn liggghts_runs_the_plane_strain_and_true_triaxial_decks_and_they_pass() {
    if !liggghts() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let r = common::run_engine_passing("liggghts", &[FCC_MODES], &out);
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
            "plateau_deviation",
        ] {
            assert!(find(q, mode)["passed"] == true, "{q} {mode}");
        }
    }
    find("intermediate_stress_ratio_exact", "plane_strain");
    let b = find("b_at_peak", "true_triaxial")["simulated"].as_f64().unwrap();
    assert!((b - 0.1).abs() < 1e-9, "{b}");
    // The derived columns, as the graded series hold them (our layout, in data/).
    let series = |run: &str| -> (Vec<String>, Vec<Vec<f64>>) {
        let text =
            std::fs::read_to_string(out.join(format!("data/fcc-truetriaxial-small/{run}.csv"))).unwrap();
        let mut lines = text.lines();
        let names = lines
            .next()
            .unwrap()
            .split(',')
            .map(|c| c.split(" [").next().unwrap().to_string())
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        (names, rows)
    };
    let column = |run: &str, name: &str| -> Vec<f64> {
        let (names, rows) = series(run);
        let c = names.iter().position(|n| n == name).unwrap();
        rows.iter().map(|r| r[c]).collect()
    };
    // Eight of a sphere's ten touching contacts slide in plane strain, all twelve at b = 0.1.
    let most = |run: &str| column(run, "sliding_fraction").into_iter().fold(0.0, f64::max);
    assert!((most("plane_strain_mu0p3") - 0.8).abs() < 1e-12);
    assert!((most("true_triaxial_mu0p3_b0p1") - 1.0).abs() < 1e-12);
    // The plane-strain run leaves the homogeneous path after its peak (its kinetic energy jumps
    // over 1e-9 of the elastic), the true-triaxial one does not.
    let ratio = |run: &str| -> Vec<f64> {
        let (ke, ue) = (column(run, "kinetic_energy"), column(run, "elastic_energy"));
        ke.iter().zip(&ue).map(|(k, u)| k / u).collect()
    };
    let plane = ratio("plane_strain_mu0p3");
    let left = plane.iter().position(|q| *q > 1e-9).expect("a bifurcation");
    let peak = column("plane_strain_mu0p3", "stress_ratio");
    let top = (0..peak.len())
        .max_by(|&a, &b| peak[a].total_cmp(&peak[b]))
        .unwrap();
    assert!(
        left > top && plane[..top].iter().all(|q| *q < 1e-15),
        "{left} {top} {plane:?}"
    );
    assert!(ratio("true_triaxial_mu0p3_b0p1").iter().all(|q| *q < 1e-15));
    let derived = r["cases"][0]["series"][0]["summary"]["derived"].to_string();
    assert!(derived.contains("plane_strain_mu0p3.contacts"), "{derived}");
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
