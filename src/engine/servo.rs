//! A stress servo for a deformable periodic cell: the strain rates that bring the cell's normal
//! stresses to their targets, from the cell's affine tangent stiffness.

use nalgebra::{Matrix3, Vector3};

/// The stress servo: a Newton step on the cell's strain. With C the cell's affine tangent
/// stiffness (the contacts' springs and the stress the strain carries along), the strain
/// increments Δε of the controlled axes solve C_cc Δε_c = g_p e_c + g_i Σ e_c − C_cf Δε_f, where e is
/// the stress error (σ − target, compression positive) and Δε_f the prescribed increments of the
/// other axes (the axial loading, a fixed plane-strain axis). The lattice's stress follows the cell
/// within the step, so the feed-forward term removes the lag of a steady loading and g_p (0.9 by default)
/// removes most of what error is left each step; the integral (0.3 by default) takes out what the tangent
/// misses. C takes the sticking spring even for sliding contacts (not for frictionless ones, which
/// never hold one), an upper bound of the true
/// tangent, so the step never overshoots; the price is a transient error when the contacts start
/// to slide, proportional to the strain increment per step. Dashpots add a stress D ε̇ that follows
/// the rate within the step: with the cell's affine damping D (`damping`) the step solves
/// (C + D/Δt) Δε = g_p e + g_i Σ e + D Δε_last/Δt, whose last term is the dashpots' stress of the
/// last step. Left out, a servo of gain 0.9 goes unstable once D/Δt exceeds 0.6 C (a lattice of
/// restitution 0.9 at a fifth of the Rayleigh step lost its cell in consolidation). A sliding
/// contact's spring takes up its dashpot's force, so that force is not released: across the slip
/// its dashpot enters C as a spring γt/Δt, along it D keeps γt (released if the slip reverses).
/// With every dashpot counted as released, the servo read a stress that stayed as one that went
/// and the lateral stresses of a damped true-triaxial lattice ran away once all its contacts slid.
#[derive(Clone, Debug)]
pub struct StressServo {
    /// Fraction of the stress error removed per step, g_p.
    pub proportional: f64,
    /// Gain on the summed error, g_i.
    pub integral_gain: f64,
    integral: Vector3<f64>,
    /// The cell's affine damping (Pa s), what the caller last set: zero without dashpots.
    pub damping: Matrix3<f64>,
    /// The strain increment of the last step.
    last: Vector3<f64>,
}

impl Default for StressServo {
    fn default() -> Self {
        StressServo {
            proportional: 0.9,
            integral_gain: 0.3,
            integral: Vector3::zeros(),
            damping: Matrix3::zeros(),
            last: Vector3::zeros(),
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
        let viscous = self.damping != Matrix3::zeros();
        let held = self.damping * self.last / dt;
        for i in 0..3 {
            match target[i] {
                Some(t) => {
                    let e = sigma[(i, i)] - t;
                    self.integral[i] += self.integral_gain * e;
                    for j in 0..3 {
                        a[(i, j)] = stiffness[(i, j)];
                        if viscous {
                            a[(i, j)] += self.damping[(i, j)] / dt;
                        }
                    }
                    rhs[i] = self.proportional * e + self.integral[i];
                    if viscous {
                        rhs[i] += held[i];
                    }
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
            Some(step) if step.iter().all(|v| v.is_finite()) => {
                self.last = step;
                step / dt
            }
            _ => {
                self.last = fixed * dt;
                fixed
            }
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

    /// A cell with dashpots: the elastic stress falls by C Δε, and the stress read is that plus
    /// the dashpots' −D Δε/Δt of the step's rate. Returns the largest |σ/target − 1| over the
    /// last 20 steps.
    fn drive_viscous(told: bool, d_over_c_dt: f64) -> f64 {
        let (dt, target) = (1e-3, 1e5);
        let c = coupled();
        let d = c * (d_over_c_dt * dt);
        let mut servo = StressServo::default();
        if told {
            servo.damping = d;
        }
        let mut elastic = Vector3::new(0.5e5, 2e5, 1e5);
        let mut sigma = elastic;
        let mut worst = 0.0f64;
        for step in 0..200 {
            let rates = servo.rates(
                &Matrix3::from_diagonal(&sigma),
                &c,
                [Some(target); 3],
                Vector3::zeros(),
                false,
                dt,
            );
            elastic -= c * (rates * dt);
            sigma = elastic - d * rates;
            if step >= 180 {
                worst = worst.max(sigma.iter().map(|s| (s / target - 1.0).abs()).fold(0.0, f64::max));
            }
        }
        worst
    }

    /// Dashpots of D/Δt = 2 C: a servo told of them settles as without, one that is not diverges.
    #[test]
    fn a_servo_told_of_the_dashpots_settles() {
        assert!(drive_viscous(true, 2.0) < 1e-9, "{}", drive_viscous(true, 2.0));
        assert!(drive_viscous(false, 2.0) > 1.0, "{}", drive_viscous(false, 2.0));
        assert!(drive_viscous(false, 0.3) < 1e-9, "{}", drive_viscous(false, 0.3));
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
