//! Engine checks against closed forms that do not need a case file.

use demverify::analytic::hertz;
use demverify::engine::{ContactLaw, Dimension, HertzMindlin, LinearSpring, Wall, World};
use nalgebra::{Matrix3, Vector3};

const E: f64 = 6e10;
const NU: f64 = 0.2;
const RADIUS: f64 = 0.5e-3;
const DENSITY: f64 = 2650.0;

fn table1_law(restitution: f64, friction: f64) -> HertzMindlin {
    HertzMindlin::new(
        hertz::effective_modulus(E, NU, E, NU),
        hertz::effective_shear_modulus(E, NU, E, NU),
        hertz::restitution_beta(restitution),
        friction,
    )
}

fn sphere_mass() -> f64 {
    DENSITY * 4.0 / 3.0 * std::f64::consts::PI * RADIUS.powi(3)
}

fn floor() -> Wall {
    Wall {
        point: Vector3::zeros(),
        normal: Vector3::y(),
        velocity: Vector3::zeros(),
    }
}

#[test]
fn sphere_at_rest_on_a_flat_plane_stays_at_rest() {
    let law = table1_law(0.051, 0.5);
    let m = sphere_mass();
    let g = 9.81;
    let overlap = hertz::static_overlap(m * g, law.e_star, RADIUS);
    let mut world = World::new(Dimension::Three, law, 1e-7);
    world.params.gravity = Vector3::new(0.0, -g, 0.0);
    world.walls.push(floor());
    let start = Vector3::new(0.0, RADIUS - overlap, 0.0);
    world.particles.push(start, RADIUS, m, 0.4 * m * RADIUS * RADIUS);
    world.run_until(0.01);
    world.check_health().unwrap();
    let p = &world.particles;
    // Round-off only: the normal force balances gravity to the last bits of δ0 ≈ 4e-10 m.
    assert!(
        (p.position[0] - start).norm() < 1e-18,
        "moved {:e} m",
        (p.position[0] - start).norm()
    );
    assert!(p.velocity[0].norm() < 1e-12, "v = {:e}", p.velocity[0].norm());
    assert_eq!(p.angular_velocity[0], Vector3::zeros());
    let contact = &world.wall_contacts[0];
    assert!((contact.force.normal / (m * g) - 1.0).abs() < 1e-9);
}

/// A frictionless elastic sphere hits the plane at 0.1 m/s without gravity.
fn impact(dt_fraction: f64) -> (f64, f64, f64) {
    let law = table1_law(1.0, 0.0);
    let m = sphere_mass();
    let v0 = 0.1;
    let tc = hertz::contact_time(m, RADIUS, law.e_star, v0);
    let mut world = World::new(Dimension::Three, law, tc * dt_fraction);
    world.walls.push(floor());
    world.particles.push(
        Vector3::new(0.0, RADIUS, 0.0),
        RADIUS,
        m,
        0.4 * m * RADIUS * RADIUS,
    );
    world.particles.velocity[0] = Vector3::new(0.0, -v0, 0.0);
    let e0 = world.kinetic_energy();
    let (mut first, mut last) = (None, None);
    while world.time < 3.0 * tc {
        world.step();
        if world.wall_contacts[0].active {
            first.get_or_insert(world.time);
            last = Some(world.time);
        }
    }
    let duration = last.unwrap() - first.unwrap() + world.params.dt;
    ((world.kinetic_energy() - e0).abs() / e0, duration, tc)
}

#[test]
fn elastic_impact_conserves_energy_and_lasts_the_hertz_time() {
    // Δt = t_c/2000: velocity Verlet's energy error is O((ω Δt)²) ≈ 1e-6 here; 1e-5 is the bound.
    // The contact time is resolved to one step (5e-4 of t_c); 1 % is the requirement.
    let (energy_error, duration, tc) = impact(1.0 / 2000.0);
    assert!(energy_error < 1e-5, "energy error {energy_error:e}");
    assert!(
        (duration / tc - 1.0).abs() < 0.01,
        "t_contact {duration:e} s, Hertz {tc:e} s"
    );
}

