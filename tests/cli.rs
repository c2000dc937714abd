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
    // The normal mode, 2/ω (√(1+4ζ²) − 2ζ) with ω = √(kn/m) = 1096 rad/s, ζ = 0.3, is faster than
    // the tangential one, (√(2+4ζ_t²) − 2ζ_t)/ω_t = 1.1924e-3 s (ω_t = √(3 ks/m), ζ_t = √3 ζ).
    assert!(stderr.contains("stability limit 1.0332e-3 s"), "{stderr}");
    assert!(stderr.contains("the normal mode"), "{stderr}");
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
        // The small case is a 2D disk: its torque is per metre of thickness.
        assert!(csv.starts_with("time [s],torque [N m/m],"));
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
    let strict = SMALL.replace(
        "rotation_at_end = { value = 5e-3",
        "rotation_at_end = { value = 1e-6",
    );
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

/// Runs demverify with `args` in `cwd`; returns (exit code, stderr).
fn run_in(cwd: &Path, args: &[&str]) -> (i32, String) {
    let output = demverify().current_dir(cwd).args(args).output().unwrap();
    (
        output.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Starts `demverify run FILE --out OUT` in the background, its stderr kept.
fn spawn_run(file: &Path, out: &Path) -> std::process::Child {
    demverify()
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until the run writing `out` holds its lock and has had time to pass its checks (they take
/// microseconds): it then runs its cases.
fn wait_for_claim(out: &Path) {
    let lock = out.with_file_name(format!(".{}.lock", out.file_name().unwrap().to_string_lossy()));
    for _ in 0..600 {
        if lock.exists() {
            std::thread::sleep(std::time::Duration::from_millis(300));
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    panic!("the run never claimed {}", out.display());
}

/// Names of the entries of `dir`.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn out_never_replaces_what_is_not_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::create_dir(root.join("cases")).unwrap();
    write(&root.join("cases"), "small.toml", SMALL);
    std::fs::create_dir(root.join("thesis")).unwrap();
    write(&root.join("thesis"), "thesis.tex", "\\documentclass{article}");
    write(root, "afile.txt", "keep me");
    std::fs::create_dir(root.join("sub")).unwrap();
    let before = entries(root);
    for (cwd, out, expect) in [
        (root.to_path_buf(), "thesis", "thesis.tex"),
        (root.to_path_buf(), "cases", "case input"),
        (root.to_path_buf(), "afile.txt", "is a file"),
        (root.to_path_buf(), ".", "current folder"),
        (root.join("sub"), "..", "current folder"),
    ] {
        let case = root.join("cases/small.toml");
        let (code, stderr) = run_in(&cwd, &["run", case.to_str().unwrap(), "--out", out]);
        assert_eq!(code, 2, "--out {out}: {stderr}");
        assert!(
            stderr.contains(expect),
            "--out {out}: expected `{expect}` in: {stderr}"
        );
        // Refused before any case ran: no result line was printed.
        assert!(!stderr.contains("checks"), "--out {out}: a case ran: {stderr}");
    }
    assert_eq!(entries(root), before, "nothing added, renamed or removed");
    assert_eq!(
        std::fs::read_to_string(root.join("thesis/thesis.tex")).unwrap(),
        "\\documentclass{article}"
    );
    assert_eq!(
        std::fs::read_to_string(root.join("afile.txt")).unwrap(),
        "keep me"
    );
    assert_eq!(
        std::fs::read_to_string(root.join("cases/small.toml")).unwrap(),
        SMALL
    );
}

#[test]
fn a_report_is_replaced_and_leftovers_are_removed() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let case = write(root, "small.toml", SMALL);
    let out = root.join("report");
    assert_eq!(run(&case, &out).0, 0);
    assert!(out.join(".demverify-report").exists());
    // What a killed run leaves: a staging folder of a pid that is gone.
    std::fs::create_dir(root.join(".report.tmp-4194999")).unwrap();
    std::fs::create_dir(root.join(".report.old-4194999")).unwrap();
    assert_eq!(run(&case, &out).0, 0);
    assert_eq!(entries(root), ["report", "small.toml"]);
    // A file of the user's inside the report makes it theirs.
    write(&out, "my-notes.txt", "mine");
    let (code, stderr) = run(&case, &out);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("my-notes.txt"), "{stderr}");
    assert!(out.join("my-notes.txt").exists());
}

#[test]
fn a_second_run_on_the_same_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(dir.path(), "small.toml", SMALL);
    let lock = std::fs::File::create(dir.path().join(".report.lock")).unwrap();
    lock.try_lock().unwrap();
    let (code, stderr) = run(&case, &dir.path().join("report"));
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("another demverify run"), "{stderr}");
    assert!(!dir.path().join("report").exists());
}

#[test]
fn runs_beyond_the_bounds_are_refused_before_they_start() {
    let dir = tempfile::tempdir().unwrap();
    // A typo in an exponent: 2.5e-9 for 2.5e-4 makes the shear 1e5 times longer.
    let knight = std::fs::read_to_string("cases/fcc-triaxial-knight2014.toml").unwrap();
    let long = knight.replace("strain_rate = 2.5e-4", "strain_rate = 2.5e-9");
    assert_ne!(long, knight);
    let case = write(dir.path(), "long.toml", &long);
    let (code, stderr) = run(&case, &dir.path().join("report"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("particle-steps")
            && stderr.contains("loading.strain_rate")
            && stderr.contains("--allow-long"),
        "{stderr}"
    );
    // A body that would outrun its contact resolution is refused from its rigid-body speed.
    let fast = write(
        dir.path(),
        "fast.toml",
        &SMALL.replace("duration = 1.0", "duration = 3000.0"),
    );
    let (code, stderr) = run(&fast, &dir.path().join("report"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("incline.duration") && stderr.contains("of its radius per step"),
        "{stderr}"
    );
    // A sample every step of a 3 s run: 2.7e7 values, 0.8 GB of CSV.
    let fine = SMALL
        .replace("output_interval = 0.1", "output_interval = 2e-6")
        .replace("duration = 1.0", "duration = 3.0");
    let case = write(dir.path(), "fine.toml", &fine);
    let (code, stderr) = run(&case, &dir.path().join("report"));
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("samples") && stderr.contains("numerics.output_interval"),
        "{stderr}"
    );
    let (code, stderr) = run_in(
        dir.path(),
        &["run", case.to_str().unwrap(), "--threads", "100000"],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("--threads 100000: allowed 1 to"), "{stderr}");
    assert_eq!(entries(dir.path()), ["fast.toml", "fine.toml", "long.toml"]);
}

#[test]
fn an_interrupt_leaves_the_earlier_report_and_no_staging() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let out = root.join("report");
    let quick = write(root, "quick.toml", SMALL);
    assert_eq!(run(&quick, &out).0, 0);
    let before = std::fs::read(out.join("results.json")).unwrap();
    // About half a minute of work: the interrupt arrives while it runs.
    let slow = write(
        root,
        "slow.toml",
        &SMALL.replace("duration = 1.0", "duration = 30.0"),
    );
    for signal in ["INT", "TERM"] {
        let child = spawn_run(&slow, &out);
        wait_for_claim(&out);
        let status = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(status.success());
        let output = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        let expected = if signal == "INT" { 130 } else { 143 };
        assert_eq!(output.status.code(), Some(expected), "{signal}: {stderr}");
        assert!(stderr.contains("interrupted"), "{stderr}");
        assert_eq!(std::fs::read(out.join("results.json")).unwrap(), before);
        assert_eq!(entries(root), ["quick.toml", "report", "slow.toml"], "{signal}");
    }
}

#[test]
fn files_added_during_a_run_are_kept_and_the_report_goes_beside_them() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let out = root.join("report");
    let slow = write(
        root,
        "slow.toml",
        &SMALL.replace("duration = 1.0", "duration = 8.0"),
    );
    let child = spawn_run(&slow, &out);
    wait_for_claim(&out);
    std::fs::create_dir(&out).unwrap();
    write(&out, "thesis.tex", "mine");
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    assert_eq!(std::fs::read_to_string(out.join("thesis.tex")).unwrap(), "mine");
    let aside = entries(root)
        .into_iter()
        .find(|e| e.starts_with("report-"))
        .expect(&stderr);
    assert!(stderr.contains(&aside), "{stderr}");
    assert!(root.join(&aside).join("results.json").exists());
}

