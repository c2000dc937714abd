//! The world a run advances: its state, its parameters, what the force evaluations are asked to
//! compute, and the stepper's scratch. The stepper itself is spread over `integrate` (the two
//! per-particle passes), `walls` and `schedule` (the pair loop over the threads); `health` detects
//! a run that has left the physics.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::cell::Cell;
use super::contact::ContactLaw;
use super::integrate::{PARALLEL_MIN, PIECE};
use super::kinetic;
use super::neighbors::{NeighborList, ONE_BLOCK};
use super::particles::{PairOut, Particles};
use super::team::{Par, Sharing, Team};
use super::walls::{Wall, WallContact};

/// Spheres move in 3D; disks move in the xy plane and turn about z only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    Three,
    Two,
}

/// How the world is integrated. Each field's default is what `World::new` sets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Spheres in 3D, or disks in the xy plane (set by `World::new`).
    pub dimension: Dimension,
    /// The time step (s), set by `World::new`.
    pub dt: f64,
    /// Body acceleration (m/s²); zero by default.
    pub gravity: Vector3<f64>,
    /// Irrotational runs: angular velocities stay exactly zero. Off by default.
    pub rotations_blocked: bool,
    /// Cundall's non-viscous damping: each force component is reduced by this fraction of its
    /// magnitude against the particle's velocity. It acts on out-of-balance forces only. Zero by
    /// default.
    pub local_damping: f64,
    /// Friction of the particle–wall contacts when it differs from the law's; `None` by default.
    pub wall_friction: Option<f64>,
}

/// What the force evaluations compute beyond the forces; both on by default. Switching them off
/// between samples saves most of their cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Requests {
    /// The shear terms of the virial and each pair's `PairOut` (what sampling reads).
    pub diagnostics: bool,
    /// The affine tangent stiffness (what a stress servo reads).
    pub stiffness: bool,
    /// Σ m u ⊗ u summed by a step's last pass (particles with blocked rotations), which `stress`
    /// then reads instead of summing it in a pass of its own: the same bits without the pass.
    /// A velocity changed by hand after a step is not in it until the next step.
    pub kinetic: bool,
    /// With `stiffness`: count the sliding pair contacts (`ContactSums::sliding`).
    pub sliding: bool,
}

/// What the last force evaluation summed over the contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSums {
    /// Σ f ⊗ l over pair contacts and Σ f ⊗ (r n) over wall contacts (N m). The pairs'
    /// off-diagonal (shear) terms are summed only at force evaluations with
    /// `Requests::diagnostics` (a servo needs the diagonal, which is a third of the work); at others
    /// those entries are NaN, so a reader cannot take them for a value.
    pub virial: Matrix3<f64>,
    /// Affine tangent stiffness of the pair contacts times the volume (N m): V times the fall of
    /// σ_ii per unit (extension) strain along j, Σ l² ((k_n + f_n/l − k_t) n_i² n_j² + k_t δ_ij n_i²)
    /// plus V σ_ii (1 − 2δ_ij). The springs take the elastic (sticking) k_t even for sliding contacts,
    /// an upper bound on the true tangent, and none for a frictionless law; the f_n/l and σ terms
    /// are the stress the strain carries along (the forces stretching and turning with their
    /// contacts, the volume's change).
    /// What a stress servo needs to turn a stress error into a strain. Computed only with
    /// `Requests::stiffness` (it costs a quarter of the pair loop).
    pub stiffness: Matrix3<f64>,
    /// The same sum with the contacts' viscous coefficients (N m s): the change of V σ_ii per unit
    /// strain rate along j from the dashpots, which follows the rate within the step. Zero for an
    /// undamped law; computed with `stiffness`.
    pub damping: Matrix3<f64>,
    /// The largest pair overlap over the smaller radius at any force evaluation since it was last
    /// set to zero (the engine never resets it): a running maximum read without a pass over the
    /// pairs.
    pub peak_pair_overlap_ratio: f64,
    /// Pair contacts sliding at the last evaluation with `Requests::stiffness` and
    /// `Requests::sliding`.
    pub sliding: u64,
}

