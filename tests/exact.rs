//! The exact affine reference of the FCC lattice: a run agrees with it, a stress off by 1e-4 is
//! caught by it, and another code's stresses alone grade against it.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use demverify::cases;
use demverify::check::Check;
use demverify::grade;
use demverify::outcome::Outcome;
use indicatif::ProgressBar;

const HUANG: &str = "cases/fcc-triaxial-huang2014.toml";

fn load_and_run(path: &Path) -> (Box<dyn cases::Case>, Outcome) {
    let file = cases::load(path).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    (file.spec, outcome)
}

fn huang() -> (Box<dyn cases::Case>, Outcome) {
    load_and_run(Path::new(HUANG))
}

/// A case file's text, loaded and run.
fn run_text(text: &str) -> (Box<dyn cases::Case>, Outcome) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.toml");
    std::fs::write(&path, text).unwrap();
    load_and_run(&path)
}

fn of<'a>(checks: &'a [Check], quantity: &str) -> Vec<&'a Check> {
    checks.iter().filter(|c| c.quantity == quantity).collect()
}

#[test]
fn a_stress_off_by_one_part_in_ten_thousand_fails_the_exact_checks() {
    let (case, mut outcome) = huang();
    let checks = case.judge(&outcome).unwrap();
    for q in [
        "peak_stress_ratio_exact",
        "stress_ratio_path_exact",
        "stress_strain_driven",
    ] {
        let found = of(&checks, q);
        assert_eq!(found.len(), outcome.runs.len(), "{q}");
        assert!(found.iter().all(|c| c.passed), "{q}: {found:#?}");
    }
    // The peak agrees with the reference far inside its 1e-5.
    assert!(of(&checks, "peak_stress_ratio_exact")
        .iter()
        .all(|c| c.rel_error.unwrap() < 1e-8));
    for run in &mut outcome.runs {
        let (szz, ratio) = (
            run.series.index("szz").unwrap(),
            run.series.index("stress_ratio").unwrap(),
        );
        for row in &mut run.series.rows {
            row[szz] *= 1.0 + 1e-4;
            row[ratio] *= 1.0 + 1e-4;
        }
    }
    let bent = case.judge(&outcome).unwrap();
    for q in [
        "peak_stress_ratio_exact",
        "stress_ratio_path_exact",
        "stress_strain_driven",
    ] {
        assert!(of(&bent, q).iter().all(|c| !c.passed), "{q}: {:#?}", of(&bent, q));
    }
    let peak = of(&bent, "peak_stress_ratio_exact")[0];
    assert!((peak.rel_error.unwrap() - 1e-4).abs() < 1e-6, "{peak:#?}");
}

/// A code that writes only the axial strain and the three stresses (no cell lengths, energies or
/// sliding fraction): the deformed-cell value comes from the exact reference's cell, from the
/// case's material and p0 alone, and every check the series supports passes.
#[test]
fn stresses_alone_grade_against_the_exact_reference() {
    let (case, outcome) = huang();
    let dir = tempfile::tempdir().unwrap();
    let mut sub = String::from(
        "[code]\nname = \"in-house\"\nversion = \"1\"\n\n[files]\nformat = \"csv\"\n\n[files.runs]\n",
    );
    for r in &outcome.runs {
        let col = |n: &str| r.series.column(n).unwrap();
        let (e, sxx, syy, szz) = (col("axial_strain"), col("sxx"), col("syy"), col("szz"));
        let mut text = String::from("axial_strain [1],sxx [Pa],syy [Pa],szz [Pa]\n");
        for i in 0..e.len() {
            writeln!(text, "{:e},{:e},{:e},{:e}", e[i], sxx[i], syy[i], szz[i]).unwrap();
        }
        std::fs::write(dir.path().join(format!("{}.csv", r.label)), text).unwrap();
        writeln!(sub, "{} = \"{}.csv\"", r.label, r.label).unwrap();
    }
    std::fs::write(dir.path().join(grade::SUBMISSION), sub).unwrap();
    let (_, graded) = grade::outcome(case.as_ref(), Path::new(HUANG), dir.path()).unwrap();
    for run in &graded.runs {
        let derived = run.summary["derived"].as_array().unwrap();
        assert!(
            derived.iter().any(|d| d
                .as_str()
                .unwrap()
                .starts_with("lx (not given: the exact affine reference")),
            "{derived:?}"
        );
    }
    let checks = case.judge(&graded).unwrap();
    assert!(
        common::failures(&checks).is_empty(),
        "{:#?}",
        common::failures(&checks)
    );
    assert_eq!(
        of(&checks, "peak_stress_ratio_corrected").len(),
        outcome.runs.len()
    );
    assert_eq!(of(&checks, "peak_stress_ratio_exact").len(), outcome.runs.len());
    // The reference's own cell drives nothing.
    assert!(of(&checks, "stress_strain_driven").is_empty());
}

