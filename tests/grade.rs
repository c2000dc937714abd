//! Grading other codes' results: our own series reproduce our verdicts, LAMMPS- and
//! LIGGGHTS-style files (other names, units, signs, no accumulated rotation) grade through their
//! submission.toml, and bad files are refused with the file and line.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use demverify::cases::{self, Case};
use demverify::check::Check;
use demverify::grade;
use demverify::outcome::Outcome;
use indicatif::ProgressBar;

fn run(path: &str) -> (Box<dyn Case>, Outcome, Vec<Check>) {
    let file = cases::load(Path::new(path)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let checks = file.spec.judge(&outcome).unwrap();
    (file.spec, outcome, checks)
}

/// Writes what `run` writes for a case's series: one CSV per run and our own submission.toml.
fn write_own(dir: &Path, outcome: &Outcome) {
    for r in &outcome.runs {
        std::fs::write(dir.join(format!("{}.csv", r.label)), r.series.to_csv()).unwrap();
    }
    let text = grade::own_submission(&outcome.scalars, Default::default());
    std::fs::write(dir.join(grade::SUBMISSION), text).unwrap();
}

fn grade_dir(case: &dyn Case, dir: &Path) -> Result<Vec<Check>, String> {
    let (_, outcome) = grade::outcome(case, Path::new("case.toml"), dir).map_err(|e| e.to_string())?;
    case.judge(&outcome)
}

fn as_json(checks: &[Check]) -> String {
    serde_json::to_string(checks).unwrap()
}

#[test]
fn grading_our_own_series_reproduces_the_verdicts_bit_for_bit() {
    for path in [
        "cases/incline-sphere-artigaut2019.toml",
        "cases/fcc-walls-otsubo2016.toml",
        "cases/impact-chung-ooi2011.toml",
    ] {
        let (case, outcome, checks) = run(path);
        let dir = tempfile::tempdir().unwrap();
        write_own(dir.path(), &outcome);
        let graded = grade_dir(case.as_ref(), dir.path()).unwrap();
        assert_eq!(as_json(&graded), as_json(&checks), "{path}");
    }
}

/// What LAMMPS' `fix print` writes for the sphere: time in ms, the spin about z with LAMMPS' sign
/// (negative when rolling down +x), velocity in mm/s, no accumulated rotation.
fn lammps_print(outcome: &Outcome, dir: &Path, rotation_factor: f64) -> PathBuf {
    for r in &outcome.runs {
        let col = |n: &str| r.series.column(n).unwrap();
        let (t, w, v, torque, theta) = (
            col("time"),
            col("angular_velocity"),
            col("velocity"),
            col("torque"),
            col("rotation"),
        );
        let mut text =
            String::from("# Fix print output for fix out\n# t_ms omega_z_rad_s vx_mm_s tq_z theta_rad\n");
        for i in 0..t.len() {
            writeln!(
                text,
                "{:e} {:e} {:e} {:e} {:e}",
                t[i] * 1e3,
                -w[i],
                v[i] * 1e3,
                -torque[i],
                theta[i] * rotation_factor
            )
            .unwrap();
        }
        std::fs::write(dir.join(format!("{}.txt", r.label)), text).unwrap();
    }
    let mut sub = String::from(
        r#"[code]
name = "LAMMPS"
version = "29 Sep 2021"
contact_model = "granular hertz/material"
integrator = "velocity Verlet"

[files]
format = "lammps-print"

[columns.time]
source = "t_ms"
unit = "ms"

[columns.angular_velocity]
source = "omega_z_rad_s"
unit = "rad/s"
sign = -1

[columns.velocity]
source = "vx_mm_s"
unit = "mm/s"

[columns.torque]
source = "tq_z"
unit = "N m"
sign = -1
"#,
    );
    if rotation_factor != 0.0 {
        sub.push_str("\n[columns.rotation]\nsource = \"theta_rad\"\nunit = \"rad\"\n");
    }
    sub.push_str("\n[files.runs]\n");
    for r in &outcome.runs {
        writeln!(sub, "{} = \"{}.txt\"", r.label, r.label).unwrap();
    }
    std::fs::write(dir.join(grade::SUBMISSION), sub).unwrap();
    dir.to_path_buf()
}

#[test]
fn a_lammps_style_incline_grades_and_a_rotation_off_by_one_percent_fails() {
    let (case, outcome, checks) = run("cases/incline-sphere-artigaut2019.toml");
    // No rotation column: integrated from ω by the trapezoid rule.
    let dir = tempfile::tempdir().unwrap();
    lammps_print(&outcome, dir.path(), 0.0);
    let (_, graded_outcome) = grade::outcome(case.as_ref(), Path::new("case.toml"), dir.path()).unwrap();
    assert!(graded_outcome.runs[0].summary["derived"]
        .to_string()
        .contains("rotation"));
    let graded = case.judge(&graded_outcome).unwrap();
    assert!(
        common::failures(&graded).is_empty(),
        "{:#?}",
        common::failures(&graded)
    );
    // Every check of ours has its counterpart, save the transition (a bracket without a search).
    assert_eq!(graded.len(), checks.len() - 1);
    let bracket = graded_outcome.scalar("transition_friction_bracket_deg").unwrap();
    let found = outcome.scalar("transition_friction_deg").unwrap().value;
    assert!(
        (bracket.value - found).abs() <= bracket.uncertainty.unwrap(),
        "{bracket:?}"
    );

    // The code's own rotation, 1 % too large: its checks fail, with the numbers.
    let dir = tempfile::tempdir().unwrap();
    lammps_print(&outcome, dir.path(), 1.01);
    let graded = grade_dir(case.as_ref(), dir.path()).unwrap();
    let failed: Vec<&Check> = graded.iter().filter(|c| !c.passed).collect();
    assert!(
        !failed.is_empty() && failed.iter().all(|c| c.quantity.contains("rotation")),
        "{:#?}",
        common::failures(&graded)
    );
    let worst = failed.iter().map(|c| c.rel_error.unwrap()).fold(0.0, f64::max);
    assert!((worst - 0.01).abs() < 1e-3, "{worst}");
}

#[test]
fn bad_results_are_refused_with_file_line_and_column() {
    let (case, outcome, _) = run("cases/incline-sphere-artigaut2019.toml");
    let dir = tempfile::tempdir().unwrap();
    write_own(dir.path(), &outcome);
    let first = dir.path().join(format!("{}.csv", outcome.runs[0].label));
    let text = std::fs::read_to_string(&first).unwrap();
    let lines: Vec<&str> = text.lines().collect();

    // A truncated last row.
    let cut = format!(
        "{}\n{}\n",
        lines[..lines.len() - 1].join("\n"),
        &lines[lines.len() - 1][..10]
    );
    std::fs::write(&first, cut).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(
        e.contains(&first.display().to_string()) && e.contains(&format!("line {}", lines.len())),
        "{e}"
    );

    // A word where a number belongs.
    let bad = text.replacen(
        lines[3],
        &lines[3].replacen(|c: char| c.is_ascii_digit(), "x", 1),
        1,
    );
    std::fs::write(&first, bad).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(
        e.contains("line 4, column 1 (`time [s]`)") || e.contains("line 4, column"),
        "{e}"
    );

    // Time that goes back.
    let back = text.replacen(lines[3], lines[2], 1);
    std::fs::write(&first, back).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("line 4") && e.contains("does not increase"), "{e}");

    // A unit of the wrong dimension.
    std::fs::write(&first, text.replacen("time [s]", "time [deg]", 1)).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("`deg` is an angle, the column needs a time"), "{e}");

    // A run the case does not ask for, and one it asks for that is missing.
    std::fs::write(&first, &text).unwrap();
    std::fs::write(dir.path().join("friction_99deg.csv"), &text).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("friction_99deg.csv") && e.contains("not a run"), "{e}");
    std::fs::remove_file(dir.path().join("friction_99deg.csv")).unwrap();
    std::fs::remove_file(&first).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("missing") && e.contains(&outcome.runs[0].label), "{e}");
}

