//! Particles, walls and the time integration.

use nalgebra::Vector3;

use super::contact::{resolve, ContactForce, ContactGeometry, ContactLaw};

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
    /// Velocities predicted at the force evaluation time, seen by the viscous terms.
    pub contact_velocity: Vec<Vector3<f64>>,
    pub contact_angular_velocity: Vec<Vector3<f64>>,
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
        self.contact_velocity.push(Vector3::zeros());
        self.contact_angular_velocity.push(Vector3::zeros());
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.len() - 1
    }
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

/// State of one particle–particle contact.
#[derive(Clone, Copy, Debug)]
pub struct PairContact {
    pub i: usize,
    pub j: usize,
    pub history: Vector3<f64>,
    /// Force on i (j gets the opposite).
    pub force: ContactForce,
    pub overlap: f64,
}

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
    pub pair_contacts: Vec<PairContact>,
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
            pair_contacts: Vec::new(),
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
    }

    fn compute_forces(&mut self, dt: f64) {
        let p = &mut self.particles;
        // The drift leaves half-step velocities; the viscous terms need those at the new time, so
        // they are predicted with the last forces (a first-order lag in every damped contact
        // otherwise: Δt/2 in the rise of a damped friction force).
        let h = 0.5 * dt;
        for ((((cv, v), f), im), m) in p
            .contact_velocity
            .iter_mut()
            .zip(&p.velocity)
            .zip(p.force.iter_mut())
            .zip(&p.inv_mass)
            .zip(&p.mass)
        {
            *cv = v + *f * (h * im);
            *f = self.gravity * *m;
        }
        for (((cw, w), t), ii) in p
            .contact_angular_velocity
            .iter_mut()
            .zip(&p.angular_velocity)
            .zip(p.torque.iter_mut())
            .zip(&p.inv_inertia)
        {
            *cw = if self.rotations_blocked {
                Vector3::zeros()
            } else {
                w + *t * (h * ii)
            };
            *t = Vector3::zeros();
        }
        let mut worst = self.max_overlap_ratio;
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
                    rel_velocity: p.contact_velocity[i] + p.contact_angular_velocity[i].cross(&lever)
                        - wall.velocity,
                    eff_radius: r,
                    eff_mass: p.mass[i],
                };
                let force = resolve(&self.law, &geo, &mut slot.history, dt);
                slot.active = true;
                slot.force = force;
                slot.overlap = overlap;
                p.force[i] += force.total(&wall.normal);
                p.torque[i] += lever.cross(&force.tangential);
                if overlap > worst.0 * r {
                    worst = (overlap / r, i);
                }
            }
        }
        self.compute_pair_forces(dt, &mut worst);
        self.max_overlap_ratio = worst;
        let p = &mut self.particles;
        if self.dimension == Dimension::Two {
            for i in 0..p.position.len() {
                p.force[i].z = 0.0;
                p.torque[i].x = 0.0;
                p.torque[i].y = 0.0;
            }
        }
    }

    /// Particle pairs by direct search, keeping the history of pairs that stay in contact.
    /// The lever arm is the full radius on each side (as in LAMMPS' granular pair styles).
    fn compute_pair_forces(&mut self, dt: f64, worst: &mut (f64, usize)) {
        let p = &mut self.particles;
        let n = p.position.len();
        if n < 2 {
            return;
        }
        let previous = std::mem::take(&mut self.pair_contacts);
        let mut k = 0;
        for i in 0..n {
            for j in i + 1..n {
                let branch = p.position[i] - p.position[j];
                let reach = p.radius[i] + p.radius[j];
                let dist2 = branch.norm_squared();
                if dist2 >= reach * reach {
                    continue;
                }
                while k < previous.len() && (previous[k].i, previous[k].j) < (i, j) {
                    k += 1;
                }
                let mut history = match previous.get(k) {
                    Some(c) if (c.i, c.j) == (i, j) => c.history,
                    _ => Vector3::zeros(),
                };
                let dist = dist2.sqrt();
                let normal = branch / dist;
                let overlap = reach - dist;
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let vi = p.contact_velocity[i] + p.contact_angular_velocity[i].cross(&(normal * -ri));
                let vj = p.contact_velocity[j] + p.contact_angular_velocity[j].cross(&(normal * rj));
                let geo = ContactGeometry {
                    overlap,
                    normal,
                    rel_velocity: vi - vj,
                    eff_radius: ri * rj / reach,
                    eff_mass: p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]),
                };
                let force = resolve(&self.law, &geo, &mut history, dt);
                let total = force.total(&normal);
                p.force[i] += total;
                p.force[j] -= total;
                p.torque[i] += (normal * -ri).cross(&force.tangential);
                p.torque[j] += (normal * -rj).cross(&force.tangential);
                let ratio = overlap / ri.min(rj);
                if ratio > worst.0 {
                    *worst = (ratio, i);
                }
                self.pair_contacts.push(PairContact {
                    i,
                    j,
                    history,
                    force,
                    overlap,
                });
            }
        }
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