/// A case nobody shipped: another material (a glass, G = 26 GPa, ν = 0.23) at 200 kPa, in plane
/// strain and true triaxial. Every check passes, the exact ones included, and the friction's
/// angle to its slip at the peak — what the deformed-cell value leaves out — is the reference's
/// to 2e-3°, and not zero.
#[test]
fn another_material_in_plane_strain_meets_the_exact_reference_and_its_friction_angle() {
    let text = r#"
id = "fcc-glass-plane-strain"
kind = "fcc-triaxial"
title = "glass FCC, plane strain and true triaxial"
reference = "test"

[particle]
diameter = 1e-3
density = 2500.0

[contact]
model = "hertz-mindlin"
shear_modulus = 2.6e10
poisson_ratio = 0.23

[sample]
per_layer = 4
layers = 4
boundary = "periodic"

[loading]
confining_stress = 2e5
strain_rate = 0.25
axial_strain = 0.003
modes = ["plane_strain", "true_triaxial"]
b = [0.5]

[sweep]
friction = [0.25, 0.35]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.2
"#;
    let (case, outcome) = run_text(text);
    let checks = case.judge(&outcome).unwrap();
    let mut failed = String::new();
    for c in checks.iter().filter(|c| !c.passed) {
        writeln!(
            failed,
            "{} {:?}: {} vs {}",
            c.quantity, c.params, c.simulated, c.analytic
        )
        .unwrap();
    }
    assert!(failed.is_empty(), "{failed}");
    let exact = of(&checks, "peak_stress_ratio_exact");
    assert_eq!(exact.len(), 4);
    for c in exact {
        let angles = &c.detail.as_ref().unwrap()["extra"]["friction_slip_angle_deg"];
        let (reference, run) = (
            angles["reference"].as_f64().unwrap(),
            angles["run"].as_f64().unwrap(),
        );
        assert!(reference > 0.01, "{:?}: {reference}", c.params);
        assert!(
            (run - reference).abs() < 2e-3,
            "{:?}: {run} vs {reference}",
            c.params
        );
    }
}

/// Contacts that start sliding between two samples turn the lateral path within a few steps, a
/// corner the samples cut: an undamped true-triaxial lattice (b = 0.9, μ = 0.05, 200 samples)
/// departed from a four-sample cubic through its record by 1.6e-4 of p0 there, beyond the
/// half-density bound of 1.1e-4, while 400 and 800 samples converged to it (1.9e-5, 4.9e-6). The
/// run records an extra sample where its sliding contacts change, the replay follows the recorded
/// slopes and the corner, and the check passes; a stress off by 2e-4 of p0 from the first sliding
/// sample on still fails it.
#[test]
fn a_record_through_the_onset_of_sliding_is_replayed_along_its_corner() {
    let text = true_triaxial_lattice(1.0, 0.05);
    let (case, mut outcome, checks) = run_passing(&text);
    let driven = of(&checks, "stress_strain_driven")[0];
    assert!(driven.abs_error < 0.5 * driven.tolerance, "{driven:#?}");
    // The extra sample: the onset of sliding sits closer to a neighbour than the regular spacing.
    let series = &outcome.runs[0].series;
    let (strain, sliding) = (
        series.column("axial_strain").unwrap(),
        series.column("sliding_fraction").unwrap(),
    );
    let onset = sliding.iter().position(|&s| s > 0.0).unwrap();
    let mut all: Vec<f64> = strain.windows(2).map(|w| w[1] - w[0]).collect();
    all.sort_by(f64::total_cmp);
    let regular = all[all.len() / 2];
    let gaps = [
        strain[onset] - strain[onset - 1],
        strain[onset + 1] - strain[onset],
    ];
    assert!(
        gaps.iter().any(|&g| g < 0.9 * regular),
        "{gaps:?} against {regular}"
    );
    let syy = outcome.runs[0].series.index("syy").unwrap();
    for row in &mut outcome.runs[0].series.rows[onset..] {
        row[syy] += 2e-4 * 2e5;
    }
    let bent = case.judge(&outcome).unwrap();
    let driven = of(&bent, "stress_strain_driven")[0];
    assert!(!driven.passed, "{driven:#?}");
}