/// A set of particles, walls and one contact law, advanced by velocity Verlet.
#[derive(Clone, Debug)]
pub struct World<L: ContactLaw> {
    // State.
    pub particles: Particles,
    pub walls: Vec<Wall>,
    /// Particle-major: index `particle * walls.len() + wall`.
    pub wall_contacts: Vec<WallContact>,
    /// Forces applied to the particles besides contacts and gravity (N), by particle index; empty
    /// for none, else one per particle. A confining pressure on a free face acts through them.
    pub applied: Vec<Vector3<f64>>,
    /// The periodic cell, if any.
    pub cell: Option<Cell>,
    /// The pairs within reach and their tangential histories.
    pub neighbors: NeighborList,
    pub time: f64,
    pub steps: u64,
    // Model and parameters.
    pub law: L,
    pub params: Params,
    // What the force evaluations compute, and what they found.
    pub requests: Requests,
    pub sums: ContactSums,
    /// What the stepper keeps between its passes; nothing of it is state or configuration.
    pub(super) scratch: Scratch,
    /// Wall-clock time per phase of a step, accumulated when `Some` (benchmarks set it).
    pub timing: Option<PhaseTimes>,
}

/// Seconds spent in each phase of `step`, summed over steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Half kick, drift and the contact state (one pass over the particles).
    pub first_half: f64,
    /// Wall contacts.
    pub walls: f64,
    /// The neighbour list's displacement check and its rebuilds.
    pub neighbors: f64,
    /// The pair loop (blocks and cross-block pairs in parallel) and its sums.
    pub pairs: f64,
    /// Cross-block slots, damping and the second half kick (one pass over the particles).
    pub second_half: f64,
    /// Rebuilds of the neighbour list within `neighbors`.
    pub rebuilds: u64,
    /// How the passes of `first_half`, of the forces (the parallel passes of `neighbors` and
    /// `pairs`; the walls and the list's rebuilds run on the leader, outside any piece) and of
    /// `second_half` were shared between the threads (zeros on one thread).
    pub sharing: [Sharing; 3],
}

impl PhaseTimes {
    pub fn total(&self) -> f64 {
        self.first_half + self.walls + self.neighbors + self.pairs + self.second_half
    }
}

/// Adds the time since `start` to a phase when timing.
#[inline(always)]
pub(super) fn lap(
    timing: &mut Option<PhaseTimes>,
    start: Option<std::time::Instant>,
    phase: fn(&mut PhaseTimes) -> &mut f64,
) {
    if let (Some(t), Some(s)) = (timing.as_mut(), start) {
        *phase(t) += s.elapsed().as_secs_f64();
    }
}

/// Now, when timing.
#[inline(always)]
pub(super) fn clock(timing: &Option<PhaseTimes>) -> Option<std::time::Instant> {
    timing.map(|_| std::time::Instant::now())
}

/// The stepper's own buffers and flags.
#[derive(Clone, Debug, Default)]
pub(super) struct Scratch {
    /// Per cross-block pair, two slots in the particles' order (the list's `slots`): the force
    /// and torque on i, and on j (zero when apart); what the particles sum.
    pub(super) pair_force: Vec<Vector3<f64>>,
    pub(super) pair_torque: Vec<Vector3<f64>>,
    /// The last pair loop added the cross-block pairs' forces straight into the particles (on
    /// one thread): the slots above are then not read.
    pub(super) cross_applied: bool,
    /// Per listed pair, what sampling reads (overlap, normal force, sliding); filled only at force
    /// evaluations with `Requests::diagnostics`.
    pub(super) pair_out: Vec<PairOut>,
    /// The largest overlap over the radius since the last health check, and its particle.
    pub(super) max_overlap_ratio: (f64, usize),
    pub(super) forces_ready: bool,
    /// The largest squared displacement since the list's build, found by this step's drift
    /// (`None` when the drift had no list to compare with); the neighbour check takes it.
    pub(super) moved: Option<f64>,
    /// Spins and torques are zero (the blocked pass then leaves them alone).
    pub(super) turning_cleared: bool,
    /// The drift's reference positions while there is no list (zeros; its result is unused).
    pub(super) unbuilt_reference: Vec<Vector3<f64>>,
    /// Σ m u ⊗ u as the last pass of step `.0` summed it (`Requests::kinetic`).
    pub(super) kinetic: Option<(u64, Matrix3<f64>)>,
}