/// What a LIGGGHTS deck's `fix ave/time` writes for an FCC cell: a step column, the pressure
/// tensor's diagonal in MPa with tension positive (the sign is declared), and the box lengths.
#[test]
fn a_liggghts_style_fcc_series_grades_from_its_stresses_and_box() {
    let (case, outcome, checks) = run("cases/fcc-triaxial-huang2014.toml");
    let file = cases::load(Path::new("cases/fcc-triaxial-huang2014.toml")).unwrap();
    let spec = file
        .spec
        .as_any()
        .downcast_ref::<cases::fcc::FccSpec>()
        .unwrap()
        .clone();
    let dir = tempfile::tempdir().unwrap();
    let (_, delta0) = spec.isotropic_contact();
    let h0 = (spec.diameter - delta0) / 2f64.sqrt();
    let mut sub = String::from(
        "[code]\nname = \"LIGGGHTS\"\nversion = \"3.8.0\"\n\n[files]\nformat = \"lammps-ave-time\"\ntimestep_s = 1e-7\n\n",
    );
    for (axis, name) in [("sxx", "c_p[1]"), ("syy", "c_p[2]"), ("szz", "c_p[3]")] {
        writeln!(
            sub,
            "[columns.{axis}]\nsource = \"{name}\"\nunit = \"MPa\"\nsign = -1\n"
        )
        .unwrap();
    }
    sub.push_str("[columns.axial_strain]\nsource = \"v_ez\"\nunit = \"1\"\n\n");
    for l in ["lx", "ly", "lz"] {
        writeln!(sub, "[columns.{l}]\nsource = \"v_{l}\"\nunit = \"mm\"\n").unwrap();
    }
    sub.push_str("[files.runs]\n");
    for r in &outcome.runs {
        let run = spec.run_of(&r.label).unwrap();
        let (k, layers) = run.size;
        let col = |n: &str| r.series.column(n).unwrap();
        let (e, sxx, syy, szz, angle) = (
            col("axial_strain"),
            col("sxx"),
            col("syy"),
            col("szz"),
            col("contact_angle"),
        );
        let mut text = String::from(
            "# Time-averaged data for fix s\n# TimeStep v_ez c_p[1] c_p[2] c_p[3] v_lx v_ly v_lz\n",
        );
        for i in 0..e.len() {
            // The box from the contact angle and the axial strain (a = b in the axisymmetric mode).
            let h = h0 * (1.0 - e[i]);
            let a = 2.0 * h * angle[i].to_radians().tan() / 2f64.sqrt();
            writeln!(
                text,
                "{} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                i * 1000,
                e[i],
                -sxx[i] / 1e6,
                -syy[i] / 1e6,
                -szz[i] / 1e6,
                a * k as f64 * 1e3,
                a * k as f64 * 1e3,
                h * layers as f64 * 1e3,
            )
            .unwrap();
        }
        std::fs::write(dir.path().join(format!("{}.txt", r.label)), text).unwrap();
        writeln!(sub, "{} = \"{}.txt\"", r.label, r.label).unwrap();
    }
    std::fs::write(dir.path().join(grade::SUBMISSION), sub).unwrap();
    let (_, graded_outcome) = grade::outcome(case.as_ref(), Path::new("case.toml"), dir.path()).unwrap();
    let graded = case.judge(&graded_outcome).unwrap();
    assert!(
        common::failures(&graded).is_empty(),
        "{:#?}",
        common::failures(&graded)
    );
    let peak = |cs: &[Check]| {
        cs.iter()
            .filter(|c| c.quantity == "peak_stress_ratio")
            .map(|c| c.simulated)
            .collect::<Vec<_>>()
    };
    // The box's height alone gives the layer spacing that the strain-driven check reads.
    let driven = |cs: &[Check]| cs.iter().filter(|c| c.quantity == "stress_strain_driven").count();
    assert_eq!(driven(&graded), driven(&checks));
    assert!(driven(&graded) > 0);
    // The peaks are read from the same stresses: the same numbers, though in MPa and negated.
    let (ours, theirs) = (peak(&checks), peak(&graded));
    assert_eq!(ours.len(), theirs.len());
    for (a, b) in ours.iter().zip(&theirs) {
        assert!((a / b - 1.0).abs() < 1e-12, "{a} {b}");
    }
}

