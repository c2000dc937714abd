//! The state of the particles, as parallel arrays.

use nalgebra::Vector3;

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
    /// The smallest radius, kept likewise (equal to the largest in a sample of one size). With
    /// `one_mass`, private: `common_size` answers for them, and radii and masses are never changed
    /// after `push`, which the pair loop's one-size path relies on.
    min_radius: f64,
    /// Whether every particle has the first one's mass.
    one_mass: bool,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The radius of every particle, when they all have the same.
    pub fn common_radius(&self) -> Option<f64> {
        (!self.is_empty() && self.min_radius == self.max_radius).then_some(self.max_radius)
    }

    /// The radius and mass of every particle, when they all have the same.
    pub fn common_size(&self) -> Option<(f64, f64)> {
        self.common_radius()
            .filter(|_| self.one_mass)
            .map(|r| (r, self.mass[0]))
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
        self.min_radius = if self.len() == 1 {
            radius
        } else {
            self.min_radius.min(radius)
        };
        self.mass.push(mass);
        self.one_mass = self.mass.len() == 1 || (self.one_mass && mass == self.mass[0]);
        self.inertia.push(inertia);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.len() - 1
    }
}

/// A particle as the contact loops see it: one cache line. The velocity is the one at the force
/// time, which the pair loop's tangential springs also advance by: with the prediction a damped
/// world makes (`World::lead`) that runs a spring ahead by v_t Δt/2, first order. The walls'
/// contacts advance by the half-step velocity instead (`walls::Body`); the pairs would need a
/// second velocity here, a second cache line, and their cases are quasi-static, where the two
/// velocities differ by the particles' accelerations times Δt/2, next to nothing.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct PointState {
    pub position: Vector3<f64>,
    pub radius: f64,
    pub velocity: Vector3<f64>,
    pub mass: f64,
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