impl<L: ContactLaw> World<L> {
    pub fn new(dimension: Dimension, law: L, dt: f64) -> Self {
        World {
            particles: Particles::default(),
            walls: Vec::new(),
            wall_contacts: Vec::new(),
            applied: Vec::new(),
            cell: None,
            neighbors: NeighborList::new(0.0),
            time: 0.0,
            steps: 0,
            law,
            params: Params {
                dimension,
                dt,
                gravity: Vector3::zeros(),
                rotations_blocked: false,
                local_damping: 0.0,
                wall_friction: None,
            },
            requests: Requests {
                diagnostics: true,
                stiffness: true,
                kinetic: false,
                sliding: false,
            },
            sums: ContactSums {
                virial: Matrix3::zeros(),
                stiffness: Matrix3::zeros(),
                damping: Matrix3::zeros(),
                peak_pair_overlap_ratio: 0.0,
                sliding: 0,
            },
            scratch: Scratch::default(),
            timing: None,
        }
    }

    /// Computes the forces of the initial state without advancing any history; `step` calls it
    /// once by itself, call it directly to read the forces at t = 0.
    pub fn prepare(&mut self) {
        self.wall_contacts
            .resize(self.particles.len() * self.walls.len(), WallContact::default());
        self.compute_forces_from_rest(0.0);
        self.scratch.forces_ready = true;
        // Turning forces may be back: the next blocked step clears them again.
        self.scratch.turning_cleared = false;
    }

    /// One velocity-Verlet step: half kick, drift, forces at the new positions (with the half-step
    /// velocities, as LAMMPS does), half kick. Second order for positions and for the accumulated
    /// rotation, which advances by the half-step angular velocity (the midpoint rule, exact under
    /// a constant torque). The per-particle work runs in two passes (kick, drift and the contact
    /// state; damping and kick), on all threads for large samples; a world of one body takes the
    /// whole step in one pass (see `steps`).
    pub fn step(&mut self) {
        self.steps(1);
    }

    /// `count` steps (see `step`). A world of one body with at most two walls, no cell and no
    /// phase timing takes them in one pass that keeps the body's state in registers (`alone`);
    /// the same bits as `count` calls of `step_by_passes`.
    pub fn steps(&mut self, count: u64) {
        if !self.scratch.forces_ready {
            self.prepare();
        }
        if count == 0 {
            return;
        }
        if self.alone() {
            self.alone_steps(count);
        } else {
            for _ in 0..count {
                self.step_by_passes();
            }
        }
    }

    /// One step in the passes that any world takes (what `step` does for more than one body).
    pub fn step_by_passes(&mut self) {
        if !self.scratch.forces_ready {
            self.prepare();
        }
        // One block of particles has nothing to share out.
        if self.particles.len() > ONE_BLOCK && rayon::current_num_threads() > 1 {
            let timed = self.timing.is_some();
            Team::with(timed, |team| self.advance(Par::Team(team)));
        } else {
            self.advance(Par::Serial);
        }
    }

    fn advance(&mut self, par: Par) {
        let dt = self.params.dt;
        let start = clock(&self.timing);
        let shared = self.add_sharing(0, par, None);
        self.first_half(dt, par);
        lap(&mut self.timing, start, |t| &mut t.first_half);
        let shared = self.add_sharing(0, par, shared);
        self.compute_forces(dt, par);
        let shared = self.add_sharing(1, par, shared);
        let start = clock(&self.timing);
        let kinetic = self.second_half(dt, par);
        lap(&mut self.timing, start, |t| &mut t.second_half);
        self.add_sharing(2, par, shared);
        self.steps += 1;
        self.scratch.kinetic = kinetic.map(|k| (self.steps, k));
        self.time = self.steps as f64 * dt;
    }