#[test]
fn junit_holds_one_testcase_per_check_and_parses_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::disk_report(dir.path());
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let checks = results["cases"][0]["checks"].as_array().unwrap().len();
    let xml = std::fs::read_to_string(out.join("junit.xml")).unwrap();
    let report = quick_junit::Report::deserialize_from_str(&xml).unwrap();
    assert_eq!(report.test_suites.len(), 1);
    let suite = &report.test_suites[0];
    assert_eq!(suite.test_cases.len(), checks);
    let mut names: Vec<&str> = suite.test_cases.iter().map(|t| t.name.as_str()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), checks, "testcase names are unique");
    assert!(suite
        .test_cases
        .iter()
        .all(|t| t.classname.as_ref().map(|c| c.as_str()) == Some("incline-disk-kebray1995")));
}

/// Output of LAMMPS 29 Sep 2021 (Debian's package) for the Table 1 sphere, from the deck beside
/// it (`fix print`, no accumulated rotation, the spin about y): every check passes, and the
/// transition is bracketed from the sweep's regimes.
#[test]
fn real_lammps_output_of_the_sphere_grades() {
    let file = cases::load(Path::new("cases/incline-sphere-artigaut2019.toml")).unwrap();
    let dir = Path::new("tests/fixtures/lammps-incline");
    let (sub, outcome) = grade::outcome(file.spec.as_ref(), &file.path, dir).unwrap();
    assert_eq!(sub.code.name, "LAMMPS");
    let checks = file.spec.judge(&outcome).unwrap();
    assert_eq!(checks.len(), 35);
    assert!(
        common::failures(&checks).is_empty(),
        "{:#?}",
        common::failures(&checks)
    );
    let bracket = &outcome.scalar("transition_friction_bracket_deg").unwrap().detail["bracket_deg"];
    assert_eq!(bracket, &serde_json::json!([15.0, 17.0]));
    // Each run's regime is classified from its series, as for our runs.
    let regimes: Vec<&str> = outcome
        .runs
        .iter()
        .map(|r| r.summary["regime"].as_str().unwrap())
        .collect();
    assert_eq!(
        regimes,
        ["sliding", "sliding", "sliding", "rolling", "rolling", "rolling", "rolling"]
    );
    assert!(outcome
        .runs
        .iter()
        .all(|r| r.summary["regime"] == r.summary["regime_analytic"]));
}

