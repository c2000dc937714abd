//! Stability limit of the explicit integrator.

use super::contact::ContactLaw;

/// Largest stable step of the engine's velocity Verlet on one mode of stiffness k, mass m and
/// viscous coefficient c. The position advances by the half-step velocity; the dashpot sees the
/// velocity predicted half a step ahead with the last force (`World::lead`). The step's
/// amplification matrix has the eigenvalue −1 where Δt²/4 · k/m + Δt · c/m = 1:
/// Δt = 2/(γ + √(γ² + k/m)), γ = c/m, which is 2/ω (√(1+4ζ²) − 2ζ) with ω = √(k/m) and
/// ζ = c/(2√(k m)). The prediction counts the damping twice, against 2/ω (√(1+ζ²) − ζ) with the
/// half-step velocity alone (0.72 of that at ζ = 0.37, 0.57 at ζ = 1).
pub fn oscillator_limit(stiffness: f64, mass: f64, damping: f64) -> f64 {
    let gamma = damping / mass;
    2.0 / (gamma + (gamma * gamma + stiffness / mass).sqrt())
}

/// The same for a spring that advances by the velocity the pair loop sees times Δt (a pair's
/// tangential spring). A world that predicts advances it by the predicted velocity, which counts
/// its stiffness twice: (√(2+4ζ²) − 2ζ)/ω, √2/ω undamped (a world with local damping predicts
/// with an undamped law). A world that predicts nothing advances it by the half-step velocity, as
/// a position: 2/ω, as a wall contact's spring always does.
pub fn spring_limit(stiffness: f64, mass: f64, damping: f64, predicts: bool) -> f64 {
    let counted = if predicts { 2.0 * stiffness } else { stiffness };
    oscillator_limit(counted, mass, damping)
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
/// (k_t, 1/(1/m + r²/I)), whichever is faster. A wall contact's spring advances by the half-step
/// velocity (`ContactGeometry::drift_velocity`), as a position, so both modes have the
/// oscillator's limit.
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

    /// The engine's step on one degree of freedom: half kick, drift, the velocity the contact sees
    /// (predicted a half kick ahead with the last force, or the half-step one), the force, half
    /// kick. `spring`: the elongation advances by the seen velocity (a tangential spring) instead
    /// of being the position.
    fn grows(stiffness: f64, mass: f64, damping: f64, dt: f64, predicts: bool, spring: bool) -> bool {
        let h = 0.5 * dt;
        let (mut x, mut v, mut stretch) = (1.0f64, 0.0f64, 1.0f64);
        let mut f = -stiffness * x;
        for _ in 0..20_000 {
            v += h * f / mass;
            x += dt * v;
            let seen = if predicts { v + h * f / mass } else { v };
            stretch = if spring { stretch + dt * seen } else { x };
            f = -stiffness * stretch - damping * seen;
            v += h * f / mass;
        }
        // NaN counts as grown.
        stretch.is_nan() || stretch.abs() >= 100.0
    }

    #[test]
    fn limits_bound_the_engine_step_on_one_degree_of_freedom() {
        for zeta in [0.0, 0.05, 0.37, 1.0, 3.0] {
            let (k, m) = (4.0f64, 1.0f64);
            let c = 2.0 * zeta * (k * m).sqrt();
            let predicts = zeta > 0.0;
            // Stable just below the limit, unstable just above.
            let brackets = |limit: f64, predicts: bool, spring: bool| {
                let what = format!("ζ = {zeta}, predicts {predicts}, spring {spring}");
                assert!(
                    !grows(k, m, c, 0.99 * limit, predicts, spring),
                    "{what}: grew below"
                );
                assert!(
                    grows(k, m, c, 1.01 * limit, predicts, spring),
                    "{what}: held above"
                );
            };
            brackets(oscillator_limit(k, m, c), predicts, false);
            for predicts in [predicts, true] {
                brackets(spring_limit(k, m, c, predicts), predicts, true);
            }
        }
        assert!((oscillator_limit(4.0, 1.0, 0.0) - 1.0).abs() < 1e-15);
        assert!((spring_limit(4.0, 1.0, 0.0, true) - 2f64.sqrt() / 2.0).abs() < 1e-15);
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
