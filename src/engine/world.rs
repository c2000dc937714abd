//! Particles, walls and the time integration.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::cell::Cell;
use super::contact::{resolve, ContactForce, ContactGeometry, ContactLaw, WithFriction};
use super::neighbors::{NeighborList, BLOCK};
use super::pairs::{run_chunk, ChunkSums, Frame, Inputs};

/// Spheres move in 3D; disks move in the xy plane and turn about z only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    Three,
    Two,
}

/// Particle state as parallel arrays (structure of arrays: the loops touch only what they use).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    pub position: Vec<Vector3<f64>>,
    pub velocity: Vec<Vector3<f64>>,
    pub angular_velocity: Vec<Vector3<f64>>,
    /// Accumulated rotation ∫ω dt (rad), about each axis.
    pub rotation: Vec<Vector3<f64>>,
    pub force: Vec<Vector3<f64>>,
    pub torque: Vec<Vector3<f64>>,
    /// What the contact loops read of each particle, in one record (one cache line per lookup):
    /// position, and the velocity predicted at the force evaluation time that the viscous terms
    /// see.
    pub at_contact: Vec<PointState>,
    /// The angular velocity predicted at the force evaluation time (zero when rotations are
    /// blocked); apart, since irrotational runs never read it.
    pub spin_at_contact: Vec<Vector3<f64>>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// 1/m and 1/I: the kicks multiply, a division costs as much as the rest of a kick.
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    /// The largest radius, kept as particles are added (the list's reach needs it every step).
    pub max_radius: f64,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a particle at rest; `inertia` is the (isotropic) moment of inertia.
    pub fn push(&mut self, position: Vector3<f64>, radius: f64, mass: f64, inertia: f64) -> usize {
        self.position.push(position);
        self.velocity.push(Vector3::zeros());
        self.angular_velocity.push(Vector3::zeros());
        self.rotation.push(Vector3::zeros());
        self.force.push(Vector3::zeros());
        self.torque.push(Vector3::zeros());
        self.at_contact.push(PointState {
            position,
            radius,
            velocity: Vector3::zeros(),
            mass,
        });
        self.spin_at_contact.push(Vector3::zeros());
        self.radius.push(radius);
        self.max_radius = self.max_radius.max(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.len() - 1
    }
}

/// A particle as the contact loops see it: one cache line.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct PointState {
    pub position: Vector3<f64>,
    pub radius: f64,
    pub velocity: Vector3<f64>,
    pub mass: f64,
}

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

/// What one listed pair did at the last force evaluation with diagnostics on.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairOut {
    pub touching: bool,
    pub overlap: f64,
    /// Total contact force on i (j gets the opposite).
    pub force: Vector3<f64>,
    pub normal_force: f64,
    pub sliding: bool,
}

/// Pairs per work unit of the parallel force loop. Fixed, so that partial sums (stress) are the same
/// whatever the number of threads.
const PAIR_CHUNK: usize = 1024;

/// Why a run was stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Instability {
    NonFinite {
        particle: usize,
    },
    Overlap {
        particle: usize,
        ratio: f64,
    },
    /// Moved (centre or surface) by more than the largest admissible overlap in one step.
    TooFast {
        particle: usize,
        ratio: f64,
    },
}

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Instability::NonFinite { particle } => {
                write!(f, "particle {particle} has a non-finite position or velocity")
            }
            Instability::Overlap { particle, ratio } => write!(
                f,
                "particle {particle} overlaps by {:.3} of its radius (limit {MAX_OVERLAP_RATIO})",
                ratio
            ),
            Instability::TooFast { particle, ratio } => write!(
                f,
                "particle {particle} moves by {ratio:.3} of its radius in one step (limit {MAX_OVERLAP_RATIO}): its contacts are not resolved"
            ),
        }
    }
}

/// Overlaps beyond this fraction of the radius are outside any small-strain contact law: the run
/// has gone unstable (or the load is absurd) and its numbers mean nothing.
pub const MAX_OVERLAP_RATIO: f64 = 0.05;