#[test]
fn two_spheres_collide_head_on_like_a_sphere_on_a_wall() {
    // Two equal spheres meeting at ±v: the same as one sphere at v on a wall with m* = m/2, R* = R/2.
    let law = table1_law(1.0, 0.0);
    let m = sphere_mass();
    let v = 0.05;
    let tc = hertz::contact_time(m / 2.0, RADIUS / 2.0, law.e_star, 2.0 * v);
    let mut world = World::new(Dimension::Three, law, tc / 2000.0);
    for (x, u) in [(-RADIUS, v), (RADIUS, -v)] {
        let i = world
            .particles
            .push(Vector3::new(x, 0.0, 0.0), RADIUS, m, 0.4 * m * RADIUS * RADIUS);
        world.particles.velocity[i] = Vector3::new(u, 0.0, 0.0);
    }
    let (mut first, mut last) = (None, None);
    while world.time < 3.0 * tc {
        world.step();
        if world.touching_pairs().next().is_some() {
            first.get_or_insert(world.time);
            last = Some(world.time);
        }
    }
    let duration = last.unwrap() - first.unwrap() + world.params.dt;
    assert!(
        (duration / tc - 1.0).abs() < 0.01,
        "t_contact {duration:e} s, Hertz {tc:e} s"
    );
    assert!((world.particles.velocity[0].x + v).abs() < 1e-5 * v);
}

#[test]
fn a_step_above_the_limit_is_caught_as_unstable() {
    let law = LinearSpring {
        normal_stiffness: 1e6,
        shear_stiffness: 1e5,
        damping_ratio: 0.0,
        friction: 0.5,
    };
    let m = 1.0;
    // 2/ω = 2e-3 s: a step of 3e-3 s grows without bound. A lid keeps the disk from escaping.
    let mut world = World::new(Dimension::Two, law, 3e-3);
    world.params.gravity = Vector3::new(0.0, -9.81, 0.0);
    world.walls.push(floor());
    world.walls.push(Wall {
        point: Vector3::new(0.0, 2.0 + 1e-3, 0.0),
        normal: -Vector3::y(),
        velocity: Vector3::zeros(),
    });
    world
        .particles
        .push(Vector3::new(0.0, 1.0 - 9.81e-6, 0.0), 1.0, m, 0.5);
    world.particles.velocity[0].y = -1e-3;
    let mut caught = false;
    for _ in 0..200 {
        for _ in 0..10 {
            world.step();
        }
        if world.check_health().is_err() {
            caught = true;
            break;
        }
    }
    assert!(caught, "an unstable run went unnoticed");
}

/// A sphere at rest on a floor, nudged along `push` (normal: y, tangential: x), stepped at
/// `fraction` of the stated step limit; whether the nudge grew a hundredfold.
fn nudge_grows(law: LinearSpring, push: Vector3<f64>, fraction: f64) -> (bool, &'static str) {
    let (m, r, inertia, g) = (1.0, 1.0, 0.4, 9.81);
    let overlap = m * g / law.normal_stiffness;
    let limit = demverify::engine::stability::wall_contact_limit(&law, overlap, r, m, inertia);
    let mut world = World::new(Dimension::Three, law, fraction * limit.dt);
    world.params.gravity = Vector3::new(0.0, -g, 0.0);
    world.walls.push(floor());
    world
        .particles
        .push(Vector3::new(0.0, r - overlap, 0.0), r, m, inertia);
    // A thousandth of the static overlap's velocity scale: the contact stays closed and elastic.
    let v0 = 1e-3 * overlap * (law.normal_stiffness / m).sqrt();
    world.particles.velocity[0] = push * v0;
    // The contact force's departure from m g, against the nudge's scale v0 √(k m). Not the
    // velocity: an oscillation of the force from step to step leaves velocity Verlet's full-step
    // velocity unchanged.
    let stiffness = if push.y != 0.0 {
        law.normal_stiffness
    } else {
        law.shear_stiffness
    };
    let scale = v0 * (stiffness * m).sqrt();
    let mut worst: f64 = 0.0;
    for _ in 0..400 {
        for _ in 0..10 {
            world.step();
        }
        let c = &world.wall_contacts[0].force;
        let departure = (c.total(&Vector3::y()) - Vector3::new(0.0, m * g, 0.0)).dot(&push);
        if world.check_health().is_err() || !departure.is_finite() {
            return (true, limit.mode);
        }
        worst = worst.max(departure.abs() / scale);
    }
    (worst > 100.0, limit.mode)
}

