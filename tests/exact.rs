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

fn huang() -> (Box<dyn cases::Case>, Outcome) {
    let file = cases::load(Path::new(HUANG)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    (file.spec, outcome)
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
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("glass.toml");
    std::fs::write(&path, text).unwrap();
    let file = cases::load(&path).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    let checks = file.spec.judge(&outcome).unwrap();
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
