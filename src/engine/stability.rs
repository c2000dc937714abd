//! Stability limit of the explicit integrator.

use super::contact::ContactLaw;

/// Largest stable step of velocity Verlet on a damped oscillator of stiffness k, mass m and
/// viscous coefficient c: Δt = 2/ω (√(1+ζ²) - ζ), ω = √(k/m), ζ = c / (2√(k m)).
pub fn oscillator_limit(stiffness: f64, mass: f64, damping: f64) -> f64 {
    let omega = (stiffness / mass).sqrt();
    let zeta = damping / (2.0 * (stiffness * mass).sqrt());
    2.0 / omega * ((1.0 + zeta * zeta).sqrt() - zeta)
}

/// The limit of one body on a wall and the mode that sets it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepLimit {
    pub dt: f64,
    pub mode: &'static str,
    pub overlap: f64,
}

/// Limit for a body of mass m, moment of inertia I and lever arm r on a rigid wall, with the
/// stiffness taken at `overlap`: the normal mode (k_n, m) and the tangential–rotational mode
/// (k_t, 1/(1/m + r²/I)), whichever is faster.
pub fn wall_contact_limit<L: ContactLaw>(
    law: &L,
    overlap: f64,
    radius: f64,
    mass: f64,
    inertia: f64,
) -> StepLimit {
    let c = law.coefficients(overlap, radius, mass);
    let rolling_mass = 1.0 / (1.0 / mass + radius * radius / inertia);
    let normal = oscillator_limit(c.normal_stiffness, mass, c.normal_damping);
    let tangential = oscillator_limit(c.tangential_stiffness, rolling_mass, c.tangential_damping);
    if normal <= tangential {
        StepLimit {
            dt: normal,
            mode: "normal",
            overlap,
        }
    } else {
        StepLimit {
            dt: tangential,
            mode: "tangential-rotational",
            overlap,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates a linear oscillator just below and just above the limit.
    fn grows(stiffness: f64, mass: f64, damping: f64, dt: f64) -> bool {
        let (mut x, mut v) = (1.0f64, 0.0f64);
        let mut a = -stiffness / mass * x;
        for _ in 0..20_000 {
            v += 0.5 * dt * a;
            x += dt * v;
            a = (-stiffness * x - damping * v) / mass;
            v += 0.5 * dt * a;
        }
        x.is_nan() || x.abs() > 100.0
    }

    #[test]
    fn undamped_limit_is_two_over_omega() {
        let limit = oscillator_limit(4.0, 1.0, 0.0);
        assert!((limit - 1.0).abs() < 1e-15);
        assert!(!grows(4.0, 1.0, 0.0, 0.99 * limit));
        assert!(grows(4.0, 1.0, 0.0, 1.01 * limit));
    }

    #[test]
    fn limit_bounds_the_tangential_mode_of_a_sphere() {
        let law = crate::engine::LinearSpring {
            normal_stiffness: 1e4,
            shear_stiffness: 1e4,
            damping_ratio: 0.0,
            friction: 1e3,
        };
        // k_t (1/m + r²/I) = 3.5 k/m for a sphere: faster than the normal mode.
        let limit = wall_contact_limit(&law, 1e-6, 1.0, 1.0, 0.4);
        assert_eq!(limit.mode, "tangential-rotational");
        assert!((limit.dt - 2.0 / (3.5e4f64).sqrt()).abs() < 1e-12);
    }
}