/// The step limit the incline validates against holds for the engine's scheme, whose viscous
/// terms see the velocity predicted half a step ahead: stable just below it, unstable just above,
/// for the normal and the tangential–rotational mode, damped (ζ = 0.37, 1) and undamped.
#[test]
fn step_limits_hold_on_the_engine() {
    for zeta in [0.0, 0.37, 1.0] {
        // Normal: a soft shear spring leaves the normal mode the faster one.
        let normal = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e3,
            damping_ratio: zeta,
            friction: 0.5,
        };
        // Tangential: k_t (1/m + r²/I) = 3.5 k_t/m, and no cap in reach.
        let tangential = LinearSpring {
            shear_stiffness: 1e6,
            friction: 1e3,
            ..normal
        };
        assert_eq!(normal.viscous(), zeta > 0.0);
        for (law, push, mode) in [
            (normal, Vector3::y(), "normal"),
            (tangential, Vector3::x(), "tangential-rotational"),
        ] {
            let (below, m1) = nudge_grows(law, push, 0.97);
            let (above, m2) = nudge_grows(law, push, 1.03);
            assert_eq!((m1, m2), (mode, mode));
            assert!(!below, "ζ = {zeta}, {mode}: grew at 0.97 of the limit");
            assert!(above, "ζ = {zeta}, {mode}: did not grow at 1.03 of the limit");
        }
    }
}

/// n³ spheres on a cubic grid of spacing 0.999 d, each moved by up to 1e-4 of it, with random
/// velocities (up to 0.25 m/s per axis) and spins (up to `spin` / 2 rad/s); returns the spacing.
fn jittered_cube(world: &mut World<HertzMindlin>, n: usize, seed: u64, spin: f64) -> f64 {
    let spacing = 0.999 * 2.0 * RADIUS;
    let m = sphere_mass();
    let mut seed = seed;
    let mut rand = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let jitter = Vector3::new(rand(), rand(), rand()) * 2e-4 * spacing;
                let at = Vector3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) * spacing + jitter;
                let i = world.particles.push(at, RADIUS, m, 0.4 * m * RADIUS * RADIUS);
                world.particles.velocity[i] = Vector3::new(rand(), rand(), rand()) * 0.5;
                world.particles.angular_velocity[i] = Vector3::new(rand(), rand(), rand()) * spin;
            }
        }
    }
    spacing
}