/// A submission's own ratios and reference are recomputed from its stresses and geometry, never
/// taken on trust; a run that stops short of the case's end is refused.
#[test]
fn derived_columns_must_agree_and_runs_must_reach_their_end() {
    let (case, outcome, _) = run("cases/fcc-triaxial-huang2014.toml");
    let dir = tempfile::tempdir().unwrap();
    write_own(dir.path(), &outcome);
    let sub = dir.path().join(grade::SUBMISSION);
    let text = std::fs::read_to_string(&sub).unwrap();
    std::fs::write(&sub, format!("{text}\n[columns.szz]\nscale = 1.5\n")).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("`stress_ratio`") && e.contains("szz/sxx gives"), "{e}");
    std::fs::write(&sub, &text).unwrap();
    // The reference bent by 1 % near the peak.
    let first = dir.path().join(format!("{}.csv", outcome.runs[0].label));
    let mut series = outcome.runs[0].series.clone();
    let c = series.index("corrected_ratio").unwrap();
    for row in series.rows.iter_mut() {
        row[c] *= 1.01;
    }
    std::fs::write(&first, series.to_csv()).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(
        e.contains("`corrected_ratio`") && e.contains("Thornton's mechanism"),
        "{e}"
    );

    let (case, outcome, _) = run("cases/incline-disk-kebray1995.toml");
    let dir = tempfile::tempdir().unwrap();
    write_own(dir.path(), &outcome);
    let first = dir.path().join(format!("{}.csv", outcome.runs[0].label));
    let mut series = outcome.runs[0].series.clone();
    series.rows.truncate(60);
    std::fs::write(&first, series.to_csv()).unwrap();
    let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
    assert!(e.contains("short of the case's duration"), "{e}");
}

