//! Contact laws. A law maps the overlap to an elastic normal force and to the stiffnesses and
//! viscous coefficients of the contact; one shared routine turns those into forces, with the
//! tangential displacement history and the Coulomb cap, so every law treats friction alike.

use nalgebra::Vector3;

/// What a law needs to know of one contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Overlap δ > 0 (m).
    pub overlap: f64,
    /// Unit normal pointing from the other body into this one.
    pub normal: Vector3<f64>,
    /// Velocity of this body's contact point relative to the other body's (m/s).
    pub rel_velocity: Vector3<f64>,
    /// R* (m), wall: the particle radius.
    pub eff_radius: f64,
    /// m* (kg), wall: the particle mass.
    pub eff_mass: f64,
}

/// Coefficients of a contact at one overlap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactCoefficients {
    /// Elastic normal force (N).
    pub normal_force: f64,
    /// Tangent normal stiffness dFn/dδ (N/m).
    pub normal_stiffness: f64,
    /// Tangential stiffness (N/m).
    pub tangential_stiffness: f64,
    /// Normal viscous coefficient (N s/m).
    pub normal_damping: f64,
    /// Tangential viscous coefficient (N s/m).
    pub tangential_damping: f64,
}

/// Force on this body from one contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForce {
    /// Normal force magnitude, ≥ 0 (the contact never pulls).
    pub normal: f64,
    /// Tangential force vector.
    pub tangential: Vector3<f64>,
    /// Whether the Coulomb cap was active.
    pub sliding: bool,
    /// Stiffnesses at this overlap (N/m). The tangential one is the spring's, also while sliding: a
    /// servo built on it then never overestimates how far a strain moves the stress.
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
}

impl ContactForce {
    pub fn total(&self, normal: &Vector3<f64>) -> Vector3<f64> {
        normal * self.normal + self.tangential
    }
}

/// A contact law: elastic and viscous coefficients as functions of the overlap, plus friction.
pub trait ContactLaw: Send + Sync {
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients;
    /// Coulomb coefficient μ = tan φ.
    fn friction(&self) -> f64;
}

/// Simplified Hertz–Mindlin (as in LIGGGHTS and EDEM): Fn = 4/3 E* √R* δ^(3/2),
/// Sn = 2 E* √(R* δ), St = 8 G* √(R* δ), viscous terms -2√(5/6) β √(S m*) v with
/// β = ln e / √(ln² e + π²).
#[derive(Clone, Copy, Debug)]
pub struct HertzMindlin {
    pub e_star: f64,
    pub g_star: f64,
    /// -2√(5/6) β ≥ 0.
    pub damping_factor: f64,
    pub friction: f64,
    /// -2√(5/6) β √(2E*) and -2√(5/6) β √(8G*): the viscous coefficients then need one square
    /// root per contact, √(a m*) with a = √(R* δ).
    normal_damping_scale: f64,
    tangential_damping_scale: f64,
}

impl HertzMindlin {
    pub fn new(e_star: f64, g_star: f64, restitution_beta: f64, friction: f64) -> Self {
        let damping_factor = -2.0 * (5.0f64 / 6.0).sqrt() * restitution_beta;
        HertzMindlin {
            e_star,
            g_star,
            damping_factor,
            friction,
            normal_damping_scale: damping_factor * (2.0 * e_star).sqrt(),
            tangential_damping_scale: damping_factor * (8.0 * g_star).sqrt(),
        }
    }
}

impl ContactLaw for HertzMindlin {
    #[inline]
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        let contact_radius = (eff_radius * overlap).sqrt();
        let sn = 2.0 * self.e_star * contact_radius;
        let st = 8.0 * self.g_star * contact_radius;
        let root = (contact_radius * eff_mass).sqrt();
        ContactCoefficients {
            // 4/3 E* √R* δ^(3/2) = 2/3 Sn δ.
            normal_force: 2.0 / 3.0 * sn * overlap,
            normal_stiffness: sn,
            tangential_stiffness: st,
            normal_damping: self.normal_damping_scale * root,
            tangential_damping: self.tangential_damping_scale * root,
        }
    }

    fn friction(&self) -> f64 {
        self.friction
    }
}

/// Linear springs (Ke & Bray 1995): Fn = kn δ, tangential spring ks, optional viscous damping
/// at a fraction ζ of the critical value 2√(k m*).
#[derive(Clone, Copy, Debug)]
pub struct LinearSpring {
    pub normal_stiffness: f64,
    pub shear_stiffness: f64,
    pub damping_ratio: f64,
    pub friction: f64,
}

impl ContactLaw for LinearSpring {
    #[inline]
    fn coefficients(&self, overlap: f64, _eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        let critical = 2.0 * self.damping_ratio;
        ContactCoefficients {
            normal_force: self.normal_stiffness * overlap,
            normal_stiffness: self.normal_stiffness,
            tangential_stiffness: self.shear_stiffness,
            normal_damping: critical * (self.normal_stiffness * eff_mass).sqrt(),
            tangential_damping: critical * (self.shear_stiffness * eff_mass).sqrt(),
        }
    }

