//! The periodic cell, the FCC lattice and the triaxial servo.

use std::path::Path;
use std::process::Command;

use demverify::analytic::{hertz, thornton};
use demverify::cases;
use demverify::cases::fcc::{self, lattice, FccSpec, Mode, RunSpec};
use demverify::engine::{Cell, Dimension, HertzMindlin, World};
use indicatif::ProgressBar;

mod common;
use nalgebra::Vector3;

const SMALL: &str = r#"
id = "fcc-small"
kind = "fcc-triaxial"
title = "small FCC"
reference = "test"

[particle]
diameter = 2.0
density = 1e4

[contact]
model = "hertz-mindlin"
shear_modulus = 2.92e10
poisson_ratio = 0.20

[sample]
per_layer = 4
layers = 4
boundary = "periodic"

[loading]
confining_stress = 1e5
strain_rate = 2.5e-4
axial_strain = 0.002
modes = ["axisymmetric"]

[sweep]
friction = [0.2, 0.4]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.2
"#;

fn small(text: &str) -> FccSpec {
    let case = cases::parse(Path::new("fcc-small.toml"), text).unwrap();
    case.as_any().downcast_ref::<FccSpec>().unwrap().clone()
}

fn law() -> HertzMindlin {
    let (e, nu) = (7e10, 0.2);
    HertzMindlin::new(
        hertz::effective_modulus(e, nu, e, nu),
        hertz::effective_shear_modulus(e, nu, e, nu),
        hertz::restitution_beta(0.5),
        0.3,
    )
}

/// Two spheres at a given place in a deforming periodic cell; returns the force on the first
/// after some steps.
fn pair_force(first: Vector3<f64>, offset: Vector3<f64>) -> Vector3<f64> {
    let mut world = World::new(Dimension::Three, law(), 1e-5);
    let mut cell = Cell::periodic(Vector3::new(10.0, 10.0, 10.0));
    cell.strain_rate = Vector3::new(0.003, -0.002, -0.005);
    let mut second = first + offset;
    cell.wrap(&mut second);
    world.cell = Some(cell);
    let m = 1e4 * 4.0 / 3.0 * std::f64::consts::PI;
    for (x, v) in [
        (first, Vector3::new(0.01, 0.02, 0.0)),
        (second, Vector3::new(-0.01, 0.0, 0.03)),
    ] {
        let i = world.particles.push(x, 1.0, m, 0.4 * m);
        world.particles.velocity[i] = v;
        world.particles.angular_velocity[i] = Vector3::new(0.0, 0.1, 0.0);
    }
    for _ in 0..200 {
        world.step();
    }
    world.particles.force[0]
}

#[test]
fn a_pair_across_the_boundary_feels_what_it_feels_inside() {
    let offset = Vector3::new(1.999, 0.05, -0.02);
    let inside = pair_force(Vector3::new(5.0, 5.0, 5.0), offset);
    let across = pair_force(Vector3::new(9.2, 9.98, 0.01), offset);
    assert!(inside.norm() > 0.0);
    assert!(
        (inside - across).norm() <= 1e-9 * inside.norm(),
        "{inside:?} vs {across:?}"
    );
}

/// The small sample at its isotropic state, forces evaluated, and the cell's volume.
fn prepared_lattice() -> (FccSpec, World<HertzMindlin>, f64) {
    let spec = small(SMALL);
    let mut world = lattice(&spec, 0.3, (4, 4), spec.timestep);
    world.prepare();
    let volume = world.cell.as_ref().unwrap().volume();
    (spec, world, volume)
}

/// The servo's steps sum the virial's diagonal only; their shear components must not pass for
/// values, and a step with diagnostics gives them back.
#[test]
fn shear_stress_is_summed_with_diagnostics_only() {
    let (_, mut world, volume) = prepared_lattice();
    let full = world.stress(volume);
    world.requests.diagnostics = false;
    world.step();
    let lean = world.stress(volume);
    for a in 0..3 {
        assert!((lean[(a, a)] / full[(a, a)] - 1.0).abs() < 1e-6, "σ_{a}{a}");
        for b in (0..3).filter(|&b| b != a) {
            assert!(
                lean[(a, b)].is_nan(),
                "σ_{a}{b} = {} without diagnostics",
                lean[(a, b)]
            );
        }
    }
    world.requests.diagnostics = true;
    world.step();
    let back = world.stress(volume);
    assert!(back.iter().all(|s| s.is_finite()), "{back:?}");
}