/// A code's series without the energies and the sliding fraction, and its contacts at every
/// sample in `dump local` text: the grader derives both, snapshot by snapshot, and refuses a file
/// that does not match the rows or the map, naming it.
#[test]
fn contacts_dumped_at_the_samples_give_the_energy_and_the_sliding_fraction() {
    let fixture = "tests/fixtures/fcc-modes-small.toml";
    let (case, outcome, _) = run(fixture);
    let dir = tempfile::tempdir().unwrap();
    write_own(dir.path(), &outcome);
    let mut sub = std::fs::read_to_string(dir.path().join(grade::SUBMISSION)).unwrap();
    sub.push_str(
        "\n[files.contacts]\noverlap = \"c_c[7]\"\nnormal_force = [\"c_c[1]\", \"c_c[2]\", \"c_c[3]\"]\ntangential_force = [\"c_c[4]\"]\n\n[files.contacts.runs]\n",
    );
    let mu = 0.3;
    // Per row: 10 touching contacts, s of them at the cap (|f_t| = μ |f_n| to round-off), the
    // others at half of it, and one apart (δ < 0) whose forces must not count.
    let fractions = [0.0, 0.3, 0.8, 1.0];
    let mut expected = Vec::new();
    for r in &outcome.runs {
        let keep: Vec<usize> = (0..r.series.columns.len())
            .filter(|&c| !["elastic_energy", "sliding_fraction"].contains(&r.series.columns[c].name.as_str()))
            .collect();
        let mut series =
            demverify::outcome::Series::new(keep.iter().map(|&c| r.series.columns[c].clone()).collect());
        series.rows = r
            .series
            .rows
            .iter()
            .map(|row| keep.iter().map(|&c| row[c]).collect())
            .collect();
        std::fs::write(dir.path().join(format!("{}.csv", r.label)), series.to_csv()).unwrap();
        let mut dump = String::new();
        let mut energies = Vec::new();
        for (i, _) in series.rows.iter().enumerate() {
            let f = fractions[i % fractions.len()];
            let s = (f * 10.0) as usize;
            writeln!(
                dump,
                "ITEM: TIMESTEP\n{}\nITEM: NUMBER OF ENTRIES\n11\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ENTRIES c_c[1] c_c[2] c_c[3] c_c[4] c_c[5] c_c[6] c_c[7]",
                i * 10
            )
            .unwrap();
            let (fn_, delta) = (0.3 + i as f64 * 1e-3, 1e-7);
            for k in 0..10 {
                // |f_n| = |(0.6, 0.8, 0) fn|.
                let ft = if k < s { mu * fn_ } else { 0.5 * mu * fn_ };
                writeln!(dump, "{:e} {:e} 0 {:e} 0 0 {delta:e}", 0.6 * fn_, -0.8 * fn_, -ft).unwrap();
            }
            writeln!(dump, "5 0 0 5 0 0 -1e-8").unwrap();
            energies.push((10.0 * 0.4 * fn_ * delta, f));
        }
        let name = format!("{}.contacts", r.label);
        std::fs::write(dir.path().join(&name), &dump).unwrap();
        writeln!(sub, "{} = \"{name}\"", r.label).unwrap();
        expected.push((r.label.clone(), energies, dump));
    }
    std::fs::write(dir.path().join(grade::SUBMISSION), &sub).unwrap();
    let (_, graded) = grade::outcome(case.as_ref(), Path::new(fixture), dir.path()).unwrap();
    for ((label, energies, _), run) in expected.iter().zip(&graded.runs) {
        assert_eq!(&run.label, label);
        let (e, f) = (
            run.series.column("elastic_energy").unwrap(),
            run.series.column("sliding_fraction").unwrap(),
        );
        for (i, (want_e, want_f)) in energies.iter().enumerate() {
            assert!(
                (e[i] / want_e - 1.0).abs() < 1e-12,
                "{label} row {i}: {} {want_e}",
                e[i]
            );
            assert_eq!(f[i], *want_f, "{label} row {i}");
        }
        let derived = run.summary["derived"].to_string();
        assert!(
            derived.contains(&format!(
                "elastic_energy (Σ 0.4 |f_n| δ over the touching contacts, from {label}.contacts)"
            )),
            "{derived}"
        );
        assert!(
            derived.contains("sliding_fraction") && derived.contains("μ = 0.3"),
            "{derived}"
        );
    }
    // The plateau is judged again: the sliding fraction is no longer missing.
    let checks = case.judge(&graded).unwrap();
    assert!(checks.iter().any(|c| c.quantity == "plateau_deviation"));

    let (label, _, dump) = &expected[0];
    let file = dir.path().join(format!("{label}.contacts"));
    let refused = |what: &str| {
        let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
        assert!(e.contains(&file.display().to_string()), "{what}: {e}");
        e
    };
    // One snapshot short of the rows.
    let last = dump.rfind("ITEM: TIMESTEP").unwrap();
    std::fs::write(&file, &dump[..last]).unwrap();
    let e = refused("short");
    assert!(
        e.contains("snapshots, but the series of run") && e.contains("snapshot k must be row k"),
        "{e}"
    );
    // A column the map names is not in the file.
    std::fs::write(&file, dump.replace("c_c[7]", "c_c[8]")).unwrap();
    let e = refused("column");
    assert!(e.contains("no column `c_c[7]` (files.contacts.overlap"), "{e}");
    std::fs::write(&file, dump).unwrap();
    assert!(grade_dir(case.as_ref(), dir.path()).is_ok());
    // The map itself: the field named, in submission.toml.
    let path = dir.path().join(grade::SUBMISSION);
    for (bad, field) in [
        (
            sub.replace(
                "tangential_force = [\"c_c[4]\"]",
                "tangential_force = [\"c_c[4]\", \"c_c[5]\"]",
            ),
            "files.contacts.tangential_force",
        ),
        (sub.replace("overlap = ", "overlaps = "), "overlaps"),
        (
            sub.replace(
                &format!("{label} = \"{label}.contacts\""),
                &format!("{label} = \"../{label}.contacts\""),
            ),
            "not a file name inside the folder",
        ),
        (
            sub.replace(
                &format!("{label} = \"{label}.contacts\""),
                "no_such_run = \"x.contacts\"",
            ),
            "files.contacts.runs.no_such_run",
        ),
    ] {
        std::fs::write(&path, &bad).unwrap();
        let e = grade_dir(case.as_ref(), dir.path()).unwrap_err();
        assert!(
            e.contains(&path.display().to_string()) && e.contains(field),
            "{field}: {e}"
        );
    }
    std::fs::write(&path, &sub).unwrap();
    assert!(grade_dir(case.as_ref(), dir.path()).is_ok());
    // A run that stopped (a header without rows) needs no contacts: its code may have stopped
    // before the dump began.
    std::fs::remove_file(&file).unwrap();
    let series = dir.path().join(format!("{label}.csv"));
    let text = std::fs::read_to_string(&series).unwrap();
    std::fs::write(&series, text.lines().next().unwrap()).unwrap();
    let (_, stopped) = grade::outcome(case.as_ref(), Path::new(fixture), dir.path()).unwrap();
    assert!(stopped.runs[0].series.rows.is_empty());
}