/// The vectorised pair loop (blocks and cross-block pairs, torques on) gives each particle the
/// forces that one contact at a time through `resolve` gives, on more particles than one block.
#[test]
fn pair_loop_matches_one_contact_at_a_time() {
    use demverify::engine::contact::{resolve, ContactGeometry};
    use demverify::engine::{neighbors::BLOCK, Cell};
    let law = table1_law(0.3, 0.3);
    let n = 17;
    let m = sphere_mass();
    let mut world = World::new(Dimension::Three, law, 1e-8);
    let spacing = jittered_cube(&mut world, n, 7, 4000.0);
    assert!(world.particles.len() > BLOCK);
    let mut cell = Cell::periodic(Vector3::repeat(n as f64 * spacing));
    cell.strain_rate = Vector3::new(0.3, -0.2, 0.1);
    world.cell = Some(cell.clone());
    let mut on_two = world.clone();
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    pool(1).install(|| world.prepare());
    pool(2).install(|| on_two.prepare());
    assert!(world.neighbors.cross_start() < world.neighbors.pairs.len());
    // To the bit: `==` would let +0 stand for −0.
    let bits = |v: &[Vector3<f64>]| v.iter().map(|x| x.map(f64::to_bits)).collect::<Vec<_>>();
    assert_eq!(
        bits(&world.particles.force),
        bits(&on_two.particles.force),
        "1 and 2 threads, same bits"
    );
    assert_eq!(bits(&world.particles.torque), bits(&on_two.particles.torque));

    let p = &world.particles;
    let count = p.len();
    let mut force = vec![Vector3::zeros(); count];
    let mut torque = vec![Vector3::zeros(); count];
    let (mut touching, mut sliding) = (0, 0);
    for i in 0..count {
        for j in i + 1..count {
            let branch = cell.branch(&p.position[i], &p.position[j]);
            let dist = branch.norm();
            if dist >= 2.0 * RADIUS {
                continue;
            }
            let normal = branch / dist;
            let rel = p.velocity[i] - p.velocity[j] + p.angular_velocity[i].cross(&(normal * -RADIUS))
                - p.angular_velocity[j].cross(&(normal * RADIUS))
                + cell.affine_velocity(&branch);
            let geo = ContactGeometry {
                overlap: 2.0 * RADIUS - dist,
                normal,
                rel_velocity: rel,
                drift_velocity: rel,
                eff_radius: RADIUS / 2.0,
                eff_mass: m / 2.0,
            };
            let f = resolve(&world.law, &geo, &mut Vector3::zeros(), 0.0);
            let total = f.total(&normal);
            force[i] += total;
            force[j] -= total;
            let t = (normal * -RADIUS).cross(&f.tangential);
            torque[i] += t;
            torque[j] += t;
            touching += 1;
            sliding += usize::from(f.sliding);
        }
    }
    assert!(touching > 5 * count / 2, "{touching} contacts");
    assert!(
        sliding > 0 && sliding < touching,
        "{sliding} of {touching} sliding"
    );
    let scale_f = force.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let scale_t = torque.iter().map(|t| t.norm()).fold(0.0, f64::max);
    for i in 0..count {
        let df = (p.force[i] - force[i]).norm() / scale_f;
        let dt = (p.torque[i] - torque[i]).norm() / scale_t;
        assert!(
            df < 1e-12 && dt < 1e-12,
            "particle {i}: force off by {df:.1e}, torque by {dt:.1e}"
        );
    }
}

/// The kinetic tensor that the step's last pass sums (`Requests::kinetic`) has the bits of the one
/// `stress` sums in a pass of its own, on one thread and two, below and above the size from which
/// the passes run in pieces; and it is Σ m v ⊗ v.
#[test]
fn the_kinetic_tensor_summed_by_the_step_is_the_one_summed_apart() {
    use demverify::engine::Cell;
    for n in [13, 21] {
        let mut world = World::new(Dimension::Three, table1_law(0.5, 0.3), 1e-8);
        world.params.rotations_blocked = true;
        world.params.local_damping = 0.1;
        let spacing = jittered_cube(&mut world, n, 5, 0.0);
        world.cell = Some(Cell::periodic(Vector3::repeat(n as f64 * spacing)));
        world.requests.kinetic = true;
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut apart = world.clone();
            apart.requests.kinetic = false;
            let (summed, alone, changed) = pool.install(|| {
                let mut on_the_way = world.clone();
                on_the_way.steps(3);
                apart.steps(3);
                // A velocity changed by hand after a step is in the tensor after the next step.
                let mut changed = on_the_way.clone();
                changed.particles.velocity[0].x += 1.0;
                changed.step();
                (on_the_way.kinetic_tensor(), apart.kinetic_tensor(), changed)
            });
            let bits = |k: Matrix3<f64>| k.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let count = world.particles.len();
            assert_eq!(bits(summed), bits(alone), "{count} spheres, {threads} threads");
            let mut direct = Matrix3::zeros();
            for (v, m) in changed.particles.velocity.iter().zip(&changed.particles.mass) {
                direct += *m * v * v.transpose();
            }
            let k = changed.kinetic_tensor();
            let off = (k - direct).norm() / direct.norm();
            assert!(
                off < 1e-12,
                "{count} spheres, {threads} threads: off by {off:.1e}"
            );
            assert!(summed.norm() > 0.0 && (k - summed).norm() > 1e-3 * summed.norm());
        }
    }
}