#[test]
fn isotropic_lattice_has_equal_diagonal_stress_and_hertz_contacts() {
    let (spec, world, volume) = prepared_lattice();
    let sigma = world.stress(volume);
    let p0 = spec.confining_stress;
    for a in 0..3 {
        assert!(
            (sigma[(a, a)] / p0 - 1.0).abs() < 1e-9,
            "σ_{a}{a} = {}",
            sigma[(a, a)]
        );
        for b in 0..3 {
            if a != b {
                assert!(sigma[(a, b)].abs() < 1e-9 * p0, "σ_{a}{b} = {}", sigma[(a, b)]);
            }
        }
    }
    let e_star = world.law.e_star;
    let mut contacts = 0;
    for (_, o) in world.touching_pairs() {
        let hertz = 4.0 / 3.0 * e_star * (0.5f64).sqrt() * o.overlap.powf(1.5);
        assert!((o.normal_force / hertz - 1.0).abs() < 1e-12);
        contacts += 1;
    }
    assert_eq!(contacts, 6 * world.particles.len(), "12 contacts per sphere");
}

#[test]
fn triaxial_peaks_and_servo_and_blocked_rotations() {
    let spec = small(SMALL);
    let progress = ProgressBar::hidden();
    for mu in [0.2, 0.4] {
        let run = fcc::simulate(
            &spec,
            &RunSpec {
                mu,
                mode: Mode::Axisymmetric,
                b: None,
                size: (4, 4),
                timestep_fraction: None,
                confining_stress: None,
            },
            &progress,
        )
        .unwrap();
        let ratio = run.series.column("stress_ratio").unwrap();
        let corrected = run.series.column("corrected_ratio").unwrap();
        let (peak, at) = ratio
            .iter()
            .enumerate()
            .fold((0.0, 0), |acc, (i, &r)| if r > acc.0 { (r, i) } else { acc });
        let rigid = thornton::axisymmetric_ratio(mu);
        assert!(
            (peak / rigid - 1.0).abs() < 3e-3,
            "μ {mu}: peak {peak} vs rigid {rigid}"
        );
        assert!(
            (peak / corrected[at] - 1.0).abs() < 1e-6,
            "μ {mu}: {peak} vs corrected {}",
            corrected[at]
        );
        let servo = run.series.column("servo_error_max").unwrap();
        assert!(
            servo.iter().all(|e| e.abs() < 5e-3),
            "the servo lost σxx by more than 0.5 %"
        );
        assert!(run.summary["max_servo_error"].as_f64().unwrap() < 5e-3);
    }
    // Rotations blocked: angular velocities stay exactly zero.
    let mut world = lattice(&spec, 0.3, (4, 4), spec.timestep);
    world.cell.as_mut().unwrap().strain_rate = Vector3::new(1e-3, 1e-3, -2e-3);
    for _ in 0..500 {
        world.step();
    }
    assert!(world
        .particles
        .angular_velocity
        .iter()
        .all(|w| *w == Vector3::zeros()));
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // 6 × 6 × 8 = 288 spheres: over 1,000 listed pairs, so the force loop runs in several chunks.
    let dir = tempfile::tempdir().unwrap();
    let text = SMALL
        .replace("per_layer = 4\nlayers = 4", "per_layer = 6\nlayers = 8")
        .replace("axial_strain = 0.002", "axial_strain = 0.0005")
        .replace("friction = [0.2, 0.4]", "friction = [0.3]");
    let file = dir.path().join("case.toml");
    std::fs::write(&file, text).unwrap();
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("out{threads}"));
        let status = Command::new(env!("CARGO_BIN_EXE_demverify"))
            .args(["run", "--threads", threads])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            status.status.code().is_some(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        let results: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
        let checks = results["cases"][0]["checks"].clone();
        let csv = std::fs::read(out.join("data/fcc-small/axisymmetric_mu0p3.csv")).unwrap();
        outputs.push((checks, csv));
    }
    assert!(outputs[0].0.as_array().is_some_and(|c| !c.is_empty()));
    assert_eq!(
        outputs[0].0, outputs[1].0,
        "checks differ between 1 and 2 threads"
    );
    assert!(
        outputs[0].1 == outputs[1].1,
        "series differ between 1 and 2 threads"
    );
}

#[test]
fn fcc_case_files_pass_every_check() {
    for path in [
        "cases/fcc-triaxial-knight2014.toml",
        "cases/fcc-triaxial-huang2014.toml",
        "cases/fcc-truetriaxial-barreto2009.toml",
        "cases/fcc-walls-otsubo2016.toml",
    ] {
        let (_, checks) = common::run_case(path);
        let failed = common::failures(&checks);
        assert!(!checks.is_empty() && failed.is_empty(), "{path}: {failed:#?}");
    }
}