    /// When timing: adds the sharing since `before` (if any) to phase `k` and returns the sharing
    /// now. Nothing is read without timing.
    fn add_sharing(&mut self, k: usize, par: Par, before: Option<Sharing>) -> Option<Sharing> {
        let t = self.timing.as_mut()?;
        let now = par.sharing();
        if let Some(before) = before {
            t.sharing[k] += now - before;
        }
        Some(now)
    }

    /// Advances until `time` is reached (to within half a step).
    pub fn run_until(&mut self, time: f64) {
        while self.time < time - 0.5 * self.params.dt {
            self.step();
        }
    }

    /// Wall and pair forces onto the forces `begin_contact_state` started.
    pub(super) fn compute_forces(&mut self, dt: f64, par: Par) {
        let mut worst = self.scratch.max_overlap_ratio;
        if !self.applied.is_empty() {
            assert_eq!(
                self.applied.len(),
                self.particles.len(),
                "one applied force per particle"
            );
            for (f, a) in self.particles.force.iter_mut().zip(&self.applied) {
                *f += a;
            }
        }
        if self.walls.is_empty() {
            // No pass over the particles for nothing.
            self.sums.virial = Matrix3::zeros();
        } else {
            let start = clock(&self.timing);
            self.wall_forces_dispatched(dt, &mut worst);
            lap(&mut self.timing, start, |t| &mut t.walls);
        }
        self.compute_pair_forces(dt, &mut worst, par);
        self.scratch.max_overlap_ratio = worst;
    }

    /// Average stress of the cell (Pa), compression positive: (Σ_c f ⊗ l + Σ_p m u ⊗ u) / V, with u the
    /// velocity about the affine field. Needs the cell (or a volume for wall-bounded samples). The
    /// shear components are NaN after a force evaluation without diagnostics (see
    /// `contact_virial`).
    pub fn stress(&self, volume: f64) -> Matrix3<f64> {
        (self.sums.virial + self.kinetic_tensor()) / volume
    }

    /// Σ m u ⊗ u (kg m²/s²): as this step's last pass summed it, or summed now (`kinetic`).
    pub fn kinetic_tensor(&self) -> Matrix3<f64> {
        if let Some((step, k)) = self.scratch.kinetic {
            if step == self.steps {
                return k;
            }
        }
        let p = &self.particles;
        if p.len() >= PARALLEL_MIN {
            let parts: Vec<Matrix3<f64>> = p
                .velocity
                .par_chunks(PIECE)
                .zip(p.mass.par_chunks(PIECE))
                .map(|(v, m)| kinetic::chunk(v, m))
                .collect();
            kinetic::total(parts)
        } else {
            kinetic::total(kinetic::chunks(&p.velocity, &p.mass))
        }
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

    /// Folds `fold` over the touching pairs (index pair, what the last evaluation with diagnostics
    /// found) in fixed chunks of the list, on all threads for long lists, and combines the chunks
    /// in list order: the same bits on any number of threads.
    pub fn fold_touching<T, F, C>(&self, identity: T, fold: F, combine: C) -> T
    where
        T: Clone + Send + Sync,
        F: Fn(T, [u32; 2], &PairOut) -> T + Sync,
        C: Fn(T, T) -> T,
    {
        const CHUNK: usize = 16_384;
        let (pairs, out) = (&self.neighbors.pairs, &self.scratch.pair_out);
        let n = pairs.len().min(out.len());
        let part = |(ps, os): (&[[u32; 2]], &[PairOut])| {
            ps.iter()
                .zip(os)
                .filter(|(_, o)| o.touching)
                .fold(identity.clone(), |acc, (p, o)| fold(acc, *p, o))
        };
        let parts: Vec<T> = if n >= 4 * CHUNK {
            pairs[..n]
                .par_chunks(CHUNK)
                .zip(out[..n].par_chunks(CHUNK))
                .map(part)
                .collect()
        } else {
            pairs[..n]
                .chunks(CHUNK)
                .zip(out[..n].chunks(CHUNK))
                .map(part)
                .collect()
        };
        parts.into_iter().fold(identity.clone(), combine)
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