/// Above 8,192 particles the per-particle passes run in pieces on the thread pool, and the second
/// pass adds each particle's cross-block forces by its index. With a frictionless, undamped law the
/// forces depend on the positions alone, so after a step they must be the bits that evaluating the
/// same positions from rest (a plain loop) gives.
#[test]
fn parallel_passes_give_each_particle_its_own_forces() {
    use demverify::engine::{neighbors::BLOCK, Cell};
    for blocked in [false, true] {
        let n = 21;
        let mut world = World::new(Dimension::Three, table1_law(1.0, 0.0), 1e-8);
        world.params.rotations_blocked = blocked;
        let spacing = jittered_cube(&mut world, n, 11, 0.0);
        assert!(world.particles.len() > 8192 && world.particles.len() > 2 * BLOCK);
        world.cell = Some(Cell::periodic(Vector3::repeat(n as f64 * spacing)));
        world.prepare();
        world.step();
        assert!(world.neighbors.cross_start() < world.neighbors.pairs.len());
        let builds = world.neighbors.builds;
        let mut from_rest = world.clone();
        from_rest.prepare();
        assert_eq!(from_rest.neighbors.builds, builds, "the list must be the same");
        let moved = world.particles.force.iter().filter(|f| f.norm() > 0.0).count();
        assert!(
            moved > world.particles.len() / 2,
            "{moved} particles with a force"
        );
        assert_eq!(
            world.particles.force, from_rest.particles.force,
            "forces after a step differ from the same positions' (blocked = {blocked})"
        );
    }
}

#[test]
fn applied_forces_press_two_spheres_to_the_hertz_overlap() {
    // Two free spheres pushed together by ±F settle (local damping) where the contact carries F:
    // δ = (F / (4/3 E* √R*))^(2/3), R* = R/2. The applied forces enter every force evaluation.
    let law = table1_law(1.0, 0.0);
    let m = sphere_mass();
    let force = 1e-3;
    let overlap = hertz::static_overlap(force, law.e_star, RADIUS / 2.0);
    let mut world = World::new(Dimension::Three, law, 2e-8);
    world.params.local_damping = 0.5;
    for x in [-RADIUS, RADIUS] {
        world
            .particles
            .push(Vector3::new(x, 0.0, 0.0), RADIUS, m, 0.4 * m * RADIUS * RADIUS);
    }
    world.applied = vec![Vector3::new(force, 0.0, 0.0), Vector3::new(-force, 0.0, 0.0)];
    world.run_until(1e-3);
    let p = &world.particles;
    let gap = p.position[1].x - p.position[0].x;
    assert!(
        ((2.0 * RADIUS - gap) / overlap - 1.0).abs() < 1e-6,
        "overlap {:e} m, Hertz {overlap:e} m",
        2.0 * RADIUS - gap
    );
    // Equal and opposite: the pair's centre stays put.
    assert!((p.position[0].x + p.position[1].x).abs() < 1e-15);
}