/// Between walls the column's own lateral stress (what the servo holds) is the lattice's times
/// (L − 1)h/((L − 1)h + 2(r − δ_w)) once the in-layer contacts open: the interior measure is what
/// meets Thornton, the whole column is off by that factor.
#[test]
fn wall_column_differs_from_its_interior_by_the_end_layers() {
    let file = cases::load(Path::new("cases/fcc-walls-otsubo2016.toml")).unwrap();
    let spec = file.spec.as_any().downcast_ref::<FccSpec>().unwrap().clone();
    let size = spec.reduced;
    let run = RunSpec {
        mu: 0.3,
        mode: Mode::Axisymmetric,
        b: None,
        size,
        timestep_fraction: None,
        confining_stress: None,
    };
    let out = fcc::simulate(&spec, &run, &ProgressBar::hidden()).unwrap();
    // The walls' check is judged from the series: the walls' σzz after the ramp, nothing else.
    let mismatch = fcc::wall_stress_mismatch(&spec, &run, &out.series).unwrap();
    assert!(mismatch > 0.0 && mismatch < spec.tolerances.walls, "{mismatch}");
    let (strain, wall) = (
        out.series.index("axial_strain").unwrap(),
        out.series.index("wall_szz").unwrap(),
    );
    let after = run.after_ramp_strain(&spec);
    let last_in_ramp = out.series.rows.iter().rposition(|r| r[strain] <= after).unwrap();
    let mut bent = out.series.clone();
    bent.rows[last_in_ramp][wall] *= 1.5;
    assert_eq!(fcc::wall_stress_mismatch(&spec, &run, &bent), Some(mismatch));
    bent.rows[last_in_ramp + 1][wall] *= 1.01;
    let worse = fcc::wall_stress_mismatch(&spec, &run, &bent).unwrap();
    assert!(worse > 9e-3 && worse > spec.tolerances.walls, "{worse}");
    let col = |n: &str| out.series.column(n).unwrap();
    let (ratio, sxx, servo) = (col("stress_ratio"), col("sxx"), col("servo_error"));
    let peak = (0..ratio.len())
        .max_by(|&a, &b| ratio[a].total_cmp(&ratio[b]))
        .unwrap();
    let rigid = thornton::axisymmetric_ratio(0.3);
    assert!(
        (ratio[peak] / rigid - 1.0).abs() < 3e-3,
        "interior peak {}",
        ratio[peak]
    );
    let (_, delta) = spec.isotropic_contact();
    let h = (spec.diameter - delta) / 2f64.sqrt();
    let layers = size.1 as f64;
    let gap = spec.radius() - spec.wall_overlap();
    let expected = (layers - 1.0) * h / ((layers - 1.0) * h + 2.0 * gap);
    let column = spec.confining_stress * (1.0 + servo[peak]);
    let measured = column / sxx[peak];
    assert!(
        (measured / expected - 1.0).abs() < 1e-3,
        "column/interior σxx {measured} vs {expected}"
    );
    assert!(measured < 0.94, "the end layers must show: {measured}");
}

#[test]
fn a_bad_boundary_or_mode_is_refused_with_its_field() {
    let refused = |text: &str| {
        cases::parse(Path::new("fcc-small.toml"), text)
            .unwrap_err()
            .to_string()
    };
    let err = refused(&SMALL.replace("boundary = \"periodic\"", "boundary = \"walls-x\""));
    assert!(
        err.contains("sample.boundary") && err.contains("walls-z"),
        "{err}"
    );
    let err = refused(
        &SMALL
            .replace("boundary = \"periodic\"", "boundary = \"walls-z\"")
            .replace("modes = [\"axisymmetric\"]", "modes = [\"plane_strain\"]"),
    );
    assert!(
        err.contains("loading.modes") && err.contains("fcc-small.toml"),
        "{err}"
    );
    // A b that no mode reads was once run as a plain triaxial test.
    let err = refused(&SMALL.replace(
        "modes = [\"axisymmetric\"]",
        "modes = [\"axisymmetric\"]\nb = [0.5]",
    ));
    assert!(
        err.contains("loading.b") && err.contains("true_triaxial"),
        "{err}"
    );
}

