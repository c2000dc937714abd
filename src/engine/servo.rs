//! A stress servo for a deformable periodic cell: the strain rates that bring the cell's normal
//! stresses to their targets, from the cell's affine tangent stiffness.

use nalgebra::{Matrix3, Vector3};

/// The stress servo: a Newton step on the cell's strain. With C the cell's affine tangent
/// stiffness (from the contacts, sliding ones without their tangential spring), the strain
/// increments Δε of the controlled axes solve C_cc Δε_c = g_p e_c + g_i Σ e_c − C_cf Δε_f, where e is
/// the stress error (σ − target, compression positive) and Δε_f the prescribed increments of the
/// other axes (the axial loading, a fixed plane-strain axis). The lattice's stress follows the cell
/// within the step, so the feed-forward term removes the lag of a steady loading and g_p (0.9 by default)
/// removes most of what error is left each step; the integral (0.3 by default) takes out what the tangent
/// misses. C is the sticking stiffness even for sliding contacts, an upper bound of the true
/// tangent, so the step never overshoots; the price is a transient error when the contacts start
/// to slide, proportional to the strain increment per step.
#[derive(Clone, Debug)]
pub struct StressServo {
    /// Fraction of the stress error removed per step, g_p.
    pub proportional: f64,
    /// Gain on the summed error, g_i.
    pub integral_gain: f64,
    integral: Vector3<f64>,
}

impl Default for StressServo {
    fn default() -> Self {
        StressServo {
            proportional: 0.9,
            integral_gain: 0.3,
            integral: Vector3::zeros(),
        }
    }
}

impl StressServo {
    /// Strain rates of the three axes: `target[k]` Some for a stress-controlled axis, None for an
    /// axis whose rate `fixed[k]` is prescribed.
    /// With `tie_xy` the two lateral axes move together (axisymmetric loading: by the lattice's
    /// symmetry one rate serves both, and the antisymmetric mode, which sliding contacts make
    /// ill-conditioned, is never excited).
    pub fn rates(
        &mut self,
        sigma: &Matrix3<f64>,
        stiffness: &Matrix3<f64>,
        target: [Option<f64>; 3],
        fixed: Vector3<f64>,
        tie_xy: bool,
        dt: f64,
    ) -> Vector3<f64> {
        let mut a = Matrix3::<f64>::zeros();
        let mut rhs = Vector3::zeros();
        for i in 0..3 {
            match target[i] {
                Some(t) => {
                    let e = sigma[(i, i)] - t;
                    self.integral[i] += self.integral_gain * e;
                    for j in 0..3 {
                        a[(i, j)] = stiffness[(i, j)];
                    }
                    rhs[i] = self.proportional * e + self.integral[i];
                }
                None => {
                    a[(i, i)] = 1.0;
                    rhs[i] = fixed[i] * dt;
                }
            }
        }
        if tie_xy {
            for j in 0..3 {
                a[(0, j)] = 0.5 * (a[(0, j)] + a[(1, j)]);
                a[(1, j)] = 0.0;
            }
            a[(0, 0)] += a[(0, 1)];
            a[(0, 1)] = 0.0;
            a[(1, 0)] = -1.0;
            a[(1, 1)] = 1.0;
            rhs[0] = 0.5 * (rhs[0] + rhs[1]);
            rhs[1] = 0.0;
        }
        match a.lu().solve(&rhs) {
            Some(step) if step.iter().all(|v| v.is_finite()) => step / dt,
            _ => fixed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear elastic cell: compression positive, extension positive, so σ falls by C Δε.
    fn drive(
        servo: &mut StressServo,
        c: &Matrix3<f64>,
        sigma: &mut Vector3<f64>,
        target: [Option<f64>; 3],
        fixed: Vector3<f64>,
        tie_xy: bool,
        steps: usize,
    ) -> Vector3<f64> {
        let dt = 1e-3;
        let mut last = Vector3::zeros();
        for _ in 0..steps {
            let s = Matrix3::from_diagonal(sigma);
            last = servo.rates(&s, c, target, fixed, tie_xy, dt);
            *sigma -= c * (last * dt);
        }
        last
    }

    fn coupled() -> Matrix3<f64> {
        Matrix3::new(3e9, 1e9, 1e9, 1e9, 3e9, 1e9, 1e9, 1e9, 3e9)
    }

    #[test]
    fn stresses_settle_on_their_targets() {
        let mut servo = StressServo::default();
        let mut sigma = Vector3::new(0.5e5, 2e5, 1e5);
        drive(
            &mut servo,
            &coupled(),
            &mut sigma,
            [Some(1e5); 3],
            Vector3::zeros(),
            false,
            60,
        );
        for i in 0..3 {
            assert!((sigma[i] / 1e5 - 1.0).abs() < 1e-9, "{sigma:?}");
        }
    }

    #[test]
    fn a_steady_axial_loading_leaves_no_lateral_lag() {
        // Shortening z (a negative rate) raises every stress through C; the servo holds x and y.
        let mut servo = StressServo::default();
        let mut sigma = Vector3::new(1e5, 1e5, 1e5);
        let fixed = Vector3::new(0.0, 0.0, -1e-2);
        let rates = drive(
            &mut servo,
            &coupled(),
            &mut sigma,
            [Some(1e5), Some(1e5), None],
            fixed,
            true,
            50,
        );
        assert!(
            (sigma.x / 1e5 - 1.0).abs() < 1e-12 && (sigma.y / 1e5 - 1.0).abs() < 1e-12,
            "{sigma:?}"
        );
        assert!(sigma.z > 1e5, "the axis loads: {sigma:?}");
        assert_eq!(rates.x, rates.y, "tied axes move together");
        assert_eq!(rates.z, fixed.z, "the prescribed axis keeps its rate");
    }

    #[test]
    fn a_singular_stiffness_keeps_the_prescribed_rates() {
        let mut servo = StressServo::default();
        let sigma = Matrix3::from_diagonal(&Vector3::new(2e5, 1e5, 1e5));
        let fixed = Vector3::new(0.0, 0.0, -1e-2);
        let rates = servo.rates(
            &sigma,
            &Matrix3::zeros(),
            [Some(1e5), None, None],
            fixed,
            false,
            1e-3,
        );
        assert_eq!(rates, fixed);
    }
}
