//! Plane walls and their contacts with the particles.

use nalgebra::{Matrix3, Vector3};

use super::contact::{resolve_along, tangent_axes, ContactForce, ContactGeometry, ContactLaw, WithFriction};
use super::world::World;

/// An infinite plane; particles stay on the side its normal points to.
#[derive(Clone, Copy, Debug)]
pub struct Wall {
    pub point: Vector3<f64>,
    /// Unit normal, pointing into the domain.
    pub normal: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

/// State of one particle–wall pair: tangential history and the last force on the particle.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallContact {
    pub active: bool,
    pub history: Vector3<f64>,
    pub force: ContactForce,
    pub overlap: f64,
}

impl<L: ContactLaw> World<L> {
    /// `wall_forces` with hardware FMA where the CPU has it.
    #[inline(always)]
    pub(super) fn wall_forces_dispatched(&mut self, dt: f64, worst: &mut (f64, usize)) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has just been found to have FMA.
            unsafe { self.wall_forces_fma(dt, worst) }
        } else {
            self.wall_forces(dt, worst)
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.wall_forces(dt, worst);
    }

    /// `wall_forces` with fused multiply-adds in hardware (the same bits as the library's `fma`,
    /// which costs a call per operation).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma")]
    unsafe fn wall_forces_fma(&mut self, dt: f64, worst: &mut (f64, usize)) {
        self.wall_forces(dt, worst)
    }

    /// The wall contacts' forces and their virial.
    #[inline(always)]
    fn wall_forces(&mut self, dt: f64, worst: &mut (f64, usize)) {
        match Wall::common_axis(&self.walls) {
            0 => self.wall_forces_along::<0>(dt, worst),
            1 => self.wall_forces_along::<1>(dt, worst),
            2 => self.wall_forces_along::<2>(dt, worst),
            _ => self.wall_forces_along::<ANY_NORMAL>(dt, worst),
        }
    }

    /// `wall_forces` for walls of `common_axis` `K`.
    #[inline(always)]
    fn wall_forces_along<const K: usize>(&mut self, dt: f64, worst: &mut (f64, usize)) {
        let blocked = self.params.rotations_blocked;
        let p = &mut self.particles;
        let mut virial = Matrix3::zeros();
        let n_walls = self.walls.len();
        let on = WallLaw {
            law: &self.law,
            friction: self.params.wall_friction,
            blocked,
            dt,
        };
        for i in 0..p.position.len() {
            let body = Body {
                index: i,
                position: p.position[i],
                radius: p.radius[i],
                velocity: p.at_contact[i].velocity,
                spin: p.spin_at_contact[i],
                drift_velocity: p.velocity[i],
                drift_spin: if blocked {
                    Vector3::zeros()
                } else {
                    p.angular_velocity[i]
                },
                mass: p.mass[i],
            };
            let slots = &mut self.wall_contacts[i * n_walls..(i + 1) * n_walls];
            let (f, t) = (&mut p.force[i], &mut p.torque[i]);
            on.touch::<K, 0, false>(&self.walls, slots, &body, f, t, Some(&mut virial), worst);
        }
        self.sums.virial = virial;
    }
}

/// What a particle's wall contacts need of the world.
pub(super) struct WallLaw<'a, L> {
    pub(super) law: &'a L,
    pub(super) friction: Option<f64>,
    pub(super) blocked: bool,
    pub(super) dt: f64,
}

/// One particle as its wall contacts see it.
pub(super) struct Body {
    pub(super) index: usize,
    pub(super) position: Vector3<f64>,
    pub(super) radius: f64,
    /// At the force time (`PointState::velocity`).
    pub(super) velocity: Vector3<f64>,
    pub(super) spin: Vector3<f64>,
    /// Over the step, the half-step velocities it drifted with: its contacts' springs advance by
    /// these.
    pub(super) drift_velocity: Vector3<f64>,
    pub(super) drift_spin: Vector3<f64>,
    pub(super) mass: f64,
}

/// `s x` for a normal component s = ±1, exact either way: a `SIGN` known (1 or -1) needs no
/// product.
#[inline(always)]
fn along<const SIGN: i8>(s: f64, x: f64) -> f64 {
    match SIGN {
        1 => x,
        -1 => -x,
        _ => s * x,
    }
}

/// The `K` of `WallLaw::touch` for walls of any normal.
pub(super) const ANY_NORMAL: usize = 3;