/// Above one block of particles a step runs on a team of threads (and above `PARALLEL_MIN` its
/// per-particle passes too): 2,400 spheres (four blocks, per-particle passes on one thread) and
/// 9,000, sheared, with rotations blocked and free, must give the same bits on 1, 2 and 3 threads.
#[test]
fn a_large_sample_steps_to_the_same_bits_on_any_number_of_threads() {
    let spec = small(SMALL);
    for ((per_layer, layers), blocked) in [((10, 24), true), ((15, 40), true), ((15, 40), false)] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut world = lattice(&spec, 0.3, (per_layer, layers), spec.timestep);
            world.params.rotations_blocked = blocked;
            world.cell.as_mut().unwrap().strain_rate = Vector3::new(30.0, 20.0, -50.0);
            // A deterministic scatter of velocities, so that every contact slides or sticks its own way.
            for (i, v) in world.particles.velocity.iter_mut().enumerate() {
                let s = ((i * 7919) % 1000) as f64 / 1000.0 - 0.5;
                *v = Vector3::new(s, -0.7 * s, 0.3 * s) * 1e-2;
            }
            pool.install(|| {
                for _ in 0..40 {
                    world.step();
                }
            });
            world
        };
        let one = run(1);
        let blocks = one.neighbors.interior.len() - 1;
        assert!(blocks > 1, "{} spheres in one block", one.particles.len());
        assert!(one.neighbors.cross_start() < one.neighbors.pairs.len());
        assert!(one.particles.force.iter().any(|f| f.norm() > 0.0));
        for threads in [2, 3] {
            let other = run(threads);
            let what = format!("{threads} threads against 1, rotations blocked: {blocked}");
            // Bits, not values: a zero's sign too (one thread adds the cross pairs itself).
            let bits = |v: &[Vector3<f64>]| v.iter().map(|x| x.map(f64::to_bits)).collect::<Vec<_>>();
            let p = (&one.particles, &other.particles);
            assert_eq!(bits(&p.0.position), bits(&p.1.position), "{what}");
            assert_eq!(bits(&p.0.velocity), bits(&p.1.velocity), "{what}");
            assert_eq!(bits(&p.0.angular_velocity), bits(&p.1.angular_velocity), "{what}");
            assert_eq!(bits(&p.0.force), bits(&p.1.force), "{what}");
            assert_eq!(bits(&p.0.torque), bits(&p.1.torque), "{what}");
            assert_eq!(
                bits(&one.neighbors.history),
                bits(&other.neighbors.history),
                "{what}"
            );
            assert_eq!(
                one.sums.virial.map(f64::to_bits),
                other.sums.virial.map(f64::to_bits),
                "{what}"
            );
        }
    }
}

/// A steel column loaded too fast for the walls' waves to die out leaves its quasi-static part on
/// the way up, before any contact slides: one failed check that says so, not a 67 % "error" of a
/// peak judged on the ramp. At a fifth of the rate it slides quasi-statically and is judged.
#[test]
fn a_column_loaded_too_fast_is_told_so_not_judged_on_the_way_up() {
    let text = |rate: f64| {
        format!(
            r#"
id = "steel-column"
kind = "fcc-triaxial"
title = "Steel column between walls"
reference = "test"

[particle]
diameter = 0.01
density = 7850.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 2.1e11
poisson_ratio = 0.3

[sample]
per_layer = 4
layers = 20
boundary = "walls-z"

[loading]
confining_stress = 1e5
strain_rate = {rate}
axial_strain = 0.002
modes = ["axisymmetric"]

[sweep]
friction = [0.3]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.2
"#
        )
    };
    let judged = |rate: f64| {
        let case = cases::parse(Path::new("steel-column.toml"), &text(rate)).unwrap();
        let outcome = case.run(&ProgressBar::hidden()).unwrap();
        case.judge(&outcome).unwrap()
    };
    let fast = judged(0.05);
    assert_eq!(fast.len(), 1, "{fast:#?}");
    assert_eq!(fast[0].quantity, "slides_while_quasi_static");
    assert!(
        !fast[0].passed && fast[0].basis.contains("strain_rate"),
        "{:?}",
        fast[0]
    );
    let slow = judged(0.01);
    assert!(
        slow.iter().all(|c| c.quantity != "slides_while_quasi_static"),
        "{slow:#?}"
    );
    assert!(
        slow.iter().any(|c| c.quantity == "peak_stress_ratio" && c.passed),
        "{slow:#?}"
    );
}

/// Growth of a 1e-12 m/s velocity noise over 6,000 steps of the isotropic 128-sphere lattice at
/// `fraction` of its own critical step.
fn noise_growth(spec: &FccSpec, fraction: f64) -> f64 {
    let dt = fraction * spec.engine_isotropic_critical_step();
    let mut world = lattice(spec, 0.3, (4, 8), dt);
    let mut seed = 11u64;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let noise = 1e-12;
    for v in world.particles.velocity.iter_mut() {
        *v = Vector3::new(rand(), rand(), rand()) * noise;
    }
    world.prepare();
    world.steps(6000);
    world
        .particles
        .velocity
        .iter()
        .map(|v| v.norm())
        .fold(0.0, f64::max)
        / noise
}