/// A set of particles, walls and one contact law, advanced by velocity Verlet.
#[derive(Clone, Debug)]
pub struct World<L: ContactLaw> {
    pub dimension: Dimension,
    pub particles: Particles,
    pub walls: Vec<Wall>,
    /// Friction of the particle–wall contacts when it differs from the law's.
    pub wall_friction: Option<f64>,
    pub gravity: Vector3<f64>,
    pub law: L,
    pub dt: f64,
    pub time: f64,
    pub steps: u64,
    /// Irrotational runs: angular velocities stay exactly zero.
    pub rotations_blocked: bool,
    /// Particle-major: index `particle * walls.len() + wall`.
    pub wall_contacts: Vec<WallContact>,
    /// The periodic cell, if any.
    pub cell: Option<Cell>,
    /// Cundall's non-viscous damping: each force component is reduced by this fraction of its
    /// magnitude against the particle's velocity. It acts on out-of-balance forces only.
    pub local_damping: f64,
    pub neighbors: NeighborList,
    pub want_diagnostics: bool,
    /// Σ f ⊗ l over pair contacts and Σ f ⊗ (r n) over wall contacts at the last force evaluation
    /// (N m). The pairs' off-diagonal (shear) terms are summed only at force evaluations where
    /// `want_diagnostics` is set (a servo needs the diagonal, which is a third of the work); at
    /// others those entries are NaN, so a reader cannot take them for a value.
    pub contact_virial: Matrix3<f64>,
    /// Affine tangent stiffness of the pair contacts times the volume (N m): the change of V σ_ii
    /// per unit (extension) strain along j is −Σ l² ((k_n − k_t) n_i² n_j² + k_t δ_ij n_i²), the
    /// elastic (sticking) value even for sliding contacts, an upper bound on the true tangent.
    /// What a stress servo needs to turn a stress error into a strain. Computed only at force
    /// evaluations where `want_stiffness` is set (it costs a quarter of the pair loop).
    pub affine_stiffness: Matrix3<f64>,
    pub want_stiffness: bool,
    /// What the stepper keeps between its passes; nothing of it is state or configuration.
    scratch: Scratch,
}

/// The stepper's own buffers and flags.
#[derive(Clone, Debug, Default)]
struct Scratch {
    /// Per listed pair, in the list's order: the force on i (zero when apart) and the torques on i
    /// and j; what the particles sum.
    pair_force: Vec<Vector3<f64>>,
    pair_torque: Vec<[Vector3<f64>; 2]>,
    /// Per listed pair, what sampling reads (overlap, normal force, sliding); filled only at force
    /// evaluations where `want_diagnostics` is set.
    pair_out: Vec<PairOut>,
    /// The largest overlap over the radius since the last health check, and its particle.
    max_overlap_ratio: (f64, usize),
    forces_ready: bool,
    /// Spins and torques are zero (the blocked pass then leaves them alone).
    turning_cleared: bool,
}

/// One item of the parallel pair loop: a block's inner pairs, adding into the block's particles,
/// or a run of cross pairs, writing their slots.
enum Work<'a> {
    Block {
        base: usize,
        pairs: &'a [[u32; 2]],
        history: &'a mut [Vector3<f64>],
        out: &'a mut [PairOut],
        force: &'a mut [Vector3<f64>],
        torque: &'a mut [Vector3<f64>],
    },
    Cross {
        pairs: &'a [[u32; 2]],
        history: &'a mut [Vector3<f64>],
        forces: &'a mut [Vector3<f64>],
        torques: &'a mut [[Vector3<f64>; 2]],
        out: &'a mut [PairOut],
    },
}

