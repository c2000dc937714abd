//! O'Donovan's bounded block: the face shares, the inner part's stress under isotropic p0, the
//! case's checks, and grading its series.

mod common;

use std::path::Path;

use demverify::analytic::thornton;
use demverify::cases::fcc::bounded::{self, Block, INNER_INSET};
use demverify::cases::fcc::{FccSpec, Mode, RunSpec};
use demverify::cases::{self, Case};
use demverify::grade;
use demverify::outcome::Outcome;
use indicatif::ProgressBar;
use nalgebra::Vector3;

const CASE: &str = "cases/fcc-walls-odonovan2013.toml";

fn spec() -> FccSpec {
    let file = cases::load(Path::new(CASE)).unwrap();
    file.spec.as_any().downcast_ref::<FccSpec>().unwrap().clone()
}

/// Forces on a block's spheres from its current positions.
type Loading<'a> = &'a dyn Fn(&Block, &[Vector3<f64>]) -> Vec<Vector3<f64>>;

/// The inner part's σxx/p0 after `steps` steps of a block whose faces carry `forces` (recomputed
/// from the block's size by `forces` each step).
fn settled_inner(spec: &FccSpec, size: (usize, usize), forces: Loading) -> f64 {
    let (mut world, block) = bounded::lattice(spec, 0.1228, size, spec.timestep);
    world.applied = forces(&block, &world.particles.position);
    world.prepare();
    for _ in 0..3000 {
        world.applied = forces(&block, &world.particles.position);
        world.step();
    }
    let r = bounded::read(&world, &block, INNER_INSET);
    r.inner[(0, 0)] / spec.confining_stress
}

#[test]
fn the_facet_shares_give_p0_inside_and_the_faces_own_cells_do_not() {
    let spec = spec();
    let p0 = spec.confining_stress;
    let size = (9, 10);
    let facets = |b: &Block, x: &[Vector3<f64>]| {
        let mut out = Vec::new();
        bounded::confining_forces(b, x, p0, &mut out);
        out
    };
    let inside = settled_inner(&spec, size, &facets);
    assert!((inside - 1.0).abs() < 1e-9, "facet shares: σxx = {inside} p0");
    // The same total on each face's own square cells (a² mid-face, halved on the face's border):
    // the edges are a facet short and the block settles well below p0 inside.
    let cells = |b: &Block, x: &[Vector3<f64>]| {
        let mut out = Vec::new();
        bounded::confining_forces(b, x, p0, &mut out);
        let (k, layers) = (b.k, b.layers);
        for (site, f) in b.sites.iter().zip(out.iter_mut()) {
            let border = |v: usize, n: usize| if v == 0 || v == n - 1 { 0.5 } else { 1.0 };
            let mut g = Vector3::zeros();
            if site[0] == 0 || site[0] == k - 1 {
                g.x = f.x.signum() * 2.0 * border(site[1], k) * border(site[2], layers);
            }
            if site[1] == 0 || site[1] == k - 1 {
                g.y = f.y.signum() * 2.0 * border(site[0], k) * border(site[2], layers);
            }
            let share = bounded::shares(*site, k, layers);
            // Scale the facet force per axis to the cell share.
            *f = Vector3::new(
                if share.x != 0.0 { f.x * g.x / share.x } else { 0.0 },
                if share.y != 0.0 { f.y * g.y / share.y } else { 0.0 },
                0.0,
            );
        }
        out
    };
    let off = settled_inner(&spec, size, &cells);
    assert!(off < 0.95, "the face's own cells: σxx = {off} p0");
}

#[test]
fn the_case_passes_and_its_checks_can_fail() {
    let (case, checks) = common::run_case(CASE);
    let failed = common::failures(&checks);
    assert!(failed.is_empty(), "{failed:#?}");
    let spec = case.as_any().downcast_ref::<FccSpec>().unwrap();
    let runs = spec.runs().len();
    for quantity in [
        "isotropic_stress_inner",
        "peak_stress_ratio",
        "peak_stress_ratio_corrected",
    ] {
        assert_eq!(
            checks.iter().filter(|c| c.quantity == quantity).count(),
            runs,
            "{quantity}"
        );
    }
    // The inner part meets Thornton; it is not the servo's check that passes it.
    assert!(checks.iter().all(|c| c.quantity != "servo_stress_error"));
    let rigid = thornton::axisymmetric_ratio(0.1228);
    for c in checks.iter().filter(|c| c.quantity == "peak_stress_ratio") {
        assert_eq!(c.analytic, rigid);
        assert!((c.simulated / rigid - 1.0).abs() < 2e-3, "{c:?}");
    }
}

fn run() -> (Box<dyn Case>, Outcome) {
    let file = cases::load(Path::new(CASE)).unwrap();
    let outcome = file.spec.run(&ProgressBar::hidden()).unwrap();
    (file.spec, outcome)
}

