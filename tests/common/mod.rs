//! What several test files share: a small, quick incline case, and running a case file through the
//! library. Each test crate uses part of it.
#![allow(dead_code)]

use std::path::Path;

use demverify::cases::{self, Case};
use demverify::check::Check;
use indicatif::ProgressBar;

/// Loads, runs and judges a case file.
pub fn run_case(path: &str) -> (Box<dyn Case>, Vec<Check>) {
    let file = cases::load(Path::new(path)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let checks = file.spec.judge(&outcome).unwrap();
    (file.spec, checks)
}

/// Runs the disk of Ke & Bray through `demverify run` into `dir/report` (it passes): a report
/// folder as users get one.
pub fn disk_report(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("report");
    let code = demverify::app::run(
        &cases::Registry::builtin(),
        &[std::path::PathBuf::from("cases/incline-disk-kebray1995.toml")],
        &out,
        false,
        false,
        "test".into(),
    );
    assert_eq!(code, 0);
    out
}

/// One line per failed check, for assertion messages.
pub fn failures(checks: &[Check]) -> Vec<String> {
    checks
        .iter()
        .filter(|c| !c.passed)
        .map(|c| {
            format!(
                "{} {:?}: {} vs {} (tol {})",
                c.quantity, c.params, c.simulated, c.analytic, c.tolerance
            )
        })
        .collect()
}

/// Disk of Ke & Bray, two friction angles, 1 s; passes every check.
pub const SMALL: &str = r#"
id = "small-disk"
kind = "incline"
title = "Small disk"
reference = "test"

[particle]
shape = "disk"
diameter = 2.0
density = 2650.0

[contact]
model = "linear"
normal_stiffness = 1e10
shear_stiffness = 1e9
damping_ratio = 0.3

[incline]
angle_deg = 45.0
friction_deg = [10.0, 30.0]
duration = 1.0

[numerics]
timestep = 2e-6
output_interval = 0.1

[tolerances]
rotation_at_end = { value = 5e-3, reason = "soft shear spring" }
angular_velocity_at_end = { value = 5e-3, reason = "soft shear spring" }
velocity_at_end = { value = 5e-3, reason = "soft shear spring" }
slip_ratio = { value = 5e-3, reason = "soft shear spring" }
"#;

/// Whether `program` (an engine's binary, Debian's package `package`) can run here. Under
/// CI=true it must: .ci/run installs it, and a missing binary fails rather than skips.
pub fn engine_available(program: &str, package: &str) -> bool {
    let found = on_path(program);
    if !found && std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true and {program} is not on PATH: .ci/run installs Debian's {package}");
    }
    if !found {
        eprintln!("{program} not on PATH: its run is skipped (apt-get install {package})");
    }
    found
}

/// A report folder's `results.json`.
pub fn results(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap()
}

/// Whether `program` is a file in one of PATH's folders.
pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
}

/// `demverify export --engine ENGINE CASES... --out OUT`, its output kept.
pub fn export(engine: &str, cases: &[&str], out: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_demverify"))
        .args(["export", "--engine", engine])
        .args(cases)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// `demverify run --engine ENGINE ARGS... --out OUT`: its exit code and its stdout and stderr together.
pub fn run_engine(engine: &str, args: &[&str], out: &Path) -> (Option<i32>, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_demverify"))
        .args(["run", "--engine", engine])
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    (o.status.code(), text)
}

/// `run_engine`, which must exit 0 with a passing verdict: the report's results.
pub fn run_engine_passing(engine: &str, args: &[&str], out: &Path) -> serde_json::Value {
    let (code, text) = run_engine(engine, args, out);
    assert_eq!(code, Some(0), "{text}");
    let r = results(out);
    assert_eq!(r["verdict"]["status"], "pass", "{text}");
    r
}

/// The disk fixture at 10° and 30° through `engine`, whose cap rule (the spring alone capped, its
/// dashpot added beyond the cap) puts ω(0.2 s) at 10° 5.5e-3 to 6.3e-3 high: that check fails
/// and every other at 10° and 30° that the rule leaves alone passes. `section` names the README's.
pub fn assert_spring_only_cap_at_10_degrees(engine: &str, fixture: &str, section: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let (code, text) = run_engine(engine, &[fixture], &out);
    assert_eq!(code, Some(1), "{text}");
    let r = results(&out);
    let checks = r["cases"][0]["checks"].as_array().unwrap();
    let check = |q: &str, phi: f64| {
        checks
            .iter()
            .find(|c| c["quantity"] == q && c["params"]["friction_deg"] == phi)
            .unwrap_or_else(|| panic!("no {q} at {phi}: {text}"))
    };
    let w = check("angular_velocity_at_end", 10.0);
    let error = w["simulated"].as_f64().unwrap() / w["analytic"].as_f64().unwrap() - 1.0;
    assert!(
        (5.5e-3..6.3e-3).contains(&error),
        "ω at 10° is {error:e} off: the README's {section} section is out of date"
    );
    assert_eq!(w["passed"], false);
    assert_eq!(check("torque_plateau", 10.0)["passed"], true);
    for q in [
        "rotation_at_end",
        "angular_velocity_at_end",
        "velocity_at_end",
        "torque_plateau",
        "slip_ratio_at_end",
    ] {
        assert_eq!(check(q, 30.0)["passed"], true, "{q} at 30°: {text}");
    }
}
