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

/// A cell periodic on every axis as the per-particle passes read it: by value, with the half
/// lengths computed once. The same operations as `Cell::wrap` and `Cell::branch`, so the same
/// bits; the far-off case is out of line.
#[derive(Clone, Copy, Debug)]
pub struct Images {
    length: [f64; 3],
    half: [f64; 3],
}

impl Images {
    /// `None` unless every axis of `cell` is periodic.
    pub fn of(cell: &Cell) -> Option<Images> {
        cell.periodic.iter().all(|&p| p).then(|| Images {
            length: cell.lengths.into(),
            half: std::array::from_fn(|k| 0.5 * cell.lengths[k]),
        })
    }

    /// `Cell::wrap`.
    #[inline(always)]
    pub fn wrap(&self, x: &mut Vector3<f64>) {
        for k in 0..3 {
            let (v, l) = (x[k], self.length[k]);
            let y = if v < 0.0 {
                v + l
            } else if v >= l {
                v - l
            } else {
                v
            };
            x[k] = Images::settle(y, l);
        }
    }

    /// A coordinate after the wrap's one shift, brought into [0, l) if it is still outside.
    #[inline(always)]
    pub(super) fn settle(y: f64, l: f64) -> f64 {
        if (0.0..l).contains(&y) {
            y
        } else {
            far_off(y, l)
        }
    }

    /// The lengths and half lengths.
    pub(super) fn lengths(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.length.into(), self.half.into())
    }

    /// The drift's map of a position: stretched by `factor`, then wrapped.
    #[inline(always)]
    pub fn wrapping(self, factor: Vector3<f64>) -> impl Fn(&mut Vector3<f64>) {
        move |position| {
            *position = position.component_mul(&factor);
            self.wrap(position);
        }
    }

    /// `NeighborList::moved` in this cell: the squared non-affine displacement from `x0` at the
    /// build, `scale` mapping the build's cell into today's.
    #[inline(always)]
    pub fn moved(self, scale: Vector3<f64>) -> impl Fn(&Vector3<f64>, &Vector3<f64>) -> f64 {
        move |x, x0| self.branch(x, &x0.component_mul(&scale)).norm_squared()
    }

    /// `Cell::branch`.
    #[inline(always)]
    pub fn branch(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        let mut d = a - b;
        for k in 0..3 {
            let (v, l, half) = (d[k], self.length[k], self.half[k]);
            d[k] = if v > half {
                v - l
            } else if v < -half {
                v + l
            } else {
                v
            };
        }
        d
    }
}

/// The rest of `Cell::wrap` for a coordinate still outside [0, l) after one shift.
#[cold]
#[inline(never)]
fn far_off(mut x: f64, l: f64) -> f64 {
    x -= l * (x / l).floor();
    if x >= l {
        x -= l;
    }
    x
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
    fn images_wrap_and_branch_as_the_cell_does_to_the_bit() {
        let lengths = Vector3::new(2.5e-3, 1.0, 7.0);
        let cell = Cell::periodic(lengths);
        let images = Images::of(&cell).expect("periodic on every axis");
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = |lo: f64, hi: f64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        let bits = |v: &Vector3<f64>| v.map(f64::to_bits);
        // Inside, one cell out on either side, far off, and the faces and zeros themselves.
        let mut points: Vec<Vector3<f64>> = (0..3000)
            .map(|k| {
                let reach = [1.0, 2.0, 40.0][k % 3];
                Vector3::from_fn(|a, _| uniform(-reach, 1.0 + reach) * lengths[a])
            })
            .collect();
        points.push(Vector3::zeros());
        points.push(Vector3::new(-0.0, -0.0, -0.0));
        points.push(lengths);
        points.push(-lengths);
        points.push(Vector3::new(f64::NAN, 0.5, -1e-300));
        for x in &points {
            let (mut a, mut b) = (*x, *x);
            cell.wrap(&mut a);
            images.wrap(&mut b);
            assert_eq!(bits(&a), bits(&b), "wrap of {x:?}");
            let y = Vector3::from_fn(|k, _| uniform(0.0, lengths[k]));
            assert_eq!(
                bits(&cell.branch(&a, &y)),
                bits(&images.branch(&a, &y)),
                "branch of {a:?}"
            );
        }
        let mut open = cell.clone();
        open.periodic[1] = false;
        assert!(
            Images::of(&open).is_none(),
            "a cell open on an axis has no images"
        );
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
