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
        for i in 0..p.position.len() {
            let (x, r) = (p.position[i], p.radius[i]);
            for (w, wall) in self.walls.iter().enumerate() {
                let slot = &mut self.wall_contacts[i * n_walls + w];
                let overlap = r - (x - wall.point).dot(&wall.normal);
                if overlap <= 0.0 {
                    if slot.active {
                        *slot = WallContact::default();
                    }
                    continue;
                }
                let lever = wall.normal * -r;
                let spin = p.spin_at_contact[i];
                let geo = ContactGeometry {
                    overlap,
                    normal: wall.normal,
                    rel_velocity: p.at_contact[i].velocity + spin.cross(&lever) - wall.velocity,
                    eff_radius: r,
                    eff_mass: p.mass[i],
                };
                let force = match self.params.wall_friction {
                    Some(friction) => resolve(
                        &WithFriction {
                            law: &self.law,
                            friction,
                        },
                        &geo,
                        &mut slot.history,
                        dt,
                    ),
                    None => resolve(&self.law, &geo, &mut slot.history, dt),
                };
                slot.active = true;
                slot.force = force;
                slot.overlap = overlap;
                let total = force.total(&wall.normal);
                p.force[i] += total;
                if !blocked {
                    p.torque[i] += lever.cross(&force.tangential);
                }
                // The contact point is at -r n from the centre: -f ⊗ (x_c - x) = f ⊗ (r n).
                virial += total * (wall.normal * r).transpose();
                if overlap > worst.0 * r {
                    *worst = (overlap / r, i);
                }
            }
        }
        self.sums.virial = virial;
    }
}