impl Wall {
    /// `k` when the normal is ±e_k exactly.
    pub(super) fn axis(&self) -> Option<usize> {
        let n = &self.normal;
        (0..3).find(|&k| {
            let (a, b) = tangent_axes(k);
            n[k].abs() == 1.0 && n[a] == 0.0 && n[b] == 0.0
        })
    }

    /// The `K` of `WallLaw::touch` for these walls: their common axis, or `ANY_NORMAL`.
    pub(super) fn common_axis(walls: &[Wall]) -> usize {
        match walls.first().and_then(Wall::axis) {
            Some(k) if walls.iter().all(|w| w.axis() == Some(k)) => k,
            _ => ANY_NORMAL,
        }
    }
}

impl<L: ContactLaw> WallLaw<'_, L> {
    /// One particle's contacts with every wall (`slots` in wall order): their forces and torques
    /// onto `force` and `torque`, their virial onto `virial` (when asked), the deepest overlap into
    /// `worst`. `K` is the walls' `common_axis`: with an axis, the products with the normal's zero
    /// components are left out (`resolve_axis`), the same numbers up to the signs of zeros.
    /// `SIGN` is the walls' normal component along it when known (1 or -1), 0 when read from each.
    /// `AT_ZERO`: the walls pass through 0 along `K` (their `point[K]` is 0), so the distance is
    /// `x[K]` itself (the same number as `x[K] - 0`, one subtraction off the step's chain).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn touch<const K: usize, const SIGN: i8, const AT_ZERO: bool>(
        &self,
        walls: &[Wall],
        slots: &mut [WallContact],
        body: &Body,
        force: &mut Vector3<f64>,
        torque: &mut Vector3<f64>,
        mut virial: Option<&mut Matrix3<f64>>,
        worst: &mut (f64, usize),
    ) {
        let (x, r) = (body.position, body.radius);
        for (wall, slot) in walls.iter().zip(slots) {
            debug_assert!(K == ANY_NORMAL || wall.axis() == Some(K));
            let overlap = if K < 3 {
                debug_assert!(!AT_ZERO || wall.point[K] == 0.0);
                let distance = if AT_ZERO { x[K] } else { x[K] - wall.point[K] };
                r - along::<SIGN>(wall.normal[K], distance)
            } else {
                r - (x - wall.point).dot(&wall.normal)
            };
            if overlap <= 0.0 {
                if slot.active {
                    *slot = WallContact::default();
                }
                continue;
            }
            let lever = wall.normal * -r;
            let (rel_velocity, drift_velocity) = if K < 3 {
                // spin × lever for a lever along e_K: the terms with its zero components dropped.
                let (a, b) = tangent_axes(K);
                let l = lever[K];
                let at = |v: &Vector3<f64>, spin: &Vector3<f64>| {
                    let mut u = *v - wall.velocity;
                    u[a] = v[a] + spin[b] * l - wall.velocity[a];
                    u[b] = v[b] + -(spin[a] * l) - wall.velocity[b];
                    u
                };
                (
                    at(&body.velocity, &body.spin),
                    at(&body.drift_velocity, &body.drift_spin),
                )
            } else {
                (
                    body.velocity + body.spin.cross(&lever) - wall.velocity,
                    body.drift_velocity + body.drift_spin.cross(&lever) - wall.velocity,
                )
            };
            let geo = ContactGeometry {
                overlap,
                normal: wall.normal,
                rel_velocity,
                drift_velocity,
                eff_radius: r,
                eff_mass: body.mass,
            };
            let history = &mut slot.history;
            let contact = match self.friction {
                Some(friction) => {
                    let law = WithFriction {
                        law: self.law,
                        friction,
                    };
                    resolve_along::<_, K>(&law, &geo, history, self.dt)
                }
                None => resolve_along::<_, K>(self.law, &geo, history, self.dt),
            };
            slot.active = true;
            slot.force = contact;
            slot.overlap = overlap;
            let total = if K < 3 {
                let mut total = contact.tangential;
                total[K] = along::<SIGN>(wall.normal[K], contact.normal);
                total
            } else {
                contact.total(&wall.normal)
            };
            *force += total;
            if !self.blocked {
                *torque += if K < 3 {
                    // lever × t for a lever along e_K.
                    let (a, b) = tangent_axes(K);
                    let (l, t) = (lever[K], &contact.tangential);
                    let mut turn = Vector3::zeros();
                    turn[b] = l * t[a];
                    turn[a] = -(l * t[b]);
                    turn
                } else {
                    lever.cross(&contact.tangential)
                };
            }
            if let Some(v) = virial.as_deref_mut() {
                add_wall_virial(v, &total, wall, r);
            }
            if overlap > worst.0 * r {
                *worst = (overlap / r, body.index);
            }
        }
    }
}