/// Adds particle `i`'s cross-block pair forces (from their slots, in list order) to its force and
/// torque.
#[inline(always)]
fn add_cross(
    i: usize,
    list: &NeighborList,
    forces: &[Vector3<f64>],
    torques: &[[Vector3<f64>; 2]],
    blocked: bool,
    f: &mut Vector3<f64>,
    t: &mut Vector3<f64>,
) {
    if list.entries.is_empty() {
        return;
    }
    let mine = &list.entries[list.offsets[i] as usize..list.offsets[i + 1] as usize];
    // Register accumulators: adding through memory chains every term on a store.
    let (mut fa, mut ta) = (*f, *t);
    for &e in mine {
        let (k, side) = ((e >> 1) as usize, (e & 1) as usize);
        if side == 0 {
            fa += forces[k];
        } else {
            fa -= forces[k];
        }
        if !blocked {
            ta += torques[k][side];
        }
    }
    *f = fa;
    *t = ta;
}

/// Particles from which the per-particle passes run on all threads.
const PARALLEL_MIN: usize = 8192;

/// Runs `one((index, (refs...)))` on every particle, on all threads from `PARALLEL_MIN` particles
/// and in a plain loop below (a parallel call from outside a thread pool costs microseconds, which
/// a single sphere cannot afford). Each array is passed `mut` (as `&mut`) or `ref` (as `&`).
macro_rules! each_particle {
    ($one:expr, $($name:ident: $kind:ident $array:expr),+ $(,)?) => {{
        let n = each_particle!(@len $($array),+);
        // Slices of one length: the loop's indexing needs no bounds checks.
        $(let $name = each_particle!(@slice $kind $array, n);)+
        // The closure is written out in each loop: one closure called from both would be a call
        // per particle in the plain loop (two call sites, so it is not inlined).
        if n >= PARALLEL_MIN {
            // Pieces of consecutive particles, each run as the plain loop.
            const PIECE: usize = PARALLEL_MIN / 4;
            ($(each_particle!(@par $kind $name),)+)
                .into_par_iter()
                .enumerate()
                .for_each(|(piece, ($($name,)+))| {
                    let m = each_particle!(@len $($name),+);
                    $(let $name = each_particle!(@slice $kind $name, m);)+
                    let one = $one;
                    for k in 0..m {
                        one((piece * PIECE + k, ($(each_particle!(@one $kind $name, k),)+)));
                    }
                });
        } else {
            let one = $one;
            for i in 0..n {
                one((i, ($(each_particle!(@one $kind $name, i),)+)));
            }
        }
    }};
    (@len $first:expr $(, $rest:expr)*) => { $first.len() };
    (@slice mut $a:expr, $n:ident) => { &mut $a[..$n] };
    (@slice ref $a:expr, $n:ident) => { &$a[..$n] };
    (@par mut $a:ident) => { $a.par_chunks_mut(PIECE) };
    (@par ref $a:ident) => { $a.par_chunks(PIECE) };
    (@one mut $a:ident, $i:ident) => { &mut $a[$i] };
    (@one ref $a:ident, $i:ident) => { &$a[$i] };
}

/// One particle's state as the first pass takes it.
type ParticleRefs<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut PointState,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a f64,
    &'a f64,
);

/// The last touches on a particle's force once the pair loop is done: its cross-block pairs, local
/// damping (against the velocity at the force time), and the plane constraint of disks.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn finish_forces(
    i: usize,
    list: &NeighborList,
    slots: (&[Vector3<f64>], &[[Vector3<f64>; 2]]),
    blocked: bool,
    alpha: f64,
    planar: bool,
    state: &PointState,
    f: &mut Vector3<f64>,
    t: &mut Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // On copies, stored once and returned: a whole-vector load after stores of its components
    // waits for them.
    let (mut fa, mut ta) = (*f, *t);
    add_cross(i, list, slots.0, slots.1, blocked, &mut fa, &mut ta);
    if alpha > 0.0 {
        for k in 0..3 {
            // sign(v), zero at rest; without a branch, since the signs are random.
            let v = state.velocity[k];
            let sign = f64::from(u8::from(v > 0.0)) - f64::from(u8::from(v < 0.0));
            fa[k] -= alpha * fa[k].abs() * sign;
        }
    }
    if planar {
        fa.z = 0.0;
        ta.x = 0.0;
        ta.y = 0.0;
    }
    *f = fa;
    *t = ta;
    (fa, ta)
}