/// A world of one body takes its steps in a pass of its own; it must give the bits of the passes
/// every other world takes, whatever the law, walls, rotation, damping or applied force.
#[test]
fn one_body_steps_give_the_bits_of_the_general_passes() {
    let tilt = 20f64.to_radians();
    let tilted = Vector3::new(9.81 * tilt.sin(), -9.81 * tilt.cos(), 0.0);
    let m = sphere_mass();
    let inertia = 0.4 * m * RADIUS * RADIUS;
    let resting = RADIUS - hertz::static_overlap(m * 9.81, table1_law(0.5, 0.5).e_star, RADIUS);
    // A ceiling 1e-8 m into the resting sphere, closing slowly.
    let ceiling = Wall {
        point: Vector3::new(0.0, resting + RADIUS - 1e-8, 0.0),
        normal: -Vector3::y(),
        velocity: Vector3::new(0.01, -0.002, 0.0),
    };
    let pressed = vec![Vector3::new(0.0, -1e-4, 1e-5)];
    struct Setup {
        name: &'static str,
        restitution: f64,
        friction: f64,
        blocked: bool,
        ceiling: bool,
        slides: bool,
        tune: fn(&mut World<HertzMindlin>),
    }
    let setups = [
        Setup {
            name: "rolling",
            restitution: 0.5,
            friction: 0.5,
            blocked: false,
            ceiling: false,
            slides: false,
            tune: |_| {},
        },
        Setup {
            name: "sliding",
            restitution: 0.5,
            friction: 0.05,
            blocked: false,
            ceiling: false,
            slides: true,
            tune: |_| {},
        },
        Setup {
            name: "undamped (no prediction)",
            restitution: 1.0,
            friction: 0.2,
            blocked: false,
            ceiling: false,
            slides: false,
            tune: |_| {},
        },
        Setup {
            name: "blocked",
            restitution: 0.5,
            friction: 0.3,
            blocked: true,
            ceiling: false,
            slides: false,
            tune: |_| {},
        },
        Setup {
            name: "blocked, two walls, applied, damped",
            restitution: 0.5,
            friction: 0.3,
            blocked: true,
            ceiling: true,
            slides: false,
            tune: |w| w.params.local_damping = 0.2,
        },
        Setup {
            name: "turning, two walls, applied",
            restitution: 0.5,
            friction: 0.3,
            blocked: false,
            ceiling: true,
            slides: false,
            tune: |_| {},
        },
        Setup {
            name: "wall friction of its own, landing spinning",
            restitution: 0.5,
            friction: 0.3,
            blocked: false,
            ceiling: false,
            slides: true,
            tune: |w| {
                w.params.wall_friction = Some(0.1);
                w.particles.position[0].y += 2e-5;
                w.particles.velocity[0].y = -0.05;
                w.particles.angular_velocity[0] = Vector3::new(3.0, -40.0, 90.0);
            },
        },
    ];
    for setup in setups {
        let mut world = World::new(
            Dimension::Three,
            table1_law(setup.restitution, setup.friction),
            2e-7,
        );
        world.params.gravity = tilted;
        world.params.rotations_blocked = setup.blocked;
        world.walls.push(floor());
        world
            .particles
            .push(Vector3::new(0.0, resting, 0.0), RADIUS, m, inertia);
        world.particles.velocity[0] = Vector3::new(0.02, 0.0, -0.01);
        if setup.ceiling {
            world.walls.push(ceiling);
            world.applied = pressed.clone();
        }
        (setup.tune)(&mut world);
        let (touched, slid) = assert_same_bits(setup.name, world);
        assert!(touched, "{}: the body touches", setup.name);
        if setup.slides {
            assert!(slid, "{}: the contact slides", setup.name);
        }
    }
    // A soft undamped disk with local damping, and bodies with no wall at all.
    let disk = LinearSpring {
        normal_stiffness: 1e5,
        shear_stiffness: 3e4,
        damping_ratio: 0.0,
        friction: 0.2,
    };
    let mut world = World::new(Dimension::Two, disk, 1e-6);
    world.params.gravity = tilted;
    world.params.local_damping = 0.05;
    world.walls.push(floor());
    world.particles.push(
        Vector3::new(0.0, RADIUS, 0.0),
        RADIUS,
        m,
        0.5 * m * RADIUS * RADIUS,
    );
    assert!(assert_same_bits("undamped disk", world).0, "the disk touches");
    // A floor off the origin (its own loops, which subtract the plane's point), along y and z.
    for k in [1, 2] {
        let mut world = World::new(Dimension::Three, table1_law(0.051, 0.364), 2e-7);
        let offset = -1.25e-3;
        let mut g = tilted;
        g.swap_rows(1, k);
        world.params.gravity = g;
        let mut normal = Vector3::zeros();
        normal[k] = 1.0;
        let mut point = Vector3::zeros();
        point[k] = offset;
        world.walls.push(Wall {
            point,
            normal,
            velocity: Vector3::zeros(),
        });
        let mut at = Vector3::zeros();
        at[k] = offset + resting;
        world.particles.push(at, RADIUS, m, inertia);
        world.particles.velocity[0] = Vector3::new(0.02, 0.0, -0.01);
        assert!(
            assert_same_bits("floor off the origin", world).0,
            "the body touches"
        );
    }
    for blocked in [false, true] {
        let mut world = World::new(Dimension::Three, disk, 1e-6);
        world.params.gravity = tilted;
        world.params.rotations_blocked = blocked;
        world.particles.push(Vector3::zeros(), RADIUS, m, inertia);
        world.particles.angular_velocity[0] = Vector3::new(1.0, 2.0, 3.0);
        assert_same_bits("no wall", world);
    }
}

