//! The command line: exit codes, bad input, and an output folder that is never half-written.

use std::path::{Path, PathBuf};
use std::process::Command;

fn demverify() -> Command {
    Command::new(env!("CARGO_BIN_EXE_demverify"))
}

mod common;
use common::SMALL;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `demverify run FILE --out OUT` and returns (exit code, stderr).
fn run(file: &Path, out: &Path) -> (i32, String) {
    let output = demverify()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        output.status.code().unwrap(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn bad_case_files_are_refused_with_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let bad: [(&str, String, &str); 7] = [
        ("missing", SMALL.replace("density = 2650.0\n", ""), "density"),
        (
            "unknown",
            SMALL.replace("duration = 1.0", "duration = 1.0\ndurashun = 2"),
            "durashun",
        ),
        (
            "diameter",
            SMALL.replace("diameter = 2.0", "diameter = -2.0"),
            "particle.diameter",
        ),
        (
            "poisson",
            SMALL.replace(
                "model = \"linear\"\nnormal_stiffness = 1e10\nshear_stiffness = 1e9\ndamping_ratio = 0.3",
                "model = \"hertz-mindlin\"\nyoungs_modulus = 6e10\npoisson_ratio = 0.5\nrestitution = 0.5",
            ),
            "contact.poisson_ratio",
        ),
        (
            "friction",
            SMALL.replace("[10.0, 30.0]", "[10.0, -5.0]"),
            "incline.friction_deg[1]",
        ),
        (
            "timestep",
            SMALL.replace("timestep = 2e-6", "timestep = 5e-3"),
            "numerics.timestep",
        ),
        (
            "kind",
            SMALL.replace("kind = \"incline\"", "kind = \"inclined\""),
            "kind",
        ),
    ];
    for (name, text, field) in bad {
        let file = write(dir.path(), &format!("{name}.toml"), &text);
        let out = dir.path().join(format!("out-{name}"));
        let (code, stderr) = run(&file, &out);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(stderr.contains(&file.display().to_string()), "{name}: {stderr}");
        assert!(stderr.contains(field), "{name}: expected `{field}` in: {stderr}");
        assert!(!out.exists(), "{name}: output written for bad input");
    }
}

#[test]
fn the_limit_is_named_when_the_step_is_too_large() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "dt.toml",
        &SMALL.replace("timestep = 2e-6", "timestep = 5e-3"),
    );
    let (_, stderr) = run(&file, &dir.path().join("out"));
    // 2/ω (√(1+ζ²) - ζ) with ω = √(kn/m) = 1096 rad/s, ζ = 0.3.
    assert!(stderr.contains("stability limit 1.3577e-3 s"), "{stderr}");
}

#[test]
fn a_good_run_writes_results_and_series_and_bad_input_keeps_them() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.toml", SMALL);
    let out = dir.path().join("report");
    let (code, stderr) = run(&good, &out);
    assert_eq!(code, 0, "{stderr}");
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["schema"], "demverify.results/1");
    let case = &results["cases"][0];
    assert_eq!(case["status"], "pass");
    for series in case["series"].as_array().unwrap() {
        let csv = std::fs::read_to_string(out.join(series["file"].as_str().unwrap())).unwrap();
        assert!(csv.starts_with("time [s],torque [N m],"));
        assert_eq!(csv.lines().count(), 12, "header + 11 samples over 1 s");
    }
    let before = std::fs::read(out.join("results.json")).unwrap();
    let bad = write(
        dir.path(),
        "bad.toml",
        &SMALL.replace("diameter = 2.0", "diameter = 0.0"),
    );
    let (code, _) = run(&bad, &out);
    assert_eq!(code, 2);
    assert_eq!(std::fs::read(out.join("results.json")).unwrap(), before);
}

#[test]
fn a_failing_check_exits_one() {
    let dir = tempfile::tempdir().unwrap();
    // A tolerance no compliant contact can meet: the start-up lag alone exceeds it.
    let strict = SMALL.replace("rotation_at_end = 5e-3", "rotation_at_end = 1e-6");
    let file = write(dir.path(), "strict.toml", &strict);
    let out = dir.path().join("report");
    let (code, stderr) = run(&file, &out);
    assert_eq!(code, 1, "{stderr}");
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["cases"][0]["status"], "fail");
}

#[test]
fn list_names_the_default_cases() {
    let output = demverify().arg("list").output().unwrap();
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("incline-sphere-artigaut2019") && text.contains("incline-disk-kebray1995"));
}