/// What the first pass takes of a particle whose rotation is blocked.
type TranslationDrift<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut PointState,
    &'a mut Vector3<f64>,
    &'a f64,
);

/// What the second pass takes of a particle whose rotation is blocked.
type TranslationKick<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a PointState,
    &'a f64,
);

/// One particle's state as the second pass takes it.
type KickRefs<'a> = (
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a mut Vector3<f64>,
    &'a PointState,
    &'a f64,
    &'a f64,
);

/// What the contact loops read of one particle. The drift leaves half-step velocities; the viscous
/// terms need those at the new time, so they are predicted `h` ahead with the last forces (a
/// first-order lag in every damped contact otherwise: Δt/2 in the rise of a damped friction
/// force). Then the force starts from gravity and the torque from zero.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn begin_contact_state(
    state: &mut PointState,
    spin: &mut Vector3<f64>,
    force: &mut Vector3<f64>,
    torque: &mut Vector3<f64>,
    position: &Vector3<f64>,
    velocity: &Vector3<f64>,
    angular_velocity: &Vector3<f64>,
    inv_mass: f64,
    inv_inertia: f64,
    h: f64,
    blocked: bool,
    gravity: Vector3<f64>,
) {
    state.position = *position;
    state.velocity = velocity + *force * (h * inv_mass);
    *force = gravity * state.mass;
    *spin = if blocked {
        Vector3::zeros()
    } else {
        angular_velocity + *torque * (h * inv_inertia)
    };
    *torque = Vector3::zeros();
}

impl<L: ContactLaw> World<L> {
    pub fn new(dimension: Dimension, law: L, dt: f64) -> Self {
        World {
            dimension,
            particles: Particles::default(),
            walls: Vec::new(),
            wall_friction: None,
            gravity: Vector3::zeros(),
            law,
            dt,
            time: 0.0,
            steps: 0,
            rotations_blocked: false,
            wall_contacts: Vec::new(),
            cell: None,
            local_damping: 0.0,
            neighbors: NeighborList::new(0.0),
            want_diagnostics: true,
            contact_virial: Matrix3::zeros(),
            affine_stiffness: Matrix3::zeros(),
            want_stiffness: true,
            scratch: Scratch::default(),
        }
    }

    /// Computes the forces of the initial state without advancing any history; `step` calls it
    /// once by itself, call it directly to read the forces at t = 0.
    pub fn prepare(&mut self) {
        self.wall_contacts
            .resize(self.particles.len() * self.walls.len(), WallContact::default());
        self.compute_forces_from_rest(0.0);
        self.scratch.forces_ready = true;
    }

    /// One velocity-Verlet step: half kick, drift, forces at the new positions (with the half-step
    /// velocities, as LAMMPS does), half kick. Second order for positions and for the accumulated
    /// rotation, which advances by the half-step angular velocity (the midpoint rule, exact under
    /// a constant torque). The per-particle work runs in two passes (kick, drift and the contact
    /// state; damping and kick), on all threads for large samples.
    pub fn step(&mut self) {
        if !self.scratch.forces_ready {
            self.prepare();
        }
        let dt = self.dt;
        self.first_half(dt);
        self.compute_forces(dt);
        self.second_half(dt);
        self.steps += 1;
        self.time = self.steps as f64 * dt;
    }

    /// Advances until `time` is reached (to within half a step).
    pub fn run_until(&mut self, time: f64) {
        while self.time < time - 0.5 * self.dt {
            self.step();
        }
    }

