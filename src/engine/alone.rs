//! One body and no pairs (a sphere or a disk on the incline, one sphere striking a wall): the
//! whole step in one pass over the body's state held in registers. The passes of `advance` spend
//! most of such a step on their own bookkeeping (slices, the pair stage, the state's round trips
//! through memory); this does the same operations in the same order, so it gives the same bits.

use nalgebra::{Matrix3, Vector3};

use super::contact::{ContactLaw, KnownViscous};
use super::integrate::{damp_and_plane, drift_blocked, drift_turning};
use super::walls::{add_wall_virial, Body, Wall, WallContact, WallLaw, ANY_NORMAL};
use super::world::{Dimension, World};

impl<L: ContactLaw> World<L> {
    /// Whether the world is one body with nothing else to do: at most two walls (each with its
    /// contact: a wall added or removed since `prepare` is left to the general passes), no cell
    /// to wrap in, nobody timing the phases.
    pub(super) fn alone(&self) -> bool {
        self.particles.len() == 1
            && self.walls.len() <= 2
            && self.wall_contacts.len() == self.walls.len()
            && self.cell.is_none()
            && self.timing.is_none()
    }

    /// `count` steps of a world that is `alone`, with hardware FMA where the CPU has it (the same
    /// bits as without: see `wall_forces_dispatched`).
    pub(super) fn alone_steps(&mut self, count: u64) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has just been found to have FMA.
            unsafe { self.alone_steps_fma(count) }
        } else {
            self.alone_steps_plain(count)
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.alone_steps_plain(count);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "fma")]
    unsafe fn alone_steps_fma(&mut self, count: u64) {
        self.alone_steps_plain(count)
    }

    /// One loop per wall count, rotation, wall axis and viscosity: what is fixed for the run is
    /// decided here, so the loop's body holds only the step.
    #[inline(always)]
    fn alone_steps_plain(&mut self, count: u64) {
        // A plane of normal +e_y or +e_z (the incline's y = 0, the impact's z = 0) gets loops of
        // its own, through the origin or not; other walls (and two walls, which no case gives one
        // body) the general one. Whether the law is viscous is a constant of each loop.
        let axis = Wall::common_axis(&self.walls);
        let up = |k: usize| self.walls.iter().all(|w| w.normal[k] == 1.0);
        let at_zero = |k: usize| self.walls.iter().all(|w| w.point[k] == 0.0);
        let viscous = self.law.viscous();
        match (self.walls.len(), self.params.rotations_blocked) {
            (0, false) => self.alone_loop_of::<0, false>(viscous, count),
            (0, true) => self.alone_loop_of::<0, true>(viscous, count),
            (1, blocked) if axis == 1 && up(1) => {
                self.alone_axis_loop::<1>(blocked, at_zero(1), viscous, count)
            }
            (1, blocked) if axis == 2 && up(2) => {
                self.alone_axis_loop::<2>(blocked, at_zero(2), viscous, count)
            }
            (1, false) => self.alone_loop_of::<1, false>(viscous, count),
            (1, true) => self.alone_loop_of::<1, true>(viscous, count),
            (2, false) => self.alone_loop_of::<2, false>(viscous, count),
            (2, true) => self.alone_loop_of::<2, true>(viscous, count),
            _ => unreachable!("`alone` admits at most two walls"),
        }
    }

    /// The loop for one wall of normal +e_K.
    #[inline(always)]
    fn alone_axis_loop<const K: usize>(&mut self, blocked: bool, at_zero: bool, viscous: bool, count: u64) {
        match (blocked, at_zero, viscous) {
            (false, false, false) => self.alone_loop::<1, false, K, 1, false, false>(count),
            (false, false, true) => self.alone_loop::<1, false, K, 1, false, true>(count),
            (false, true, false) => self.alone_loop::<1, false, K, 1, true, false>(count),
            (false, true, true) => self.alone_loop::<1, false, K, 1, true, true>(count),
            (true, false, false) => self.alone_loop::<1, true, K, 1, false, false>(count),
            (true, false, true) => self.alone_loop::<1, true, K, 1, false, true>(count),
            (true, true, false) => self.alone_loop::<1, true, K, 1, true, false>(count),
            (true, true, true) => self.alone_loop::<1, true, K, 1, true, true>(count),
        }
    }

    /// The loop for no wall or walls of any normal.
    #[inline(always)]
    fn alone_loop_of<const WALLS: usize, const BLOCKED: bool>(&mut self, viscous: bool, count: u64) {
        if viscous {
            self.alone_loop::<WALLS, BLOCKED, ANY_NORMAL, 0, false, true>(count)
        } else {
            self.alone_loop::<WALLS, BLOCKED, ANY_NORMAL, 0, false, false>(count)
        }
    }

    #[inline(always)]
    fn alone_loop<
        const WALLS: usize,
        const BLOCKED: bool,
        const AXIS: usize,
        const SIGN: i8,
        const AT_ZERO: bool,
        const VISCOUS: bool,
    >(
        &mut self,
        count: u64,
    ) {
        debug_assert!(self.alone() && self.scratch.forces_ready);
        let dt = self.params.dt;
        let h = 0.5 * dt;
        let lead = self.lead(h);
        let (gravity, alpha) = (self.params.gravity, self.params.local_damping);
        let planar = self.params.dimension == Dimension::Two;
        let p = &mut self.particles;
        if BLOCKED {
            p.spin_at_contact[0] = Vector3::zeros();
            p.torque[0] = Vector3::zeros();
        }
        self.scratch.turning_cleared = BLOCKED;
        let applied = match self.applied.as_slice() {
            [] => None,
            [a] => Some(*a),
            _ => panic!("one applied force per particle"),
        };
        let law = KnownViscous::<L, VISCOUS>::new(&self.law);
        let on = WallLaw {
            law: &law,
            friction: self.params.wall_friction,
            blocked: BLOCKED,
            dt,
        };
        let walls: [Wall; WALLS] = self.walls[..].try_into().expect("WALLS walls");
        let mut slots: [WallContact; WALLS] =
            self.wall_contacts[..].try_into().expect("one contact per wall");
        let (im, ii, radius, mass) = (p.inv_mass[0], p.inv_inertia[0], p.radius[0], p.mass[0]);
        let (mut x, mut v, mut w, mut a) =
            (p.position[0], p.velocity[0], p.angular_velocity[0], p.rotation[0]);
        let (mut f, mut t, mut s, mut spin) =
            (p.force[0], p.torque[0], p.at_contact[0], p.spin_at_contact[0]);
        let mut worst = self.scratch.max_overlap_ratio;
        for _ in 0..count {
            if BLOCKED {
                drift_blocked(&mut x, &mut v, &mut s, &mut f, im, h, lead, dt, gravity, |_| ());
            } else {
                let state = (&mut x, &mut v, &mut w, &mut a, &mut s, &mut spin, &mut f, &mut t);
                drift_turning(state, im, ii, h, lead, dt, gravity, |_| ());
            }
            if let Some(a) = applied {
                f += a;
            }
            if WALLS > 0 {
                let body = Body {
                    index: 0,
                    position: x,
                    radius,
                    velocity: s.velocity,
                    spin,
                    drift_velocity: v,
                    drift_spin: if BLOCKED { Vector3::zeros() } else { w },
                    mass,
                };
                // The virial is the last step's only: it is summed from the slots below.
                on.touch::<AXIS, SIGN, AT_ZERO>(&walls, &mut slots, &body, &mut f, &mut t, None, &mut worst);
            }
            // `second_half`: no pairs to add.
            if BLOCKED {
                let mut none = Vector3::zeros();
                damp_and_plane(alpha, planar, &s.velocity, &mut f, &mut none);
                v += f * (h * im);
            } else {
                damp_and_plane(alpha, planar, &s.velocity, &mut f, &mut t);
                v += f * (h * im);
                w += t * (h * ii);
            }
        }
        // A slot is active exactly when its wall touched at the last evaluation, and holds that
        // force: the terms and order of `wall_forces`.
        let mut virial = Matrix3::zeros();
        for (wall, slot) in walls.iter().zip(&slots) {
            if slot.active {
                add_wall_virial(&mut virial, &slot.force.total(&wall.normal), wall, radius);
            }
        }
        self.wall_contacts.copy_from_slice(&slots);
        p.position[0] = x;
        p.velocity[0] = v;
        p.angular_velocity[0] = w;
        p.rotation[0] = a;
        p.force[0] = f;
        p.torque[0] = t;
        p.at_contact[0] = s;
        p.spin_at_contact[0] = spin;
        self.scratch.max_overlap_ratio = worst;
        self.scratch.moved = None;
        if count > 0 {
            self.sums.virial = virial;
        }
        self.steps += count;
        self.time = self.steps as f64 * dt;
    }
}