#[test]
fn grading_the_series_reproduces_the_verdicts_and_a_bent_series_fails() {
    let (case, outcome) = run();
    let checks = case.judge(&outcome).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for r in &outcome.runs {
        std::fs::write(dir.path().join(format!("{}.csv", r.label)), r.series.to_csv()).unwrap();
    }
    let text = grade::own_submission(&outcome.scalars, Default::default());
    std::fs::write(dir.path().join(grade::SUBMISSION), text).unwrap();
    let (_, graded) = grade::outcome(case.as_ref(), Path::new("case.toml"), dir.path()).unwrap();
    let regraded = case.judge(&graded).unwrap();
    assert_eq!(
        serde_json::to_string(&regraded).unwrap(),
        serde_json::to_string(&checks).unwrap()
    );
    // An inner part 1e-6 off p0 under isotropic p0, or a peak 1 % low, fails.
    let mut bent = outcome.clone();
    let series = &mut bent.runs[0].series;
    let sxx = series.index("sxx").unwrap();
    series.rows[0][sxx] *= 1.0 + 1e-6;
    let ratio = series.index("stress_ratio").unwrap();
    for row in series.rows.iter_mut() {
        row[ratio] *= 0.99;
    }
    let failed: Vec<String> = case
        .judge(&bent)
        .unwrap()
        .into_iter()
        .filter(|c| !c.passed)
        .map(|c| c.quantity)
        .collect();
    for q in [
        "isotropic_stress_inner",
        "peak_stress_ratio",
        "peak_stress_ratio_corrected",
    ] {
        assert!(failed.iter().any(|f| f == q), "{q} must fail: {failed:?}");
    }
}

#[test]
fn the_whole_block_falls_short_of_thornton_less_as_it_grows() {
    let spec = spec();
    let rigid = thornton::axisymmetric_ratio(0.1228);
    let mut last = 0.0;
    for size in [(7, 8), (11, 10)] {
        let run = RunSpec {
            mu: 0.1228,
            mode: Mode::Axisymmetric,
            b: None,
            size,
            timestep_fraction: None,
            confining_stress: None,
        };
        let out = bounded::simulate(&spec, &run, &ProgressBar::hidden()).unwrap();
        let whole = bounded::present::whole_peak(&out).unwrap();
        // Below Thornton by less than the first-order shortfall of its face spheres, 1/k.
        let estimate = rigid * bounded::present::whole_estimate(size.0);
        assert!(whole < rigid && whole > estimate, "k = {}: {whole}", size.0);
        assert!(whole > last, "k = {}: {whole} after {last}", size.0);
        last = whole;
    }
}

#[test]
fn a_bad_bounded_block_is_refused_with_its_field() {
    let text = std::fs::read_to_string(CASE).unwrap();
    let refused = |t: String| {
        cases::parse(Path::new("odonovan.toml"), &t)
            .unwrap_err()
            .to_string()
    };
    let err = refused(text.replace("per_layer = 21", "per_layer = 20"));
    assert!(
        err.contains("sample.per_layer") && err.contains("odd") && err.contains("odonovan.toml"),
        "{err}"
    );
    let err = refused(text.replace("[[7, 8], [9, 10]", "[[7, 8], [4, 10]"));
    assert!(err.contains("sample.reduced_sizes[1][0]"), "{err}");
    let err = refused(text.replace("modes = [\"axisymmetric\"]", "modes = [\"plane_strain\"]"));
    assert!(err.contains("loading.modes") && err.contains("bounded"), "{err}");
}

/// Above this engine's step limit at the block's stiffest contact a mode that flips sign every
/// step grows until contacts open and then saturates: at 0.9 of the textbook critical step the
/// block left its quasi-static motion (kinetic energy 1.4e-5 of the elastic, its ratio 1.96
/// against 2.56) with nothing non-finite. Such a run is caught, not judged; at 0.8 the step is
/// over the limit too but the block stays quasi-static and its peak is Thornton's.
#[test]
fn a_block_that_leaves_its_quasi_static_motion_above_the_step_limit_is_caught() {
    let spec = spec();
    let run = |fraction: f64| study_run(0.1228, fraction);
    let err = bounded::simulate(&spec, &run(0.9), &ProgressBar::hidden()).unwrap_err();
    assert!(
        err.context.contains("unstable") && err.context.contains("quasi-static"),
        "{}",
        err.context
    );
    let out = bounded::simulate(&spec, &run(0.8), &ProgressBar::hidden()).unwrap();
    let over = out.summary["max_timestep_over_critical"].as_f64().unwrap();
    assert!(over > 1.0, "the 0.8 run must reach above the limit: {over}");
    let ratio = out.series.column("stress_ratio").unwrap();
    let peak = ratio.iter().copied().fold(0.0, f64::max);
    let rigid = thornton::axisymmetric_ratio(0.1228);
    assert!((peak / rigid - 1.0).abs() < 2e-3, "{peak} against {rigid}");
}

/// The smallest block's axisymmetric run at `fraction` of the critical step.
fn study_run(mu: f64, fraction: f64) -> RunSpec {
    RunSpec {
        mu,
        mode: Mode::Axisymmetric,
        b: None,
        size: (7, 8),
        timestep_fraction: Some(fraction),
        confining_stress: None,
    }
}