/// Our own series with `[law]` appended to their submission.toml, graded as `grade` does.
fn grade_declaring(case: &dyn Case, outcome: &Outcome, law: &str) -> Result<Vec<Check>, String> {
    let dir = tempfile::tempdir().unwrap();
    write_own(dir.path(), outcome);
    let path = dir.path().join(grade::SUBMISSION);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{text}\n[law]\n{law}\n")).unwrap();
    let (sub, graded) =
        grade::outcome(case, Path::new("case.toml"), dir.path()).map_err(|e| e.to_string())?;
    grade::judge(case, &sub, &graded)
}

#[test]
fn a_declared_tangential_spring_is_what_the_fcc_references_integrate() {
    // Our engine's spring is the total one: declared incremental, the exact path and the
    // strain-driven replay part from it before the peak (contacts stuck while their overlaps
    // grow) and those two checks fail; the peak, where every contact slides, still passes.
    let (case, outcome, checks) = run("tests/fixtures/yade-fcc-small.toml");
    assert!(checks.iter().all(|c| c.passed), "{}", as_json(&checks));
    let total = grade_declaring(case.as_ref(), &outcome, "tangential_spring = \"total\"").unwrap();
    assert_eq!(as_json(&total), as_json(&checks));
    let incremental =
        grade_declaring(case.as_ref(), &outcome, "tangential_spring = \"incremental\"").unwrap();
    let failed: Vec<&str> = incremental
        .iter()
        .filter(|c| !c.passed)
        .map(|c| c.quantity.as_str())
        .collect();
    assert_eq!(
        failed,
        ["stress_ratio_path_exact", "stress_strain_driven"],
        "{}",
        as_json(&incremental)
    );
    let path = incremental
        .iter()
        .find(|c| c.quantity == "stress_ratio_path_exact")
        .unwrap();
    assert!(path.abs_error > 1e2 * path.tolerance, "{}", as_json(&incremental));
}

#[test]
fn a_tangential_spring_is_refused_where_no_reference_takes_it_or_misspelt() {
    let (case, outcome, _) = run("cases/impact-chung-ooi2011.toml");
    let e = grade_declaring(case.as_ref(), &outcome, "tangential_spring = \"incremental\"").unwrap_err();
    assert!(
        e.contains("law.tangential_spring") && e.contains("impact") && e.contains(grade::SUBMISSION),
        "{e}"
    );
    let e = grade_declaring(case.as_ref(), &outcome, "tangential_spring = \"linear\"").unwrap_err();
    assert!(
        e.contains("tangential_spring") && e.contains("incremental"),
        "{e}"
    );
    // The incline's body keeps its static overlap: either spring, the same verdicts.
    let (case, outcome, checks) = run("cases/incline-sphere-artigaut2019.toml");
    let incremental =
        grade_declaring(case.as_ref(), &outcome, "tangential_spring = \"incremental\"").unwrap();
    assert_eq!(as_json(&incremental), as_json(&checks));
}