    /// Half kick, drift (with the cell's affine map and the wrap) and the state the contact loops
    /// read, in one pass: then the forces start from gravity.
    fn first_half(&mut self, dt: f64) {
        let h = 0.5 * dt;
        let (blocked, gravity) = (self.rotations_blocked, self.gravity);
        let mut factor = Vector3::repeat(1.0);
        let mut frame = None;
        if let Some(cell) = self.cell.as_mut() {
            factor = cell.stretch(dt);
            frame = Some(cell.clone());
        }
        let frame = frame.as_ref();
        let p = &mut self.particles;
        if blocked {
            // Spins and torques stay zero: the pass reads and writes only what translates.
            if !self.scratch.turning_cleared {
                p.spin_at_contact.fill(Vector3::zeros());
                p.torque.fill(Vector3::zeros());
                self.scratch.turning_cleared = true;
            }
            each_particle!(
                |(_, (x, v, s, f, im)): (usize, TranslationDrift)| {
                    // On copies, as in `finish_forces`.
                    let kick = *f * (h * im);
                    let velocity = *v + kick;
                    let mut position = *x + velocity * dt;
                    if let Some(c) = frame {
                        position = position.component_mul(&factor);
                        c.wrap(&mut position);
                    }
                    *v = velocity;
                    *x = position;
                    s.position = position;
                    s.velocity = velocity + kick;
                    *f = gravity * s.mass;
                },
                x: mut p.position,
                v: mut p.velocity,
                s: mut p.at_contact,
                f: mut p.force,
                im: ref p.inv_mass,
            );
            return;
        }
        self.scratch.turning_cleared = false;
        each_particle!(
            |(_, (x, v, w, a, s, spin, f, t, im, ii)): (usize, ParticleRefs)| {
                *v += *f * (h * im);
                if !blocked {
                    *w += *t * (h * ii);
                }
                *x += *v * dt;
                *a += *w * dt;
                if let Some(c) = frame {
                    *x = x.component_mul(&factor);
                    c.wrap(x);
                }
                begin_contact_state(s, spin, f, t, x, v, w, *im, *ii, h, blocked, gravity);
            },
            x: mut p.position,
            v: mut p.velocity,
            w: mut p.angular_velocity,
            a: mut p.rotation,
            s: mut p.at_contact,
            spin: mut p.spin_at_contact,
            f: mut p.force,
            t: mut p.torque,
            im: ref p.inv_mass,
            ii: ref p.inv_inertia,
        );
    }

    /// The cross-block pair forces, local damping, the plane constraint of disks, and the second
    /// half kick, in one pass.
    fn second_half(&mut self, dt: f64) {
        let h = 0.5 * dt;
        let (alpha, blocked, planar) = (
            self.local_damping,
            self.rotations_blocked,
            self.dimension == Dimension::Two,
        );
        let p = &mut self.particles;
        let (list, forces, torques) = (
            &self.neighbors,
            &self.scratch.pair_force,
            &self.scratch.pair_torque,
        );
        if blocked {
            each_particle!(
                |(i, (v, f, s, im)): (usize, TranslationKick)| {
                    let mut t = Vector3::zeros();
                    let (force, _) = finish_forces(i, list, (forces, torques), true, alpha, planar, s, f, &mut t);
                    *v += force * (h * im);
                },
                v: mut p.velocity,
                f: mut p.force,
                s: ref p.at_contact,
                im: ref p.inv_mass,
            );
            return;
        }
        each_particle!(
            |(i, (v, w, f, t, s, im, ii)): (usize, KickRefs)| {
                let (force, torque) = finish_forces(i, list, (forces, torques), blocked, alpha, planar, s, f, t);
                *v += force * (h * im);
                if !blocked {
                    *w += torque * (h * ii);
                }
            },
            v: mut p.velocity,
            w: mut p.angular_velocity,
            f: mut p.force,
            t: mut p.torque,
            s: ref p.at_contact,
            im: ref p.inv_mass,
            ii: ref p.inv_inertia,
        );
    }

