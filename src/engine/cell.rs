//! The deformable periodic cell. Orthorhombic for now (lengths and a diagonal velocity gradient);
//! every use goes through `branch` and `affine_velocity`, so a full 3×3 cell changes this file only.

use nalgebra::Vector3;

/// A box [0, L) per axis, periodic along the flagged axes, stretching at `strain_rate` (1/s,
/// extension positive). Particle velocities are stored as fluctuations about the affine field
/// ε̇ ∘ x: the drift maps positions affinely with the cell, so a homogeneous deformation needs no
/// particle acceleration, and the relative velocity of two particles (or of a particle and an image)
/// is u_i − u_j + ε̇ ∘ branch, whichever image the branch goes to.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub lengths: Vector3<f64>,
    pub strain_rate: Vector3<f64>,
    pub periodic: [bool; 3],
}

impl Cell {
    pub fn periodic(lengths: Vector3<f64>) -> Cell {
        Cell {
            lengths,
            strain_rate: Vector3::zeros(),
            periodic: [true; 3],
        }
    }

    pub fn volume(&self) -> f64 {
        self.lengths.x * self.lengths.y * self.lengths.z
    }

    /// Minimum-image vector from `b` to `a`, for positions wrapped into the cell (|a − b| < L per
    /// axis, so one shift suffices; `round` would be a libm call on baseline x86-64).
    #[inline(always)]
    pub fn branch(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        let mut d = a - b;
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.lengths[k];
                let half = 0.5 * l;
                if d[k] > half {
                    d[k] -= l;
                } else if d[k] < -half {
                    d[k] += l;
                }
            }
        }
        d
    }

    /// The affine part of the relative velocity across `branch`.
    #[inline(always)]
    pub fn affine_velocity(&self, branch: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|k, _| {
            if self.periodic[k] {
                self.strain_rate[k] * branch[k]
            } else {
                0.0
            }
        })
    }

    /// Stretches the cell over one step; returns the factor per axis that maps positions with it.
    pub fn stretch(&mut self, dt: f64) -> Vector3<f64> {
        let mut factor = Vector3::repeat(1.0);
        for k in 0..3 {
            if self.periodic[k] {
                factor[k] = 1.0 + self.strain_rate[k] * dt;
            }
        }
        self.lengths = self.lengths.component_mul(&factor);
        factor
    }

    /// Stretches the cell and the positions with it over one step.
    pub fn deform(&mut self, dt: f64, positions: &mut [Vector3<f64>]) {
        let factor = self.stretch(dt);
        for x in positions.iter_mut() {
            *x = x.component_mul(&factor);
        }
    }

    /// Brings a position back into [0, L) on the periodic axes. A particle crosses at most one
    /// face per step: one shift, with `floor` only for the far-off case.
    #[inline]
    pub fn wrap(&self, x: &mut Vector3<f64>) {
        for k in 0..3 {
            if self.periodic[k] {
                let l = self.lengths[k];
                if x[k] < 0.0 {
                    x[k] += l;
                } else if x[k] >= l {
                    x[k] -= l;
                }
                if !(0.0..l).contains(&x[k]) {
                    x[k] -= l * (x[k] / l).floor();
                    if x[k] >= l {
                        x[k] -= l;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn branch_takes_the_nearest_image() {
        let cell = Cell::periodic(Vector3::new(10.0, 10.0, 10.0));
        let d = cell.branch(&Vector3::new(0.5, 5.0, 9.5), &Vector3::new(9.5, 5.0, 0.5));
        assert!((d - Vector3::new(1.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn affine_deformation_keeps_fractional_positions() {
        let mut cell = Cell::periodic(Vector3::new(2.0, 2.0, 4.0));
        cell.strain_rate = Vector3::new(0.1, 0.0, -0.2);
        let mut x = vec![Vector3::new(1.0, 1.0, 1.0)];
        cell.deform(0.01, &mut x);
        assert!((x[0].x / cell.lengths.x - 0.5).abs() < 1e-15);
        assert!((x[0].z / cell.lengths.z - 0.25).abs() < 1e-15);
    }
}