/// A one-body world keeps to the general passes' bits when it changes between calls: no steps,
/// rotations blocked and freed again, a wall removed after `prepare`.
#[test]
fn one_body_steps_keep_the_bits_across_changes() {
    let law = table1_law(0.5, 0.3);
    let m = sphere_mass();
    let mut world = World::new(Dimension::Three, law, 2e-7);
    // Pressed into a corner by gravity, 0.2 nm into each wall (about its static overlaps).
    world.params.gravity = Vector3::new(-3.0, -9.0, 0.5);
    world.walls.push(floor());
    world.walls.push(Wall {
        point: Vector3::new(-(RADIUS - 2e-10), 0.0, 0.0),
        normal: Vector3::x(),
        velocity: Vector3::zeros(),
    });
    world.particles.push(
        Vector3::new(0.0, RADIUS - 2e-10, 0.0),
        RADIUS,
        m,
        0.4 * m * RADIUS * RADIUS,
    );
    world.particles.angular_velocity[0] = Vector3::new(0.0, 0.0, 5.0);
    let (mut fast, mut general) = (world.clone(), world);
    let run = |fast: &mut World<HertzMindlin>, general: &mut World<HertzMindlin>, n: u64| {
        fast.steps(n);
        for _ in 0..n {
            general.step_by_passes();
        }
    };
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "turning");
    assert!(
        general.wall_contacts.iter().all(|c| c.active),
        "both walls touch: {:?} {:?}",
        general.wall_contacts,
        general.particles.position
    );
    for w in [&mut fast, &mut general] {
        w.params.rotations_blocked = true;
    }
    fast.steps(0);
    assert_same_state(&mut fast, &mut general, "no steps");
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "blocked");
    // Freed and prepared (spin and torque come back), then blocked again at once.
    for w in [&mut fast, &mut general] {
        w.params.rotations_blocked = false;
        w.prepare();
        w.params.rotations_blocked = true;
    }
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "blocked, freed, prepared and blocked");
    for w in [&mut fast, &mut general] {
        w.params.rotations_blocked = false;
        w.prepare();
    }
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "turning again");
    for w in [&mut fast, &mut general] {
        w.params.rotations_blocked = true;
    }
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "blocked after prepare");
    for w in [&mut fast, &mut general] {
        w.walls.pop();
    }
    run(&mut fast, &mut general, 300);
    assert_same_state(&mut fast, &mut general, "a wall removed");
}

/// Runs `world` both ways (in uneven chunks, and step by step in the general passes) and asserts
/// the same state to the bit; returns whether a wall touched and whether a contact slid.
fn assert_same_bits<L: demverify::engine::ContactLaw + Clone>(name: &str, world: World<L>) -> (bool, bool) {
    let (mut fast, mut general) = (world.clone(), world);
    let (mut touched, mut slid) = (false, false);
    for chunk in [1u64, 2, 997, 3, 4000, 1] {
        fast.steps(chunk);
        for _ in 0..chunk {
            general.step_by_passes();
            touched |= general.wall_contacts.iter().any(|c| c.active);
            slid |= general.wall_contacts.iter().any(|c| c.force.sliding);
        }
        assert_same_state(&mut fast, &mut general, name);
    }
    assert!(
        general.particles.velocity[0].norm() > 0.0,
        "{name}: the body moves"
    );
    (touched, slid)
}

/// The same particles, wall contacts, sums, clock and health, to the bit (`Debug` prints each f64
/// exactly).
fn assert_same_state<L: demverify::engine::ContactLaw>(
    fast: &mut World<L>,
    general: &mut World<L>,
    when: &str,
) {
    let parts = |w: &mut World<L>| {
        [
            format!("{:?}", w.particles),
            format!("{:?}", w.wall_contacts),
            format!("{:?}", w.sums),
            format!("{:?}", (w.time, w.steps)),
            format!("{:?}", w.check_health()),
        ]
    };
    for (a, b) in parts(fast).iter().zip(&parts(general)) {
        assert_eq!(a, b, "{when}");
    }
}