/// The lattice's critical step holds on the engine with local damping (which predicts the
/// velocities the contacts see, so the tangential springs count twice, and adds α of the force in
/// the mode that flips sign) and with dashpots: stable at 0.97 of it, unstable at 1.03. The step
/// of the undamped lattice, 2/√(8(k_n + k_t)/m) (`isotropic_critical_step`), is 1.42 times it at α = 0.2.
#[test]
fn the_lattice_critical_step_holds_on_the_engine() {
    let base = small(SMALL);
    for (alpha, restitution, poisson) in [
        (0.2, 1.0, 0.2),
        (0.0, 1.0, 0.2),
        (0.7, 1.0, 0.45),
        (0.0, 0.3, 0.2),
        (0.2, 0.3, 0.2),
    ] {
        let mut spec = base.clone();
        spec.local_damping = alpha;
        spec.restitution = restitution;
        spec.poisson_ratio = poisson;
        let what = format!("α = {alpha}, e = {restitution}, ν = {poisson}");
        let below = noise_growth(&spec, 0.97);
        let above = noise_growth(&spec, 1.03);
        assert!(
            below < 100.0,
            "{what}: the noise grew {below:.3e} times at 0.97 of the critical step"
        );
        assert!(
            above > 1e4,
            "{what}: the noise grew only {above:.3e} times at 1.03 of the critical step"
        );
    }
    let undamped = {
        let mut s = base.clone();
        s.local_damping = 0.0;
        s.engine_isotropic_critical_step()
    };
    assert!((undamped / base.isotropic_critical_step() - 1.0).abs() < 1e-9);
    let ratio = undamped / base.engine_isotropic_critical_step();
    assert!((ratio - 1.42).abs() < 0.01, "{ratio}");
}

/// A time step under the undamped lattice's 2/ω_max but above this engine's limit with local
/// damping is refused, naming the field; without local damping it is accepted.
#[test]
fn a_step_above_the_engine_s_lattice_limit_is_refused() {
    let textbook = small(SMALL).critical_step();
    let with_step = |damping: f64| {
        SMALL
            .replace(
                "rayleigh_fraction = 0.2",
                &format!("timestep = {:e}", 0.8 * textbook),
            )
            .replace("local_damping = 0.2", &format!("local_damping = {damping}"))
    };
    let refused = match cases::parse(Path::new("fcc-small.toml"), &with_step(0.2)) {
        Ok(_) => panic!("0.8 of 2/ω_max with local damping 0.2 is above the engine's limit"),
        Err(e) => e.to_string(),
    };
    assert!(
        refused.contains("numerics.timestep") && refused.contains("this engine's critical step"),
        "{refused}"
    );
    assert!(cases::parse(Path::new("fcc-small.toml"), &with_step(0.0)).is_ok());
}

/// A run too short for its peak holds a ratio on the rise: it is one failed `peak_reached`
/// check, not a peak judged against Thornton with the reference's departure at that strain
/// admitted (which passed a ratio of 1.53 against 3.71 with a tolerance of 59 %).
#[test]
fn a_run_that_ends_before_its_peak_is_told_so() {
    let judged = |strain: &str| {
        let text = SMALL
            .replace("axial_strain = 0.002", &format!("axial_strain = {strain}"))
            .replace("friction = [0.2, 0.4]", "friction = [0.3]");
        let case = cases::parse(Path::new("fcc-small.toml"), &text).unwrap();
        let outcome = case.run(&ProgressBar::hidden()).unwrap();
        case.judge(&outcome).unwrap()
    };
    let short = judged("1e-4");
    assert_eq!(short.len(), 1, "{short:#?}");
    assert!(
        short[0].quantity == "peak_reached" && !short[0].passed && short[0].basis.contains("axial_strain"),
        "{:?}",
        short[0]
    );
    let long = judged("0.002");
    assert!(long.iter().all(|c| c.quantity != "peak_reached"), "{long:#?}");
    assert!(
        long.iter().any(|c| c.quantity == "peak_stress_ratio" && c.passed),
        "{long:#?}"
    );
}