/// O'Donovan's block in a soft material (E = 1e9 Pa, ν = 0.49) at 0.3 of its Rayleigh step, loaded
/// to 5e-3: its overlaps are 25 times steel's.
fn soft_block() -> String {
    std::fs::read_to_string(CASE)
        .unwrap()
        .replace("shear_modulus = 77.82e9 # Pa", "youngs_modulus = 1e9")
        .replace("poisson_ratio = 0.285", "poisson_ratio = 0.49")
        .replace("timestep = 1e-5         # s", "rayleigh_fraction = 0.3")
        .replace("axial_strain = 5e-4", "axial_strain = 5e-3")
}

/// The shipped file's size and confining studies, which the one-run tests leave out.
const SIZE_STUDY: &str = "reduced_sizes = [[7, 8], [9, 10], [11, 10]]";
const CONFINING_STUDY: &str = "confining_study = [3e4, 3e5]";

/// A soft block (E = 1e9 Pa, ν = 0.49) whose isotropic state is already past this engine's step
/// limit at 1.1 of the critical step (1.23 of it at its stiffest contact): settling from rest, its
/// round-off grew from 1e-26 to 1e-8 of the elastic energy and saturated in a block 4.5e-3 off p0,
/// which was then sheared and judged. It is caught while settling; at 0.9 (1.2 of the limit in
/// shear) it settles, and its peak is that of the run at half the step.
#[test]
fn a_block_that_goes_unstable_while_settling_is_caught() {
    let text = soft_block();
    let case = cases::parse(Path::new("soft-block.toml"), &text).unwrap();
    let spec = case.as_any().downcast_ref::<FccSpec>().unwrap().clone();
    let run = |fraction: f64| study_run(0.05, fraction);
    let err = bounded::simulate(&spec, &run(1.1), &ProgressBar::hidden()).unwrap_err();
    assert!(err.context.contains("unstable while settling"), "{}", err.context);
    let peak = |fraction: f64| {
        let out = bounded::simulate(&spec, &run(fraction), &ProgressBar::hidden()).unwrap();
        let ratio = out.series.column("stress_ratio").unwrap();
        ratio.iter().copied().fold(0.0, f64::max)
    };
    let (slow, fast) = (peak(0.5), peak(0.9));
    assert!((fast / slow - 1.0).abs() < 1e-4, "{fast} against {slow}");
}

/// Between walls there is no exact reference to say where the peak lies: a block of μ = 0.6
/// (Thornton's 8.0, reached by 5e-4) loaded to 5e-5 ends on the rise with a few contacts sliding.
/// That is a run too short, one failed `peak_reached`, not a peak far off Thornton.
#[test]
fn a_block_that_ends_on_its_way_up_is_told_so() {
    let text = std::fs::read_to_string(CASE)
        .unwrap()
        .replace("friction = [0.1228]", "friction = [0.6]")
        .replace(SIZE_STUDY, "reduced_sizes = [[7, 8]]")
        .replace(CONFINING_STUDY, "confining_study = []")
        .replace("axial_strain = 5e-4", "axial_strain = 5e-5");
    let case = cases::parse(Path::new("rising.toml"), &text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    let quantities: Vec<&str> = checks.iter().map(|c| c.quantity.as_str()).collect();
    assert_eq!(quantities, ["peak_reached"], "{checks:#?}");
    assert!(!checks[0].passed && checks[0].basis.contains("still rising"));
}

/// A frictionless block between walls, its faces carrying p0 as dead loads, collapses on its way
/// up (the cell's εx − εy mode has the stress's −2σ for its only stiffness): a sphere then moved
/// 5 % of its radius in a step, and the whole case, its μ = 0.6 run too, was an error with no
/// checks. The collapse comes after the block left its quasi-static motion: the run ends there,
/// and its judged part, still rising, is one failed `peak_reached`; the other run stands.
#[test]
fn a_frictionless_block_that_collapses_ends_its_run_and_not_the_case() {
    let text = soft_block()
        .replace("friction = [0.1228]", "friction = [0.0, 0.1228]")
        .replace(SIZE_STUDY, "reduced_sizes = [[7, 8]]")
        .replace(CONFINING_STUDY, "confining_study = []");
    let case = cases::parse(Path::new("frictionless-block.toml"), &text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let frictionless = &outcome.runs[0];
    let ended = frictionless.summary["ended_early"].as_str().unwrap();
    assert!(
        ended.contains("after the block left its quasi-static motion"),
        "{ended}"
    );
    let checks = case.judge(&outcome).unwrap();
    let of = |mu: f64| -> Vec<&str> {
        checks
            .iter()
            .filter(|c| c.params["mu"] == mu)
            .map(|c| c.quantity.as_str())
            .collect()
    };
    assert_eq!(of(0.0), ["peak_reached"]);
    assert!(
        of(0.1228).contains(&"peak_stress_ratio_corrected"),
        "{:?}",
        of(0.1228)
    );
}