    /// Forces at the current state: contact state (velocities predicted `h` ahead), walls, pairs,
    /// damping. `prepare` uses it; `step` does the first part in `first_half`.
    fn compute_forces_from_rest(&mut self, h: f64) {
        let (blocked, gravity) = (self.rotations_blocked, self.gravity);
        let p = &mut self.particles;
        for i in 0..p.len() {
            begin_contact_state(
                &mut p.at_contact[i],
                &mut p.spin_at_contact[i],
                &mut p.force[i],
                &mut p.torque[i],
                &p.position[i],
                &p.velocity[i],
                &p.angular_velocity[i],
                p.inv_mass[i],
                p.inv_inertia[i],
                h,
                blocked,
                gravity,
            );
        }
        self.compute_forces(2.0 * h);
        let (alpha, planar) = (self.local_damping, self.dimension == Dimension::Two);
        let p = &mut self.particles;
        let (list, forces, torques) = (
            &self.neighbors,
            &self.scratch.pair_force,
            &self.scratch.pair_torque,
        );
        for (i, (f, (t, s))) in p
            .force
            .iter_mut()
            .zip(p.torque.iter_mut().zip(&p.at_contact))
            .enumerate()
        {
            finish_forces(i, list, (forces, torques), blocked, alpha, planar, s, f, t);
        }
    }

    /// Wall and pair forces onto the forces `begin_contact_state` started.
    fn compute_forces(&mut self, dt: f64) {
        let mut worst = self.scratch.max_overlap_ratio;
        if self.walls.is_empty() {
            // No pass over the particles for nothing.
            self.contact_virial = Matrix3::zeros();
        } else {
            self.wall_forces_dispatched(dt, &mut worst);
        }
        self.compute_pair_forces(dt, &mut worst);
        self.scratch.max_overlap_ratio = worst;
    }