/// A wall contact's term of the virial: the contact point is at -r n from the centre, so
/// -f ⊗ (x_c - x) = f ⊗ (r n).
#[inline(always)]
pub(super) fn add_wall_virial(virial: &mut Matrix3<f64>, total: &Vector3<f64>, wall: &Wall, r: f64) {
    *virial += total * (wall.normal * r).transpose();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::HertzMindlin;

    /// Uniform in [lo, hi) from a 64-bit LCG.
    fn uniform(seed: &mut u64, lo: f64, hi: f64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((*seed >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn random_vector(seed: &mut u64, scale: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| uniform(seed, -scale, scale))
    }

    /// A wall contact, force, torque, virial and deepest overlap.
    type State = (
        WallContact,
        Vector3<f64>,
        Vector3<f64>,
        Matrix3<f64>,
        (f64, usize),
    );

    /// Runs a body against one wall of normal ±e_k for many steps through `touch::<K>` and through
    /// the general `touch`, and returns the state of both as printed (`Debug` prints each f64 to
    /// the bit, signs of zeros included).
    fn both_ways<const K: usize>(sign: f64, law: &HertzMindlin, friction: Option<f64>) -> [String; 2] {
        let mut normal = Vector3::zeros();
        normal[K] = sign;
        let mut seed = 7 + K as u64;
        let wall = Wall {
            point: random_vector(&mut seed, 1e-3),
            normal,
            velocity: random_vector(&mut seed, 0.05),
        };
        let on = WallLaw {
            law,
            friction,
            blocked: false,
            dt: 1e-7,
        };
        let (r, mass) = (1e-3, 1e-5);
        let mut states: [State; 2] = Default::default();
        let (mut touched, mut slid) = (0, 0);
        for step in 0..4000 {
            // An overlap from a tenth of a micrometre apart to 2 µm in; slip speeds that make some
            // steps slide.
            let overlap = uniform(&mut seed, -1e-7, 2e-6);
            let position = wall.point + wall.normal * (r - overlap) + {
                let mut along = random_vector(&mut seed, 1e-3);
                along[K] = 0.0;
                along
            };
            let slip = if step % 3 == 0 { 5.0 } else { 0.01 };
            let body = Body {
                index: 0,
                position,
                radius: r,
                velocity: random_vector(&mut seed, slip),
                spin: random_vector(&mut seed, slip / r),
                drift_velocity: random_vector(&mut seed, slip),
                drift_spin: random_vector(&mut seed, slip / r),
                mass,
            };
            for (way, state) in states.iter_mut().enumerate() {
                let (slot, force, torque, virial, worst) = state;
                let slots = std::slice::from_mut(slot);
                let virial = Some(virial);
                if way == 0 {
                    on.touch::<K, 0, false>(&[wall], slots, &body, force, torque, virial, worst);
                } else {
                    on.touch::<ANY_NORMAL, 0, false>(&[wall], slots, &body, force, torque, virial, worst);
                }
            }
            touched += usize::from(states[0].0.active);
            slid += usize::from(states[0].0.force.sliding);
        }
        assert!(touched > 2000 && slid > 100 && slid < touched, "{touched} {slid}");
        states.map(|s| format!("{s:?}"))
    }

    #[test]
    fn an_axis_wall_gives_the_bits_of_the_general_contact() {
        for law in [
            HertzMindlin::new(3e10, 1.2e10, -0.6, 0.4),
            HertzMindlin::new(3e10, 1.2e10, 0.0, 0.4),
        ] {
            for friction in [None, Some(0.1)] {
                for sign in [1.0, -1.0] {
                    let cases = [
                        both_ways::<0>(sign, &law, friction),
                        both_ways::<1>(sign, &law, friction),
                        both_ways::<2>(sign, &law, friction),
                    ];
                    for (k, [axis, general]) in cases.iter().enumerate() {
                        assert_eq!(axis, general, "axis {k}, sign {sign}, {law:?}, {friction:?}");
                    }
                }
            }
        }
    }
}
