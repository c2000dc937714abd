//! Particles, walls and the time integration.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::cell::Cell;
use super::contact::{resolve, ContactForce, ContactGeometry, ContactLaw};
use super::neighbors::NeighborList;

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
    /// position, and the velocities predicted at the force evaluation time that the viscous
    /// terms see.
    pub at_contact: Vec<PointState>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// 1/m and 1/I: the kicks multiply, a division costs as much as the rest of a kick.
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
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
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            radius,
            mass,
        });
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.len() - 1
    }
}

/// A particle as the contact loops see it.
#[derive(Clone, Copy, Debug)]
pub struct PointState {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub angular_velocity: Vector3<f64>,
    pub radius: f64,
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

/// What one chunk of pairs adds up: virial, affine stiffness, worst overlap (ratio, particle).
type ChunkSums = (Matrix3<f64>, Matrix3<f64>, (f64, usize));

/// Why a run was stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Instability {
    NonFinite { particle: usize },
    Overlap { particle: usize, ratio: f64 },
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
    /// Per listed pair, in the list's order: the force on i (zero when apart) and the torques on i
    /// and j; what the particles sum.
    pub pair_force: Vec<Vector3<f64>>,
    pub pair_torque: Vec<[Vector3<f64>; 2]>,
    /// Per listed pair, what sampling reads (overlap, normal force, sliding); filled only at force
    /// evaluations where `want_diagnostics` is set.
    pub pair_out: Vec<PairOut>,
    pub want_diagnostics: bool,
    /// Σ f ⊗ l over pair contacts and Σ f ⊗ (r n) over wall contacts at the last force evaluation (N m).
    pub contact_virial: Matrix3<f64>,
    /// Affine tangent stiffness of the pair contacts times the volume (N m): the change of V σ_ii
    /// per unit (extension) strain along j is −Σ l² ((k_n − k_t) n_i² n_j² + k_t δ_ij n_i²), the
    /// elastic (sticking) value even for sliding contacts, an upper bound on the true tangent.
    /// What a stress servo needs to turn a stress error into a strain. Computed only at force
    /// evaluations where `want_stiffness` is set (it costs a quarter of the pair loop).
    pub affine_stiffness: Matrix3<f64>,
    pub want_stiffness: bool,
    max_overlap_ratio: (f64, usize),
    forces_ready: bool,
}

impl<L: ContactLaw> World<L> {
    pub fn new(dimension: Dimension, law: L, dt: f64) -> Self {
        World {
            dimension,
            particles: Particles::default(),
            walls: Vec::new(),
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
            pair_force: Vec::new(),
            pair_torque: Vec::new(),
            pair_out: Vec::new(),
            want_diagnostics: true,
            contact_virial: Matrix3::zeros(),
            affine_stiffness: Matrix3::zeros(),
            want_stiffness: true,
            max_overlap_ratio: (0.0, 0),
            forces_ready: false,
        }
    }

    /// Computes the forces of the initial state without advancing any history; `step` calls it
    /// once by itself, call it directly to read the forces at t = 0.
    pub fn prepare(&mut self) {
        self.wall_contacts
            .resize(self.particles.len() * self.walls.len(), WallContact::default());
        self.compute_forces(0.0);
        self.forces_ready = true;
    }

    /// One velocity-Verlet step: half kick, drift, forces at the new positions (with the half-step
    /// velocities, as LAMMPS does), half kick. Second order for positions and for the accumulated
    /// rotation, which advances by the half-step angular velocity (the midpoint rule, exact under
    /// a constant torque).
    pub fn step(&mut self) {
        if !self.forces_ready {
            self.prepare();
        }
        let dt = self.dt;
        self.kick(0.5 * dt);
        self.drift();
        self.compute_forces(dt);
        self.kick(0.5 * dt);
        self.steps += 1;
        self.time = self.steps as f64 * dt;
    }

    /// Advances until `time` is reached (to within half a step).
    pub fn run_until(&mut self, time: f64) {
        while self.time < time - 0.5 * self.dt {
            self.step();
        }
    }

    #[inline]
    fn kick(&mut self, h: f64) {
        let p = &mut self.particles;
        for ((v, f), im) in p.velocity.iter_mut().zip(&p.force).zip(&p.inv_mass) {
            *v += f * (h * im);
        }
        if !self.rotations_blocked {
            for ((w, t), ii) in p.angular_velocity.iter_mut().zip(&p.torque).zip(&p.inv_inertia) {
                *w += t * (h * ii);
            }
        }
    }