    /// `wall_forces` with hardware FMA where the CPU has it.
    #[inline(always)]
    fn wall_forces_dispatched(&mut self, dt: f64, worst: &mut (f64, usize)) {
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
        let blocked = self.rotations_blocked;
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
                let force = match self.wall_friction {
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
        self.contact_virial = virial;
    }

    /// Pair forces from the neighbour list (see `pair_loop` for the order of the sums, which does
    /// not depend on the thread count). The lever arm is the full radius on each side (as in
    /// LAMMPS' granular pair styles).
    fn compute_pair_forces(&mut self, dt: f64, worst: &mut (f64, usize)) {
        let n = self.particles.len();
        if n < 2 {
            return;
        }
        let max_radius = self.particles.max_radius;
        if self.neighbors.skin == 0.0 {
            self.neighbors.skin = 0.2 * max_radius;
        }
        let cell = self.cell.as_ref();
        if self
            .neighbors
            .needs_rebuild(&self.particles.position, max_radius, cell)
        {
            self.neighbors
                .build(&self.particles.position, &self.particles.radius, cell);
            let n = self.neighbors.pairs.len();
            self.scratch.pair_out = vec![PairOut::default(); n];
            self.scratch.pair_force.clear();
            self.scratch.pair_torque.clear();
        }
        let sums = match (self.rotations_blocked, self.want_diagnostics, self.want_stiffness) {
            (true, false, false) => self.pair_loop::<true, false, false>(dt),
            (true, false, true) => self.pair_loop::<true, false, true>(dt),
            (true, true, false) => self.pair_loop::<true, true, false>(dt),
            (true, true, true) => self.pair_loop::<true, true, true>(dt),
            (false, false, false) => self.pair_loop::<false, false, false>(dt),
            (false, false, true) => self.pair_loop::<false, false, true>(dt),
            (false, true, false) => self.pair_loop::<false, true, false>(dt),
            (false, true, true) => self.pair_loop::<false, true, true>(dt),
        };
        if self.want_stiffness {
            self.affine_stiffness = Matrix3::zeros();
        }
        if !self.want_diagnostics {
            for (a, b) in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)] {
                self.contact_virial[(a, b)] = f64::NAN;
            }
        }
        for (virial, stiffness, w) in sums {
            self.contact_virial += virial;
            if self.want_stiffness {
                self.affine_stiffness += stiffness;
            }
            if w.0 > worst.0 {
                *worst = w;
            }
        }
    }

    /// The pair loop for one combination of what is wanted; returns the sums of each chunk of
    /// `PAIR_CHUNK` pairs, in list order. Blocks of particles run in parallel, each adding its
    /// inner pairs straight into its particles; the pairs across blocks then go through per-pair
    /// slots that each particle sums in list order. The same order on any number of threads.
    fn pair_loop<const BLOCKED: bool, const DIAG: bool, const STIFF: bool>(
        &mut self,
        dt: f64,
    ) -> Vec<ChunkSums> {
        let p = &mut self.particles;
        let inputs = Inputs {
            law: &self.law,
            frame: Frame::new(self.cell.as_ref()),
            states: &p.at_contact,
            spins: &p.spin_at_contact,
            dt,
        };
        let list = &mut self.neighbors;
        let cross_start = list.cross_start();
        let (inner_pairs, cross_pairs) = list.pairs.split_at(cross_start);
        let (mut inner_history, cross_history) = list.history.split_at_mut(cross_start);
        let (mut inner_out, cross_out) = self.scratch.pair_out.split_at_mut(cross_start);
        let mut work = Vec::with_capacity(list.interior.len());
        for (b, (force, torque)) in p
            .force
            .chunks_mut(BLOCK)
            .zip(p.torque.chunks_mut(BLOCK))
            .enumerate()
        {
            let range = list.interior[b]..list.interior[b + 1];
            let (history, rest) = std::mem::take(&mut inner_history).split_at_mut(range.len());
            inner_history = rest;
            let (out, rest) = std::mem::take(&mut inner_out).split_at_mut(range.len());
            inner_out = rest;
            work.push(Work::Block {
                base: b * BLOCK,
                pairs: &inner_pairs[range],
                history,
                out,
                force,
                torque,
            });
        }
        let m = cross_pairs.len();
        if self.scratch.pair_force.len() != m {
            self.scratch.pair_force = vec![Vector3::zeros(); m];
            // Zeroed and left untouched when rotations are blocked: the pages are never mapped.
            self.scratch.pair_torque = vec![[Vector3::zeros(); 2]; m];
        }
        // The cross pairs join the same parallel loop, a few chunks per work item.
        let per_item = PAIR_CHUNK;
        let pieces = cross_pairs
            .chunks(per_item)
            .zip(cross_history.chunks_mut(per_item))
            .zip(self.scratch.pair_force.chunks_mut(per_item))
            .zip(self.scratch.pair_torque.chunks_mut(per_item))
            .zip(cross_out.chunks_mut(per_item));
        for ((((pairs, history), forces), torques), out) in pieces {
            work.push(Work::Cross {
                pairs,
                history,
                forces,
                torques,
                out,
            });
        }
        let inputs = &inputs;
        work.into_par_iter()
            .flat_map_iter(|item| match item {
                Work::Block {
                    base,
                    pairs,
                    history,
                    out,
                    force,
                    torque,
                } => {
                    let chunks = pairs.chunks(PAIR_CHUNK).zip(history.chunks_mut(PAIR_CHUNK));
                    chunks
                        .zip(out.chunks_mut(PAIR_CHUNK))
                        .map(|((some, history), out)| {
                            run_chunk::<L, _, BLOCKED, DIAG, STIFF>(inputs, some, history, out, |k, c| {
                                if let Some(c) = c {
                                    let [i, j] = some[k];
                                    let (i, j) = (i as usize - base, j as usize - base);
                                    force[i] += c.force;
                                    force[j] -= c.force;
                                    if !BLOCKED {
                                        torque[i] += c.torque[0];
                                        torque[j] += c.torque[1];
                                    }
                                }
                            })
                        })
                        .collect::<Vec<_>>()
                }
                Work::Cross {
                    pairs,
                    history,
                    forces,
                    torques,
                    out,
                } => {
                    let chunks = pairs.chunks(PAIR_CHUNK).zip(history.chunks_mut(PAIR_CHUNK));
                    let slots = forces.chunks_mut(PAIR_CHUNK).zip(torques.chunks_mut(PAIR_CHUNK));
                    chunks
                        .zip(slots)
                        .zip(out.chunks_mut(PAIR_CHUNK))
                        .map(|(((some, history), (forces, torques)), out)| {
                            run_chunk::<L, _, BLOCKED, DIAG, STIFF>(
                                inputs,
                                some,
                                history,
                                out,
                                |k, c| match c {
                                    Some(c) => {
                                        forces[k] = c.force;
                                        if !BLOCKED {
                                            torques[k] = c.torque;
                                        }
                                    }
                                    None => {
                                        forces[k] = Vector3::zeros();
                                        if !BLOCKED {
                                            torques[k] = [Vector3::zeros(); 2];
                                        }
                                    }
                                },
                            )
                        })
                        .collect::<Vec<_>>()
                }
            })
            .collect()
    }

    /// Average stress of the cell (Pa), compression positive: (Σ_c f ⊗ l + Σ_p m u ⊗ u) / V, with u the
    /// velocity about the affine field. Needs the cell (or a volume for wall-bounded samples). The
    /// shear components are NaN after a force evaluation without diagnostics (see
    /// `contact_virial`).
    pub fn stress(&self, volume: f64) -> Matrix3<f64> {
        let p = &self.particles;
        // Fixed chunks summed in order: the same bits on any number of threads.
        let part = |(v, m): (&[Vector3<f64>], &[f64])| {
            let mut k = Matrix3::zeros();
            for (v, m) in v.iter().zip(m) {
                k += *m * v * v.transpose();
            }
            k
        };
        let parts: Vec<Matrix3<f64>> = if p.len() >= PARALLEL_MIN {
            p.velocity
                .par_chunks(PARALLEL_MIN / 4)
                .zip(p.mass.par_chunks(PARALLEL_MIN / 4))
                .map(part)
                .collect()
        } else {
            p.velocity
                .chunks(PARALLEL_MIN / 4)
                .zip(p.mass.chunks(PARALLEL_MIN / 4))
                .map(part)
                .collect()
        };
        let kinetic: Matrix3<f64> = parts.into_iter().fold(Matrix3::zeros(), |a, b| a + b);
        (self.contact_virial + kinetic) / volume
    }

    /// Contacts touching at the last force evaluation with diagnostics on.
    pub fn touching_pairs(&self) -> impl Iterator<Item = ([u32; 2], &PairOut)> {
        self.neighbors
            .pairs
            .iter()
            .copied()
            .zip(&self.scratch.pair_out)
            .filter(|(_, o)| o.touching)
    }

    /// Detects a run that has left the physics: non-finite state, absurd overlap since the last
    /// call, or a particle that moves by more than an admissible overlap in one step (a lattice
    /// blown apart by a too-large step may never press its contacts past the overlap limit).
    pub fn check_health(&mut self) -> Result<(), Instability> {
        let (ratio, particle) = std::mem::replace(&mut self.scratch.max_overlap_ratio, (0.0, 0));
        if ratio > MAX_OVERLAP_RATIO || ratio.is_nan() {
            return Err(Instability::Overlap { particle, ratio });
        }
        let p = &self.particles;
        for i in 0..p.len() {
            let finite = p.position[i].iter().all(|c| c.is_finite())
                && p.velocity[i].iter().all(|c| c.is_finite())
                && p.angular_velocity[i].iter().all(|c| c.is_finite());
            if !finite {
                return Err(Instability::NonFinite { particle: i });
            }
            let r = p.radius[i];
            let speed = p.velocity[i].norm() + p.angular_velocity[i].norm() * r;
            let ratio = speed * self.dt / r;
            if ratio > MAX_OVERLAP_RATIO {
                return Err(Instability::TooFast { particle: i, ratio });
            }
        }
        Ok(())
    }

    /// Translational plus rotational kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| {
                0.5 * p.mass[i] * p.velocity[i].norm_squared()
                    + 0.5 * p.inertia[i] * p.angular_velocity[i].norm_squared()
            })
            .sum()
    }
}