/// A damped lattice (e = 0.5, μ = 0.45, b = 0.9) whose peak comes where a second contact family
/// starts sliding: its regular samples left the homogeneous motion between the last one on the
/// rise and the reference's peak, so no peak was judged; the extra sample at the change holds the
/// peak, with the servo still catching up there (6.8e-5 of p0), and the peak checks admit twice
/// that error (a σxx off by e moves σzz/σxx by at most 2e). A ratio off by twice that allowance at
/// the peak still fails.
#[test]
fn a_peak_where_a_contact_family_starts_sliding_is_judged_at_its_own_sample() {
    let text = true_triaxial_lattice(0.5, 0.45);
    let (case, mut outcome, checks) = run_passing(&text);
    let exact = of(&checks, "peak_stress_ratio_exact")[0];
    let at = exact.detail.as_ref().unwrap()["extra"]["axial_strain"]
        .as_f64()
        .unwrap();
    let series = &outcome.runs[0].series;
    let (strain, sliding, servo) = (
        series.column("axial_strain").unwrap(),
        series.column("sliding_fraction").unwrap(),
        series.column("servo_error").unwrap(),
    );
    let peak = strain.iter().position(|&e| e == at).unwrap();
    assert_ne!(
        sliding[peak],
        sliding[peak - 1],
        "the peak sample is where a family joins"
    );
    let allowed = 1e-5 + 2.0 * servo[peak].abs();
    assert!(
        (exact.tolerance - allowed).abs() < 1e-12 && allowed > 2e-5,
        "{exact:#?}"
    );
    assert!(
        exact.basis.contains("for the servo's error at the peak sample"),
        "{}",
        exact.basis
    );
    let column = series.index("stress_ratio").unwrap();
    outcome.runs[0].series.rows[peak][column] *= 1.0 + 2.0 * allowed;
    let bent = case.judge(&outcome).unwrap();
    assert!(!of(&bent, "peak_stress_ratio_exact")[0].passed);
}

/// A case file's text run and judged, every check passing.
fn run_passing(text: &str) -> (Box<dyn cases::Case>, Outcome, Vec<Check>) {
    let (case, outcome) = run_text(text);
    let checks = case.judge(&outcome).unwrap();
    assert!(
        common::failures(&checks).is_empty(),
        "{:#?}",
        common::failures(&checks)
    );
    (case, outcome, checks)
}

/// A 4×4×4 lattice of our own (E 2e10 Pa, ν 0, 200 kPa) in true triaxial at b = 0.9, 0.03 /s.
fn true_triaxial_lattice(restitution: f64, mu: f64) -> String {
    format!(
        r#"
id = "fcc-true-triaxial-b09"
kind = "fcc-triaxial"
title = "FCC, true triaxial near plane strain"
reference = "test"

[particle]
diameter = 0.01
density = 3000.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 2e10
poisson_ratio = 0.0
restitution = {restitution:?}

[sample]
per_layer = 4
layers = 4
boundary = "periodic"

[loading]
confining_stress = 2e5
strain_rate = 0.03
axial_strain = 0.006
modes = ["true_triaxial"]
b = [0.9]

[sweep]
friction = [{mu:?}]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.2
"#
    )
}