    #[inline]
    fn drift(&mut self) {
        let dt = self.dt;
        let p = &mut self.particles;
        for (x, v) in p.position.iter_mut().zip(&p.velocity) {
            *x += v * dt;
        }
        for (a, w) in p.rotation.iter_mut().zip(&p.angular_velocity) {
            *a += w * dt;
        }
        if let Some(cell) = self.cell.as_mut() {
            cell.deform(dt, &mut p.position);
            for x in p.position.iter_mut() {
                cell.wrap(x);
            }
        }
    }

    fn compute_forces(&mut self, dt: f64) {
        let p = &mut self.particles;
        // The drift leaves half-step velocities; the viscous terms need those at the new time, so
        // they are predicted with the last forces (a first-order lag in every damped contact
        // otherwise: Δt/2 in the rise of a damped friction force).
        let h = 0.5 * dt;
        for ((((s, x), v), f), im) in p
            .at_contact
            .iter_mut()
            .zip(&p.position)
            .zip(&p.velocity)
            .zip(p.force.iter_mut())
            .zip(&p.inv_mass)
        {
            s.position = *x;
            s.velocity = v + *f * (h * im);
            *f = self.gravity * s.mass;
        }
        for (((s, w), t), ii) in p
            .at_contact
            .iter_mut()
            .zip(&p.angular_velocity)
            .zip(p.torque.iter_mut())
            .zip(&p.inv_inertia)
        {
            s.angular_velocity = if self.rotations_blocked {
                Vector3::zeros()
            } else {
                w + *t * (h * ii)
            };
            *t = Vector3::zeros();
        }
        let mut worst = self.max_overlap_ratio;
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
                let geo = ContactGeometry {
                    overlap,
                    normal: wall.normal,
                    rel_velocity: p.at_contact[i].velocity + p.at_contact[i].angular_velocity.cross(&lever)
                        - wall.velocity,
                    eff_radius: r,
                    eff_mass: p.mass[i],
                };
                let force = resolve(&self.law, &geo, &mut slot.history, dt);
                slot.active = true;
                slot.force = force;
                slot.overlap = overlap;
                let total = force.total(&wall.normal);
                p.force[i] += total;
                p.torque[i] += lever.cross(&force.tangential);
                // The contact point is at -r n from the centre: -f ⊗ (x_c - x) = f ⊗ (r n).
                virial += total * (wall.normal * r).transpose();
                if overlap > worst.0 * r {
                    worst = (overlap / r, i);
                }
            }
        }
        self.contact_virial = virial;
        self.compute_pair_forces(dt, &mut worst);
        self.max_overlap_ratio = worst;
        let p = &mut self.particles;
        if self.local_damping > 0.0 {
            let alpha = self.local_damping;
            for (f, s) in p.force.iter_mut().zip(&p.at_contact) {
                let v = s.velocity;
                for k in 0..3 {
                    if v[k] != 0.0 {
                        f[k] -= alpha * f[k].abs() * v[k].signum();
                    }
                }
            }
        }
        if self.dimension == Dimension::Two {
            for i in 0..p.position.len() {
                p.force[i].z = 0.0;
                p.torque[i].x = 0.0;
                p.torque[i].y = 0.0;
            }
        }
    }

    /// Pair forces from the neighbour list: each pair in parallel into its own slot, then each
    /// particle sums its slots in list order, so the result does not depend on the thread count.
    /// The lever arm is the full radius on each side (as in LAMMPS' granular pair styles).
    fn compute_pair_forces(&mut self, dt: f64, worst: &mut (f64, usize)) {
        let n = self.particles.len();
        if n < 2 {
            return;
        }
        let max_radius = self.particles.radius.iter().copied().fold(0.0, f64::max);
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
            self.pair_out = vec![PairOut::default(); n];
            self.pair_force = vec![Vector3::zeros(); n];
            self.pair_torque = vec![[Vector3::zeros(); 2]; n];
        }
        let p = &self.particles;
        let law = &self.law;
        let blocked = self.rotations_blocked;
        let want_stiffness = self.want_stiffness;
        let diagnostics = self.want_diagnostics;
        let partials: Vec<ChunkSums> = self
            .neighbors
            .pairs
            .par_chunks(PAIR_CHUNK)
            .zip(self.neighbors.history.par_chunks_mut(PAIR_CHUNK))
            .zip(self.pair_force.par_chunks_mut(PAIR_CHUNK))
            .zip(self.pair_torque.par_chunks_mut(PAIR_CHUNK))
            .zip(self.pair_out.par_chunks_mut(PAIR_CHUNK))
            .map(|((((pairs, history), forces), torques), out)| {
                let mut virial = Matrix3::zeros();
                let mut stiffness = Matrix3::zeros();
                let mut worst = (0.0f64, 0usize);
                let slots = forces.iter_mut().zip(torques.iter_mut()).zip(out.iter_mut());
                for ((pair, h), ((force, torque), o)) in pairs.iter().zip(history.iter_mut()).zip(slots) {
                    let (i, j) = (pair[0] as usize, pair[1] as usize);
                    let (a, b) = (&p.at_contact[i], &p.at_contact[j]);
                    let branch = match cell {
                        Some(c) => c.branch(&a.position, &b.position),
                        None => a.position - b.position,
                    };
                    let (ri, rj) = (a.radius, b.radius);
                    let reach = ri + rj;
                    let dist2 = branch.norm_squared();
                    if dist2 >= reach * reach {
                        *h = Vector3::zeros();
                        *force = Vector3::zeros();
                        if !blocked {
                            *torque = [Vector3::zeros(); 2];
                        }
                        if diagnostics {
                            o.touching = false;
                        }
                        continue;
                    }
                    let dist = dist2.sqrt();
                    let normal = branch * (1.0 / dist);
                    let overlap = reach - dist;
                    let mut rel = a.velocity - b.velocity;
                    if !blocked {
                        rel += a.angular_velocity.cross(&(normal * -ri))
                            - b.angular_velocity.cross(&(normal * rj));
                    }
                    if let Some(c) = cell {
                        rel += c.affine_velocity(&branch);
                    }
                    let geo = ContactGeometry {
                        overlap,
                        normal,
                        rel_velocity: rel,
                        eff_radius: ri * rj / reach,
                        eff_mass: a.mass * b.mass / (a.mass + b.mass),
                    };
                    let f = resolve(law, &geo, h, dt);
                    let total = f.total(&normal);
                    *force = total;
                    if !blocked {
                        *torque = [
                            (normal * -ri).cross(&f.tangential),
                            (normal * -rj).cross(&f.tangential),
                        ];
                    }
                    if diagnostics {
                        *o = PairOut {
                            touching: true,
                            overlap,
                            force: total,
                            normal_force: f.normal,
                            sliding: f.sliding,
                        };
                    }
                    virial += total * branch.transpose();
                    if want_stiffness {
                        let n2 = normal.component_mul(&normal) * dist;
                        stiffness += (f.normal_stiffness - f.tangential_stiffness) * n2 * n2.transpose()
                            + Matrix3::from_diagonal(&(n2 * (f.tangential_stiffness * dist)));
                    }
                    let small = ri.min(rj);
                    if overlap > worst.0 * small {
                        worst = (overlap / small, i);
                    }
                }
                (virial, stiffness, worst)
            })
            .collect();
        if want_stiffness {
            self.affine_stiffness = Matrix3::zeros();
        }
        for (virial, stiffness, w) in partials {
            self.contact_virial += virial;
            if want_stiffness {
                self.affine_stiffness += stiffness;
            }
            if w.0 > worst.0 {
                *worst = w;
            }
        }
        let (forces, torques) = (&self.pair_force, &self.pair_torque);
        let (offsets, entries) = (&self.neighbors.offsets, &self.neighbors.entries);
        let p = &mut self.particles;
        p.force
            .par_iter_mut()
            .zip(p.torque.par_iter_mut())
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, (f, t))| {
                for &e in &entries[offsets[i] as usize..offsets[i + 1] as usize] {
                    let (k, side) = ((e >> 1) as usize, (e & 1) as usize);
                    if side == 0 {
                        *f += forces[k];
                    } else {
                        *f -= forces[k];
                    }
                    if !blocked {
                        *t += torques[k][side];
                    }
                }
            });
    }

    /// Average stress of the cell (Pa), compression positive: (Σ_c f ⊗ l + Σ_p m u ⊗ u) / V, with u the
    /// velocity about the affine field. Needs the cell (or a volume for wall-bounded samples).
    pub fn stress(&self, volume: f64) -> Matrix3<f64> {
        let p = &self.particles;
        let mut kinetic = Matrix3::zeros();
        for (v, m) in p.velocity.iter().zip(&p.mass) {
            kinetic += *m * v * v.transpose();
        }
        (self.contact_virial + kinetic) / volume
    }

    /// Contacts touching at the last force evaluation with diagnostics on.
    pub fn touching_pairs(&self) -> impl Iterator<Item = ([u32; 2], &PairOut)> {
        self.neighbors
            .pairs
            .iter()
            .copied()
            .zip(&self.pair_out)
            .filter(|(_, o)| o.touching)
    }

    /// Detects a run that has left the physics: non-finite state or absurd overlap since the last
    /// call.
    pub fn check_health(&mut self) -> Result<(), Instability> {
        let (ratio, particle) = std::mem::replace(&mut self.max_overlap_ratio, (0.0, 0));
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
