//! Hertz contact of elastic spheres and the time scales built on it.

/// Effective modulus E* of two bodies: 1/E* = (1-ν1²)/E1 + (1-ν2²)/E2.
pub fn effective_modulus(e1: f64, nu1: f64, e2: f64, nu2: f64) -> f64 {
    1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)
}

/// Mindlin's effective shear modulus G*: 1/G* = 2(2-ν1)(1+ν1)/E1 + 2(2-ν2)(1+ν2)/E2.
pub fn effective_shear_modulus(e1: f64, nu1: f64, e2: f64, nu2: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / e1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / e2)
}

/// Overlap at which the Hertz force 4/3 E* √R* δ^(3/2) equals `force`.
pub fn static_overlap(force: f64, e_star: f64, r_star: f64) -> f64 {
    (force / (4.0 / 3.0 * e_star * r_star.sqrt())).powf(2.0 / 3.0)
}

/// Duration of an undamped Hertz impact at approach speed `speed`:
/// t_c = 2.868 (m*² / (R* E*² v))^(1/5) (Johnson, Contact Mechanics, §11.4).
pub fn contact_time(m_star: f64, r_star: f64, e_star: f64, speed: f64) -> f64 {
    // 2.868 = 2 (15/16)^(2/5) ∫0^1 dx / √(1 - x^(5/2)).
    2.868 * (m_star * m_star / (r_star * e_star * e_star * speed)).powf(0.2)
}

/// Maximum overlap of that impact: δ_max = (15 m* v² / (16 E* √R*))^(2/5).
pub fn impact_max_overlap(m_star: f64, r_star: f64, e_star: f64, speed: f64) -> f64 {
    (15.0 * m_star * speed * speed / (16.0 * e_star * r_star.sqrt())).powf(0.4)
}

/// Rayleigh time step Δt_R = π R √(ρ/G) / (0.1631 ν + 0.8766).
pub fn rayleigh_timestep(radius: f64, density: f64, shear_modulus: f64, poisson_ratio: f64) -> f64 {
    std::f64::consts::PI * radius * (density / shear_modulus).sqrt() / (0.1631 * poisson_ratio + 0.8766)
}

/// Damping ratio-like factor β = ln e / √(ln² e + π²) of the Hertz–Mindlin viscous terms (β ≤ 0).
pub fn restitution_beta(restitution: f64) -> f64 {
    let ln_e = restitution.ln();
    ln_e / (ln_e * ln_e + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn static_overlap_inverts_hertz() {
        let (e, r) = (3.125e10, 5e-4);
        let d = static_overlap(1e-5, e, r);
        assert_relative_eq!(4.0 / 3.0 * e * r.sqrt() * d.powf(1.5), 1e-5, max_relative = 1e-13);
    }

    #[test]
    fn contact_time_constant_matches_the_integral() {
        // t_c = 2 δmax/v ∫0^1 dx/√(1-x^(5/2)) = 2.9432 δmax/v, the closed form's other face.
        let (m, r, e, v) = (1.3e-6, 5e-4, 3e10, 0.1);
        let tc = contact_time(m, r, e, v);
        let dmax = impact_max_overlap(m, r, e, v);
        assert_relative_eq!(tc, 2.9432 * dmax / v, max_relative = 2e-4);
    }

    #[test]
    fn table1_rayleigh_step_and_beta() {
        // G = E / (2(1+ν)) = 2.5e10 Pa for Table 1.
        assert_relative_eq!(
            rayleigh_timestep(5e-4, 2650.0, 2.5e10, 0.2),
            5.6249e-7,
            max_relative = 1e-4
        );
        assert_relative_eq!(restitution_beta(0.051), -0.68775, max_relative = 1e-4);
        assert_eq!(restitution_beta(1.0), 0.0);
    }
}
