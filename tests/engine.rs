//! Engine checks against closed forms that do not need a case file.

use demverify::analytic::hertz;
use demverify::engine::{Dimension, HertzMindlin, LinearSpring, Wall, World};
use nalgebra::Vector3;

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
    world.gravity = Vector3::new(0.0, -g, 0.0);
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
    let duration = last.unwrap() - first.unwrap() + world.dt;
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
    let duration = last.unwrap() - first.unwrap() + world.dt;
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
    world.gravity = Vector3::new(0.0, -9.81, 0.0);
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