/// Dashpots (restitution 0.5): the servo is told of the stress they add at a strain rate, so the
/// cell settles and the peak agrees with Thornton's mechanism and the exact reference (the servo
/// lost the cell in consolidation at restitution 0.9 before).
#[test]
fn a_lattice_with_dashpots_is_held_by_its_servo() {
    let text = SMALL
        .replace("poisson_ratio = 0.20", "poisson_ratio = 0.20\nrestitution = 0.5")
        .replace("friction = [0.2, 0.4]", "friction = [0.3]");
    let case = cases::parse(Path::new("fcc-small.toml"), &text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    assert!(checks.iter().all(|c| c.passed), "{checks:#?}");
    for q in [
        "peak_stress_ratio",
        "peak_stress_ratio_exact",
        "servo_stress_error",
    ] {
        assert!(checks.iter().any(|c| c.quantity == q), "{q}: {checks:#?}");
    }
}

/// The servo's tangent against the lattice itself: a central difference of the stress over one
/// step of a small affine strain, for the frictionless lattice (no tangential springs, so the
/// tangent is exact). The stress the strain carries along (V σ (1 − 2δ), f_n/l on the cross term)
/// is about σ/C = 1e-3 of it: the material stiffness alone misses by that much, where the whole
/// tangent agrees to the difference's own error.
#[test]
fn the_servo_tangent_is_the_lattice_s_own() {
    let spec = small(SMALL);
    let mut world = lattice(&spec, 0.0, (4, 4), spec.timestep);
    world.requests.stiffness = true;
    world.prepare();
    let dt = spec.timestep;
    let volume = world.cell.as_ref().unwrap().volume();
    let tangent = world.sums.stiffness / volume;
    let sigma = world.stress(volume);
    for mode in [Vector3::new(1.0, -1.0, 0.0), Vector3::new(1.0, 0.3, -0.7)] {
        let e = 1e-9;
        let strained = |sign: f64| {
            let mut w = world.clone();
            w.cell.as_mut().unwrap().strain_rate = mode * (sign * e / dt);
            w.step();
            let v = w.cell.as_ref().unwrap().volume();
            w.stress(v)
        };
        let (plus, minus) = (strained(1.0), strained(-1.0));
        let predicted = -(tangent * mode) * e;
        for a in 0..3 {
            let measured = 0.5 * (plus[(a, a)] - minus[(a, a)]);
            // The difference's own error, and the sum's round-off (1e-13 of σ).
            let allowed = 1e-6 * predicted[a].abs() + 1e-13 * sigma[(a, a)];
            assert!(
                (measured - predicted[a]).abs() < allowed,
                "mode {mode:?}, σ_{a}{a}: measured {measured:e} against the tangent's {:e}",
                predicted[a]
            );
        }
    }
}

/// Barreto's lattice without friction, true triaxial. At b = 0 the in-layer contacts open at the
/// peak and leave the cell a mechanism in εx − εy whose only stiffness is the stress the strain
/// carries (−2σ: an unstable equilibrium the servo holds by its Newton step); with the sticking
/// k_t of a contact that has none in its tangent the servo lagged (errors 5.6e-3 at b = 0 and 7e-3
/// at b = 0.1, against 5e-4). Past the peak the frictionless lattice leaves its homogeneous
/// motion; at b = 0 the servo then loses the cell, and the run ends there with what was judged.
#[test]
fn a_frictionless_lattice_is_held_in_true_triaxial() {
    let text = std::fs::read_to_string("cases/fcc-truetriaxial-barreto2009.toml")
        .unwrap()
        .replace("friction = [0.1, 0.3]", "friction = [0.0]")
        .replace(
            "modes = [\"plane_strain\", \"true_triaxial\"]",
            "modes = [\"true_triaxial\"]",
        )
        .replace("b = [0.0, 0.1, 0.2, 0.3, 0.5, 0.75]", "b = [0.0, 0.1]");
    let case = cases::parse(Path::new("barreto-frictionless.toml"), &text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    let failed = common::failures(&checks);
    assert!(failed.is_empty(), "{failed:#?}");
    for c in checks.iter().filter(|c| c.quantity == "servo_stress_error") {
        assert!(c.simulated < 1e-4, "{:?}: servo error {}", c.params, c.simulated);
    }
    let exact = checks
        .iter()
        .filter(|c| c.quantity == "peak_stress_ratio_exact")
        .count();
    assert_eq!(exact, 2, "both runs are judged against the exact reference");
}

/// Contact dashpots in true triaxial: a sliding contact's spring takes up its dashpot's force, so
/// the servo must not count that force as one it releases. Counted so, the lateral stresses ran
/// away once every contact slid (σxx off by 28 % of p0 at b = 0, μ = 0.45, where the lattice is
/// the axisymmetric one); now they hold as without dashpots, and the peaks meet the exact
/// reference of the damped law.
#[test]
fn a_damped_true_triaxial_lattice_holds_its_stresses_through_sliding() {
    let text = r#"
id = "fcc-damped-true-triaxial"
kind = "fcc-triaxial"
title = "glass FCC with contact dashpots, true triaxial"
reference = "test"

[particle]
diameter = 0.001
density = 2500.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 7e10
poisson_ratio = 0.25
restitution = 0.5

[sample]
per_layer = 4
layers = 4
boundary = "periodic"

[loading]
confining_stress = 5e4
strain_rate = 0.5
axial_strain = 0.002
modes = ["true_triaxial"]
b = [0.0, 0.2]

[sweep]
friction = [0.3, 0.45]

[numerics]
rayleigh_fraction = 0.2
"#;
    let case = cases::parse(Path::new("fcc-damped-true-triaxial.toml"), text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    for quantity in [
        "servo_stress_error",
        "b_at_peak",
        "peak_stress_ratio_exact",
        "stress_ratio_path_exact",
    ] {
        let found: Vec<_> = checks.iter().filter(|c| c.quantity == quantity).collect();
        assert_eq!(found.len(), 4, "{quantity}");
        for c in found {
            assert!(c.passed, "{c:#?}");
            if quantity == "servo_stress_error" {
                assert!(c.simulated < 3e-4, "{c:#?}");
            }
        }
    }
}

/// With contact dashpots the recorded cell no longer fixes the stress once contacts slide (a
/// sliding contact's spring keeps its dashpot's share at the step it slides): Barreto's lattice
/// with e = 0.1 departed from its recorded cell by up to 1.5e-3 of p0 there and failed
/// `stress_strain_driven` in 7 of 14 runs. The comparison stops at the first sliding sample, where
/// the law through the record still matches to 1e-7 of p0, and the exact reference (at the run's
/// own steps) judges the whole path.
#[test]
fn a_damped_lattice_is_driven_by_its_record_until_its_contacts_slide() {
    let text = r#"
id = "fcc-damped-barreto"
kind = "fcc-triaxial"
title = "Barreto's lattice with heavy contact dashpots"
reference = "test"

[particle]
diameter = 7.5e-4
density = 2560.0

[contact]
model = "hertz-mindlin"
shear_modulus = 2.8688e10
poisson_ratio = 0.20
restitution = 0.1

[sample]
per_layer = 4
layers = 8
boundary = "periodic"

[loading]
confining_stress = 1e5
strain_rate = 0.5
axial_strain = 0.002
modes = ["plane_strain", "true_triaxial"]
b = [0.1, 0.5]

[sweep]
friction = [0.1]

[numerics]
rayleigh_fraction = 0.2
"#;
    let case = cases::parse(Path::new("fcc-damped-barreto.toml"), text).unwrap();
    let outcome = case.run(&ProgressBar::hidden()).unwrap();
    let checks = case.judge(&outcome).unwrap();
    let driven: Vec<_> = checks
        .iter()
        .filter(|c| c.quantity == "stress_strain_driven")
        .collect();
    assert_eq!(driven.len(), 3);
    for c in driven {
        assert!(c.passed && c.simulated < 1e-7, "{c:#?}");
        let detail = c.detail.as_ref().unwrap();
        let from = detail["dashpots_sliding_from_sample"].as_u64().unwrap();
        assert_eq!(detail["samples_compared"].as_u64(), Some(from), "{c:#?}");
        assert!((2..20).contains(&from), "{c:#?}");
    }
    let exact: Vec<_> = checks
        .iter()
        .filter(|c| c.quantity == "stress_ratio_path_exact")
        .collect();
    assert_eq!(exact.len(), 3);
    assert!(exact.iter().all(|c| c.passed), "{exact:#?}");
    // The limit is what passes them: the same runs with their contacts declared sliding only at
    // their last sample are compared over nearly the whole path, and depart from their record
    // (b = 0.1: 5.3e-4 of p0 against a bound of 2.9e-4).
    let mut late = outcome.clone();
    for run in &mut late.runs {
        let k = run.series.index("sliding_fraction").unwrap();
        let last = run.series.rows.len() - 1;
        for (i, row) in run.series.rows.iter_mut().enumerate() {
            row[k] = if i == last { 1.0 } else { 0.0 };
        }
    }
    let whole = case.judge(&late).unwrap();
    // (Runs whose judged part then has no sliding are refused before this check.)
    let whole: Vec<_> = whole
        .iter()
        .filter(|c| c.quantity == "stress_strain_driven")
        .collect();
    assert!(!whole.is_empty());
    assert!(
        whole.iter().any(|c| !c.passed && c.simulated > 1e-4),
        "{whole:#?}"
    );
}

/// Between walls the rigid check admits the compliance of the contacts as the periodic lattice's
/// exact reference measures it at the interior's lateral stress: a soft column peaks 1.8 % below
/// Thornton, which that lattice predicts to 1e-5, and a peak 5e-3 lower still fails.
#[test]
fn a_soft_column_between_walls_meets_thornton_by_the_lattice_s_compliance() {
    let text = r#"
id = "fcc-soft-walls"
kind = "fcc-triaxial"
title = "soft FCC column between walls"
reference = "test"

[particle]
diameter = 0.01
density = 1100.0

[contact]
model = "hertz-mindlin"
shear_modulus = 3e7
poisson_ratio = 0.45

[sample]
per_layer = 4
layers = 8
boundary = "walls-z"

[loading]
confining_stress = 1e4
strain_rate = 0.05
axial_strain = 0.02
modes = ["axisymmetric"]

[sweep]
friction = [0.2]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.2
"#;
    let case = cases::parse(Path::new("fcc-soft-walls.toml"), text).unwrap();
    let mut outcome = case.run(&ProgressBar::hidden()).unwrap();
    let rigid = |checks: &[demverify::check::Check]| {
        checks
            .iter()
            .find(|c| c.quantity == "peak_stress_ratio")
            .unwrap()
            .clone()
    };
    let check = rigid(&case.judge(&outcome).unwrap());
    assert!(check.passed, "{check:#?}");
    assert!(check.rel_error.unwrap() > 0.015, "{check:#?}");
    let detail = check.detail.as_ref().unwrap();
    let lattice = detail["lattice_peak"].as_f64().unwrap();
    assert!((lattice / check.simulated - 1.0).abs() < 1e-4, "{check:#?}");
    assert!(detail["interior_sxx_pa"].as_f64().unwrap() > 1.1e4, "{check:#?}");
    for run in &mut outcome.runs {
        let (szz, ratio) = (
            run.series.index("szz").unwrap(),
            run.series.index("stress_ratio").unwrap(),
        );
        for row in &mut run.series.rows {
            row[szz] *= 1.0 - 5e-3;
            row[ratio] *= 1.0 - 5e-3;
        }
    }
    let lower = rigid(&case.judge(&outcome).unwrap());
    assert!(!lower.passed, "{lower:#?}");
}

/// A loading too fast for the servo at the onset of sliding fails its check and says where and
/// what to change; at half the rate the error halves and passes.
#[test]
fn a_servo_error_from_a_fast_loading_says_where_and_what_lowers_it() {
    let text = |rate: &str| {
        format!(
            r#"
id = "fcc-fast"
kind = "fcc-triaxial"
title = "a loading too fast for the servo"
reference = "test"

[particle]
diameter = 2.54e-3
density = 2500.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 2.9e10
poisson_ratio = 0.15

[sample]
per_layer = 6
layers = 6
boundary = "periodic"

[loading]
confining_stress = 1e5
strain_rate = {rate}
axial_strain = 0.003
modes = ["axisymmetric"]

[sweep]
friction = [0.1]

[numerics]
rayleigh_fraction = 0.3
"#
        )
    };
    let servo = |rate: &str| {
        let case = cases::parse(Path::new("fcc-fast.toml"), &text(rate)).unwrap();
        let outcome = case.run(&ProgressBar::hidden()).unwrap();
        case.judge(&outcome)
            .unwrap()
            .into_iter()
            .find(|c| c.quantity == "servo_stress_error")
            .unwrap()
    };
    let fast = servo("1.0");
    assert!(!fast.passed, "{fast:#?}");
    let finding = fast.detail.as_ref().unwrap()["finding"].as_str().unwrap();
    assert!(
        finding.contains("where contacts begin or cease to slide") && finding.contains("loading.strain_rate"),
        "{finding}"
    );
    let slower = servo("0.5");
    assert!(slower.passed, "{slower:#?}");
    assert!(
        (slower.simulated / fast.simulated - 0.5).abs() < 0.05,
        "{fast:#?} {slower:#?}"
    );
}

/// Soft contacts at a high p0 (E 1 GPa, 3 MPa: the spheres overlap by 4 % of their radius before
/// the shear) reach the 5 % the Hertz law is run to in plane strain: the run stops there, and the
/// error says so and names the fields that keep the contacts within it.
#[test]
fn contacts_pressed_beyond_the_hertz_range_stop_the_run_with_the_fields_that_avoid_it() {
    let text = r#"
id = "fcc-soft-high-pressure"
kind = "fcc-triaxial"
title = "soft FCC at 3 MPa"
reference = "test"

[particle]
diameter = 0.01
density = 2500.0

[contact]
model = "hertz-mindlin"
youngs_modulus = 1e9
poisson_ratio = 0.3

[sample]
per_layer = 4
layers = 4
boundary = "periodic"

[loading]
confining_stress = 3e6
strain_rate = 0.07
axial_strain = 0.15
modes = ["plane_strain"]

[sweep]
friction = [0.3]

[numerics]
rayleigh_fraction = 0.2
local_damping = 0.0
"#;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("soft.toml");
    std::fs::write(&path, text).unwrap();
    let file = cases::load(&path).unwrap();
    let err = file.spec.run(&ProgressBar::hidden()).unwrap_err();
    let reason = err.reason();
    assert!(
        reason.starts_with("stopped at step")
            && reason.contains("loading.confining_stress")
            && reason.contains("contact.youngs_modulus")
            && reason.contains("0.0396 of the radius before the shear"),
        "{reason}"
    );
}