    fn friction(&self) -> f64 {
        self.friction
    }
}

/// Forces of one contact. `history` is the accumulated tangential displacement ξ: it is first
/// turned into the current tangent plane (keeping its length, so a rotating contact keeps its
/// spring), then advanced by the tangential relative velocity times `dt`. The tangential force is
/// -kt ξ - γt vt, capped at μ Fn; when capped, ξ is set back to the displacement that the capped
/// force implies, so the spring holds exactly the sliding force when the slip reverses.
#[inline(always)]
pub fn resolve<L: ContactLaw>(
    law: &L,
    geo: &ContactGeometry,
    history: &mut Vector3<f64>,
    dt: f64,
) -> ContactForce {
    let c = law.coefficients(geo.overlap, geo.eff_radius, geo.eff_mass);
    let n = geo.normal;
    let vn = geo.rel_velocity.dot(&n);
    let vt = geo.rel_velocity - n * vn;
    let normal = (c.normal_force - c.normal_damping * vn).max(0.0);

    let off_plane = history.dot(&n);
    if off_plane != 0.0 {
        let mut projected = *history - n * off_plane;
        let projected2 = projected.norm_squared();
        if projected2 > 0.0 {
            // Keep the length: factor √(1 + q), q = off²/proj²; for the tiny turns of a contact
            // in one step, 1 + q/2 − q²/8 is that root to 1e-16 without a square root.
            let q = off_plane * off_plane / projected2;
            projected *= if q < 1e-5 {
                1.0 + q * (0.5 - 0.125 * q)
            } else {
                (1.0 + q).sqrt()
            };
        }
        *history = projected;
    }
    *history += vt * dt;

    let kt = c.tangential_stiffness;
    let mut tangential = -(*history * kt) - vt * c.tangential_damping;
    let limit = law.friction() * normal;
    let magnitude2 = tangential.norm_squared();
    let sliding = magnitude2 > limit * limit;
    if sliding {
        tangential *= limit / magnitude2.sqrt();
        *history = if kt > 0.0 {
            -(tangential + vt * c.tangential_damping) * (1.0 / kt)
        } else {
            Vector3::zeros()
        };
    }
    ContactForce {
        normal,
        tangential,
        sliding,
        normal_stiffness: c.normal_stiffness,
        tangential_stiffness: kt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn geometry(rel_velocity: Vector3<f64>) -> ContactGeometry {
        ContactGeometry {
            overlap: 1e-9,
            normal: Vector3::z(),
            rel_velocity,
            eff_radius: 5e-4,
            eff_mass: 1e-6,
        }
    }

    #[test]
    fn hertz_normal_force_and_stiffness_agree() {
        let law = HertzMindlin::new(3e10, 7e9, 0.0, 0.5);
        let (d, r) = (1e-9, 5e-4);
        let c = law.coefficients(d, r, 1e-6);
        assert_relative_eq!(
            c.normal_force,
            4.0 / 3.0 * 3e10 * r.sqrt() * d.powf(1.5),
            max_relative = 1e-14
        );
        let c2 = law.coefficients(d * (1.0 + 1e-6), r, 1e-6);
        let numeric = (c2.normal_force - c.normal_force) / (d * 1e-6);
        assert_relative_eq!(numeric, c.normal_stiffness, max_relative = 1e-5);
        assert_eq!(c.normal_damping, 0.0);
    }

    #[test]
    fn tangential_force_is_capped_and_history_consistent() {
        let law = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            damping_ratio: 0.0,
            friction: 0.3,
        };
        let mut history = Vector3::zeros();
        let geo = geometry(Vector3::new(1.0, 0.0, 0.0));
        let f = resolve(&law, &geo, &mut history, 1e-3);
        // Spring: 1e5 N/m × 1e-3 m = 100 N, cap 0.3 × 1e6 × 1e-9 N.
        assert!(f.sliding);
        assert_relative_eq!(f.tangential.norm(), 0.3 * 1e6 * 1e-9, max_relative = 1e-14);
        assert!(f.tangential.x < 0.0);
        assert_relative_eq!(history.x * 1e5, 0.3 * 1e-3, max_relative = 1e-12);
    }

    #[test]
    fn history_turns_with_the_contact_and_keeps_its_length() {
        let law = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            damping_ratio: 0.0,
            friction: 1e9,
        };
        let mut history = Vector3::new(1e-6, 0.0, 1e-6);
        let f = resolve(&law, &geometry(Vector3::zeros()), &mut history, 1e-3);
        assert_relative_eq!(history.z, 0.0);
        assert_relative_eq!(history.x, 2f64.sqrt() * 1e-6, max_relative = 1e-14);
        assert_relative_eq!(f.tangential.x, -1e5 * 2f64.sqrt() * 1e-6, max_relative = 1e-14);
    }
}