#[test]
fn a_swap_cut_short_is_recovered_and_odd_folders_are_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let case = write(root, "small.toml", SMALL);
    let out = root.join("report");
    assert_eq!(run(&case, &out).0, 0);
    // Killed between its two renames: the folder is gone, the earlier report is `.old`.
    std::fs::rename(&out, root.join(".report.old-4194998")).unwrap();
    // A folder of the user's that happens to look like a staging name.
    std::fs::create_dir(root.join(".report.old-2024")).unwrap();
    write(&root.join(".report.old-2024"), "backup.txt", "mine");
    let bad = write(
        root,
        "bad.toml",
        &SMALL.replace("diameter = 2.0", "diameter = 0.0"),
    );
    // Even a refused run does not touch them: input is read before the folder is claimed.
    assert_eq!(run(&bad, &out).0, 2);
    let (code, stderr) = run(&case, &out);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("put back"), "{stderr}");
    assert!(
        stderr.contains(".report.old-2024") && stderr.contains("left alone"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_to_string(root.join(".report.old-2024/backup.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        entries(root),
        [".report.old-2024", "bad.toml", "report", "small.toml"]
    );
}

#[test]
fn a_repeated_sweep_value_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let case = write(
        dir.path(),
        "twice.toml",
        &SMALL.replace("[10.0, 30.0]", "[10.0, 30.0, 10.0]"),
    );
    let (code, stderr) = run(&case, &dir.path().join("report"));
    assert_eq!(code, 2);
    assert!(
        stderr.contains("incline.friction_deg[2]: 10 is already incline.friction_deg[0]"),
        "{stderr}"
    );
}

#[test]
fn a_closed_stdout_does_not_stop_a_run_before_its_report() {
    // `demverify run | head -0`: the verdict lines find the pipe closed.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("report");
    let mut child = demverify()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    assert!(out.join("results.json").is_file() && out.join("index.html").is_file());
}

/// The JSON line of a benchmark that succeeded (its stderr shown if it did not).
fn bench_line(out: &std::process::Output) -> serde_json::Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn bench_reports_its_repeats_and_refuses_none() {
    let out = demverify()
        .args([
            "bench",
            "fcc",
            "--per-layer",
            "3",
            "--layers",
            "4",
            "--steps",
            "5",
            "--threads",
            "1",
        ])
        .args(["--repeats", "2"])
        .output()
        .unwrap();
    let line = bench_line(&out);
    assert_eq!(line["repeats"], 2);
    assert_eq!(line["particles"], 36);
    assert!(line["particle_steps_per_s"].as_f64().unwrap() > 0.0);
    for which in [
        &["incline"][..],
        &["fcc", "--per-layer", "3", "--layers", "4"][..],
    ] {
        let out = demverify()
            .arg("bench")
            .args(which)
            .args(["--repeats", "0"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--repeats 0: allowed 1 to 100"), "{err}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn bench_incline_takes_a_restitution_in_its_range() {
    let run = |extra: &[&str]| {
        demverify()
            .args(["bench", "incline", "--steps", "1000", "--repeats", "1"])
            .args(extra)
            .output()
            .unwrap()
    };
    for (extra, restitution, damped) in [(&[][..], 0.051, true), (&["--restitution", "1"][..], 1.0, false)] {
        let out = run(extra);
        let line = bench_line(&out);
        assert_eq!(line["restitution"], restitution);
        assert_eq!(line["damped"], damped);
        assert_eq!(line["steps"], 1000);
    }
    for bad in ["0", "1.5", "NaN", "-0.2"] {
        let out = run(&["--restitution", bad]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("--restitution {bad}: allowed a number in (0, 1]")),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
}
