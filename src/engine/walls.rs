//! Plane walls and their contacts with the particles.

use nalgebra::{Matrix3, Vector3};

use super::contact::{resolve, ContactForce, ContactGeometry, ContactLaw, WithFriction};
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
            on.touch(&self.walls, slots, &body, f, t, Some(&mut virial), worst);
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

impl<L: ContactLaw> WallLaw<'_, L> {
    /// One particle's contacts with every wall (`slots` in wall order): their forces and torques
    /// onto `force` and `torque`, their virial onto `virial` (when asked), the deepest overlap into
    /// `worst`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn touch(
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
            let overlap = r - (x - wall.point).dot(&wall.normal);
            if overlap <= 0.0 {
                if slot.active {
                    *slot = WallContact::default();
                }
                continue;
            }
            let lever = wall.normal * -r;
            let geo = ContactGeometry {
                overlap,
                normal: wall.normal,
                rel_velocity: body.velocity + body.spin.cross(&lever) - wall.velocity,
                drift_velocity: body.drift_velocity + body.drift_spin.cross(&lever) - wall.velocity,
                eff_radius: r,
                eff_mass: body.mass,
            };
            let contact = match self.friction {
                Some(friction) => resolve(
                    &WithFriction {
                        law: self.law,
                        friction,
                    },
                    &geo,
                    &mut slot.history,
                    self.dt,
                ),
                None => resolve(self.law, &geo, &mut slot.history, self.dt),
            };
            slot.active = true;
            slot.force = contact;
            slot.overlap = overlap;
            let total = contact.total(&wall.normal);
            *force += total;
            if !self.blocked {
                *torque += lever.cross(&contact.tangential);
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
