//! The two per-particle passes of particles whose rotation is blocked, over a run of particles:
//! the first in a cell periodic on every axis (the FCC's: `drift_blocked` with `Images::wrapping`
//! and `Images::moved`), the second (local damping and the half kick; scalar for disks, whose
//! plane constraint it also applies). With AVX2 each
//! particle's three components go through one four-lane vector. The operations are those of the
//! scalar passes, component by component and in their order (a multiply and an add stay two
//! operations), so the bits are the same; the branches of the wrap, of the nearest image and of
//! the damping's sign become selects. The scalar first pass spent about 40 cycles a particle.

use nalgebra::Vector3;

use super::cell::Images;
use super::integrate::{damp_and_plane, drift_blocked};
use super::neighbors::NeighborList;
use super::particles::PointState;
use super::schedule::add_cross;

/// What is fixed over one pass.
#[derive(Clone, Copy)]
pub(super) struct Drift {
    pub h: f64,
    pub lead: f64,
    pub dt: f64,
    pub gravity: Vector3<f64>,
    /// The cell's stretch over the step, and the map of the list's build positions into today's
    /// cell.
    pub factor: Vector3<f64>,
    pub scale: Vector3<f64>,
    pub images: Images,
    /// Whether a list's build positions are there to measure the drift from.
    pub checked: bool,
}

/// The arrays of a run of particles, all of one length.
pub(super) struct DriftRun<'a> {
    pub x: &'a mut [Vector3<f64>],
    pub v: &'a mut [Vector3<f64>],
    pub s: &'a mut [PointState],
    pub f: &'a mut [Vector3<f64>],
    pub im: &'a [f64],
    pub x0: &'a [Vector3<f64>],
}

impl Drift {
    /// One particle as the scalar pass does it; returns its squared drift from `x0` (zero when
    /// unchecked).
    #[inline(always)]
    fn one(&self, run: &mut DriftRun, i: usize) -> f64 {
        let (x, v, s, f, im, x0) = (
            &mut run.x[i],
            &mut run.v[i],
            &mut run.s[i],
            &mut run.f[i],
            run.im[i],
            &run.x0[i],
        );
        let position = drift_blocked(
            x,
            v,
            s,
            f,
            im,
            self.h,
            self.lead,
            self.dt,
            self.gravity,
            self.images.wrapping(self.factor),
        );
        if self.checked {
            self.images.moved(self.scale)(&position, x0)
        } else {
            0.0
        }
    }

    /// The pass over `run`; returns the largest squared drift (zero when unchecked).
    pub(super) fn run(&self, run: DriftRun) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been found to have AVX2.
            return unsafe { self.run_avx2(run) };
        }
        self.run_scalar(run, 0)
    }

    /// The scalar pass over `run` from particle `from`, folding its maximum as `each_particle`
    /// does.
    fn run_scalar(&self, mut run: DriftRun, from: usize) -> f64 {
        let mut most = 0.0f64;
        for i in from..run.x.len() {
            let value = self.one(&mut run, i);
            most = if value > most { value } else { most };
        }
        most
    }

    /// Every particle but the last through four-lane vectors (their loads take 32 bytes, one
    /// component past the particle, which the last one does not have), the last one scalar.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, run: DriftRun) -> f64 {
        use std::arch::x86_64::*;
        let n = run.x.len();
        assert!(
            run.v.len() == n
                && run.s.len() == n
                && run.f.len() == n
                && run.im.len() == n
                && run.x0.len() == n,
            "a drift run's arrays have one length"
        );
        if n == 0 {
            return 0.0;
        }
        let (length, half) = self.images.lengths();
        let (l, half) = (four(length), four(half));
        let minus_half = _mm256_sub_pd(_mm256_setzero_pd(), half);
        let (factor, scale, gravity) = (four(self.factor), four(self.scale), four(self.gravity));
        let (h, lead, dt) = (self.h, _mm256_set1_pd(self.lead), _mm256_set1_pd(self.dt));
        let zero = _mm256_setzero_pd();
        let x = run.x.as_mut_ptr().cast::<f64>();
        let v = run.v.as_mut_ptr().cast::<f64>();
        let s = run.s.as_mut_ptr().cast::<f64>();
        let f = run.f.as_mut_ptr().cast::<f64>();
        let x0 = run.x0.as_ptr().cast::<f64>();
        let mut most = 0.0f64;
        for i in 0..n - 1 {
            // SAFETY: i + 1 < n, so the 32 bytes from component 0 of particle i lie in each array
            // of three components, and a record is eight.
            unsafe {
                let (xi, vi, fi, si) = (x.add(3 * i), v.add(3 * i), f.add(3 * i), s.add(8 * i));
                let im = *run.im.get_unchecked(i);
                let force = _mm256_loadu_pd(fi);
                // velocity = v + f (h im); position = (x + velocity dt) ∘ factor.
                let velocity =
                    _mm256_add_pd(_mm256_loadu_pd(vi), _mm256_mul_pd(force, _mm256_set1_pd(h * im)));
                let drifted = _mm256_add_pd(_mm256_loadu_pd(xi), _mm256_mul_pd(velocity, dt));
                let stretched = _mm256_mul_pd(drifted, factor);
                // `Images::wrap`: one shift, the far-off case out of line.
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(stretched, zero);
                let above = _mm256_cmp_pd::<_CMP_GE_OQ>(stretched, l);
                let shifted = _mm256_blendv_pd(stretched, _mm256_add_pd(stretched, l), below);
                let mut position = _mm256_blendv_pd(shifted, _mm256_sub_pd(stretched, l), above);
                let inside = _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(position, zero),
                    _mm256_cmp_pd::<_CMP_LT_OQ>(position, l),
                );
                if _mm256_movemask_pd(inside) & 7 != 7 {
                    position = far_off_lanes(position, length);
                }
                store3(vi, velocity);
                store3(xi, position);
                // The record: the position beside the radius, the velocity seen at contact beside
                // the mass, each stored whole with the field it keeps.
                let record_low = _mm256_loadu_pd(si);
                let record_high = _mm256_loadu_pd(si.add(4));
                _mm256_storeu_pd(si, _mm256_blend_pd::<0b1000>(position, record_low));
                let seen = _mm256_add_pd(
                    velocity,
                    _mm256_mul_pd(force, _mm256_mul_pd(lead, _mm256_set1_pd(im))),
                );
                _mm256_storeu_pd(si.add(4), _mm256_blend_pd::<0b1000>(seen, record_high));
                let mass = _mm256_permute4x64_pd::<0b11_11_11_11>(record_high);
                store3(fi, _mm256_mul_pd(gravity, mass));
                if self.checked {
                    // `Images::moved`: the nearest image of the drift from the build position.
                    let d = _mm256_sub_pd(position, _mm256_mul_pd(_mm256_loadu_pd(x0.add(3 * i)), scale));
                    let over = _mm256_cmp_pd::<_CMP_GT_OQ>(d, half);
                    let under = _mm256_andnot_pd(over, _mm256_cmp_pd::<_CMP_LT_OQ>(d, minus_half));
                    let d = _mm256_blendv_pd(d, _mm256_sub_pd(d, l), over);
                    let d = _mm256_blendv_pd(d, _mm256_add_pd(d, l), under);
                    // (x² + y²) + z², as `norm_squared` sums them.
                    let sq = _mm256_mul_pd(d, d);
                    let low = _mm256_castpd256_pd128(sq);
                    let xy = _mm_add_sd(low, _mm_unpackhi_pd(low, low));
                    let value = _mm_cvtsd_f64(_mm_add_sd(xy, _mm256_extractf128_pd::<1>(sq)));
                    most = if value > most { value } else { most };
                }
            }
        }
        let last = self.run_scalar(run, n - 1);
        if last > most {
            last
        } else {
            most
        }
    }
}

/// What is fixed over the second pass of blocked particles.
#[derive(Clone, Copy)]
pub(super) struct Kick {
    pub h: f64,
    /// The local damping coefficient.
    pub alpha: f64,
    /// Disks: the plane constraint of `damp_and_plane`, which only the scalar pass applies.
    pub planar: bool,
}

/// The arrays of the second pass over a run of particles, all of one length.
pub(super) struct KickRun<'a> {
    pub v: &'a mut [Vector3<f64>],
    pub f: &'a mut [Vector3<f64>],
    pub s: &'a [PointState],
    pub im: &'a [f64],
}

/// The cross-block pair forces the particles add from their slots: `add_cross` with rotations
/// blocked.
#[derive(Clone, Copy)]
pub(super) struct Cross<'a> {
    pub list: &'a NeighborList,
    pub forces: &'a [Vector3<f64>],
}

impl Kick {
    /// The pass over `run`, whose first particle is particle `base`: `cross` adds each particle's
    /// cross-block pair forces (none when the pair loop added them itself), then
    /// `damp_and_plane` and the half kick.
    pub(super) fn run(&self, base: usize, run: KickRun, cross: Option<Cross>) {
        #[cfg(target_arch = "x86_64")]
        if !self.planar && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has just been found to have AVX2.
            return unsafe { self.run_avx2(base, run, cross) };
        }
        self.run_scalar(base, run, cross, 0)
    }

    /// The scalar pass over `run` from particle `from` of it.
    fn run_scalar(&self, base: usize, run: KickRun, cross: Option<Cross>, from: usize) {
        let n = run.v.len();
        let (v, f, s, im) = (&mut run.v[..n], &mut run.f[..n], &run.s[..n], &run.im[..n]);
        for i in from..n {
            let mut fa = f[i];
            if let Some(cross) = cross {
                add_cross(
                    base + i,
                    cross.list,
                    cross.forces,
                    &[],
                    true,
                    &mut fa,
                    &mut Vector3::zeros(),
                );
            }
            let mut ta = Vector3::zeros();
            damp_and_plane(self.alpha, self.planar, &s[i].velocity, &mut fa, &mut ta);
            f[i] = fa;
            v[i] += fa * (self.h * im[i]);
        }
    }

    /// Every particle but the last through four-lane vectors (as `Drift::run_avx2`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, base: usize, run: KickRun, cross: Option<Cross>) {
        use std::arch::x86_64::*;
        let n = run.v.len();
        assert!(
            run.f.len() == n && run.s.len() == n && run.im.len() == n,
            "a kick run's arrays have one length"
        );
        if n == 0 {
            return;
        }
        let (zero, one, alpha) = (
            _mm256_setzero_pd(),
            _mm256_set1_pd(1.0),
            _mm256_set1_pd(self.alpha),
        );
        let magnitude = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
        let v = run.v.as_mut_ptr().cast::<f64>();
        let f = run.f.as_mut_ptr().cast::<f64>();
        let s = run.s.as_ptr().cast::<f64>();
        for i in 0..n - 1 {
            // SAFETY: as in `Drift::run_avx2`.
            unsafe {
                let (vi, fi) = (v.add(3 * i), f.add(3 * i));
                let mut force = _mm256_loadu_pd(fi);
                if let Some(cross) = cross {
                    // Three lanes loaded from each slot: the last slot has no fourth.
                    let three = _mm256_setr_epi64x(-1, -1, -1, 0);
                    let mine = cross.list.cross_slots(base + i);
                    assert!(mine.end <= cross.forces.len());
                    if let Some(&at) = cross.list.offsets.get(base + i + AHEAD) {
                        let line = cross.forces.as_ptr().wrapping_add(at as usize).cast::<i8>();
                        _mm_prefetch::<_MM_HINT_T0>(line);
                        _mm_prefetch::<_MM_HINT_T0>(line.wrapping_add(64));
                    }
                    for k in mine {
                        let slot = _mm256_maskload_pd(cross.forces.as_ptr().add(k).cast::<f64>(), three);
                        force = _mm256_add_pd(force, slot);
                    }
                }
                if self.alpha > 0.0 {
                    _mm_prefetch::<_MM_HINT_T0>(s.wrapping_add(8 * (i + AHEAD) + 4).cast::<i8>());
                    // f − α |f| sign(v), sign(v) = [v > 0] − [v < 0].
                    let seen = _mm256_loadu_pd(s.add(8 * i + 4));
                    let sign = _mm256_sub_pd(
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(seen, zero), one),
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(seen, zero), one),
                    );
                    let damping = _mm256_mul_pd(_mm256_mul_pd(alpha, _mm256_and_pd(force, magnitude)), sign);
                    force = _mm256_sub_pd(force, damping);
                }
                store3(fi, force);
                let im = *run.im.get_unchecked(i);
                store3(
                    vi,
                    _mm256_add_pd(
                        _mm256_loadu_pd(vi),
                        _mm256_mul_pd(force, _mm256_set1_pd(self.h * im)),
                    ),
                );
            }
        }
        self.run_scalar(base, run, cross, n - 1);
    }
}

/// How many particles ahead the kick asks for the lines it will read that the hardware's
/// prefetch left out of cache on a large sample on two threads (the cross-block slots, the
/// velocities at the force time): written by the pair loop and the first pass, often on the
/// other core.
#[cfg(target_arch = "x86_64")]
const AHEAD: usize = 32;

/// Lanes (x, y, z, 0).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn four(a: Vector3<f64>) -> std::arch::x86_64::__m256d {
    std::arch::x86_64::_mm256_setr_pd(a.x, a.y, a.z, 0.0)
}

/// Stores lanes 0–2 of `a` at `p` (the fourth lane would be the next particle's).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn store3(p: *mut f64, a: std::arch::x86_64::__m256d) {
    use std::arch::x86_64::*;
    // SAFETY: the caller's `p` has three components to write.
    unsafe {
        _mm_storeu_pd(p, _mm256_castpd256_pd128(a));
        _mm_store_sd(p.add(2), _mm256_extractf128_pd::<1>(a));
    }
}

/// The far-off case of `Images::wrap` for the lanes a shift left outside the cell.
#[cfg(target_arch = "x86_64")]
#[cold]
#[inline(never)]
#[target_feature(enable = "avx2")]
fn far_off_lanes(position: std::arch::x86_64::__m256d, length: Vector3<f64>) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let mut lanes = [0.0f64; 4];
    // SAFETY: four lanes to four f64.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), position) };
    for k in 0..3 {
        lanes[k] = Images::settle(lanes[k], length[k]);
    }
    // SAFETY: as above.
    unsafe { _mm256_loadu_pd(lanes.as_ptr()) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Cell;

    /// Uniform numbers in [lo, hi) from a xorshift generator.
    fn uniform_from(mut seed: u64) -> impl FnMut(f64, f64) -> f64 {
        move |lo, hi| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

    /// Velocities, forces and inverse masses of `n` particles.
    fn motion(
        uniform: &mut impl FnMut(f64, f64) -> f64,
        n: usize,
    ) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<f64>) {
        let mut vectors = |scale: f64| -> Vec<Vector3<f64>> {
            (0..n)
                .map(|_| Vector3::from_fn(|_, _| uniform(-scale, scale)))
                .collect()
        };
        let (v, f) = (vectors(2.0), vectors(1e-3));
        (v, f, (0..n).map(|_| uniform(1e4, 1e6)).collect())
    }

    type Arrays = (
        Vec<Vector3<f64>>,
        Vec<Vector3<f64>>,
        Vec<PointState>,
        Vec<Vector3<f64>>,
    );

    /// Particles near the faces, across them, far off and inside, with a list reference or not:
    /// the vector pass leaves every array as the scalar pass does, to the bit.
    #[test]
    fn the_vector_pass_gives_the_scalar_bits() {
        let lengths = Vector3::new(3.0e-3, 2.5e-3, 4.0e-3);
        let images = Images::of(&Cell::periodic(lengths)).expect("periodic");
        let mut uniform = uniform_from(0x2545_f491_4f6c_dd1du64);
        let n = 517;
        let x: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                // Inside, just inside a face, and (every 50th) far outside.
                let reach = if i % 50 == 7 {
                    30.0
                } else if i % 3 == 0 {
                    1e-3
                } else {
                    0.0
                };
                Vector3::from_fn(|k, _| uniform(-reach, 1.0 + reach) * lengths[k])
            })
            .collect();
        let (v, f, im) = motion(&mut uniform, n);
        let x0: Vec<Vector3<f64>> = (0..n)
            .map(|_| Vector3::from_fn(|k, _| uniform(0.0, 1.0) * lengths[k]))
            .collect();
        let s: Vec<PointState> = (0..n)
            .map(|i| PointState {
                position: x[i],
                radius: 1.0e-4 + i as f64,
                velocity: v[i],
                mass: 1.0 / im[i],
            })
            .collect();
        for checked in [true, false] {
            let drift = Drift {
                h: 5e-7,
                lead: 5e-7,
                dt: 1e-6,
                gravity: Vector3::new(0.0, -9.81, 0.5),
                factor: Vector3::new(1.0 + 1e-7, 1.0, 1.0 - 3e-7),
                scale: Vector3::new(1.0 - 2e-6, 1.0, 1.0 + 5e-6),
                images,
                checked,
            };
            let mut a = (x.clone(), v.clone(), s.clone(), f.clone());
            let mut b = a.clone();
            fn run<'a>(t: &'a mut Arrays, im: &'a [f64], x0: &'a [Vector3<f64>]) -> DriftRun<'a> {
                DriftRun {
                    x: &mut t.0[..],
                    v: &mut t.1[..],
                    s: &mut t.2[..],
                    f: &mut t.3[..],
                    im,
                    x0,
                }
            }
            let most_vector = drift.run(run(&mut a, &im, &x0));
            let most_scalar = drift.run_scalar(run(&mut b, &im, &x0), 0);
            assert_eq!(most_vector.to_bits(), most_scalar.to_bits(), "largest drift");
            assert!(!checked || most_scalar > 0.0);
            let bits = |w: &Vector3<f64>| w.map(f64::to_bits);
            for i in 0..n {
                assert_eq!(bits(&a.0[i]), bits(&b.0[i]), "position {i}");
                assert!(
                    (0..3).all(|k| (0.0..lengths[k]).contains(&a.0[i][k])),
                    "wrapped {i}"
                );
                assert_eq!(bits(&a.1[i]), bits(&b.1[i]), "velocity {i}");
                assert_eq!(bits(&a.3[i]), bits(&b.3[i]), "force {i}");
                let (p, q) = (&a.2[i], &b.2[i]);
                assert_eq!(bits(&p.position), bits(&q.position), "record position {i}");
                assert_eq!(bits(&p.velocity), bits(&q.velocity), "record velocity {i}");
                assert_eq!(p.radius.to_bits(), q.radius.to_bits(), "record radius {i}");
                assert_eq!(p.mass.to_bits(), q.mass.to_bits(), "record mass {i}");
            }
        }
    }

    /// Damped and undamped, with cross-block forces to add or none, velocities of either sign
    /// and zero: the vector kick leaves forces and velocities as the scalar one does.
    #[test]
    fn the_vector_kick_gives_the_scalar_bits() {
        let mut uniform = uniform_from(0x9e37_79b9_7f4a_7c15u64);
        let n = 301;
        let (v, f, im) = motion(&mut uniform, n);
        let s: Vec<PointState> = (0..n)
            .map(|i| PointState {
                position: Vector3::zeros(),
                radius: 1.0,
                // Zero components every fifth particle: the damping's sign is then zero.
                velocity: if i % 5 == 0 {
                    Vector3::new(0.0, -0.0, 1.0)
                } else {
                    Vector3::from_fn(|_, _| uniform(-1.0, 1.0))
                },
                mass: 1.0,
            })
            .collect();
        // Slots for the particles of a run that starts at particle 40: up to three each, the
        // last slot read by the vector loop (which stops one particle short of the run's end), so
        // that its loads, which have no fourth lane to read, are tried.
        let base = 40;
        let (mut offsets, mut count) = (vec![0u32], 0);
        for i in 0..base + n {
            count += match base + n - i {
                1 => 0,
                2 => 2,
                _ => (i * 7) % 4,
            };
            offsets.push(count as u32);
        }
        let slots: Vec<Vector3<f64>> = (0..count)
            .map(|_| Vector3::from_fn(|_, _| uniform(-1e-4, 1e-4)))
            .collect();
        // The kick reads only the offsets.
        let mut list = NeighborList::default();
        list.offsets = offsets;
        let cross = Cross {
            list: &list,
            forces: &slots,
        };
        for alpha in [0.0, 0.2] {
            for with_cross in [false, true] {
                let kick = Kick {
                    h: 5e-7,
                    alpha,
                    planar: false,
                };
                let (mut va, mut fa) = (v.clone(), f.clone());
                let (mut vb, mut fb) = (v.clone(), f.clone());
                kick.run(
                    base,
                    KickRun {
                        v: &mut va,
                        f: &mut fa,
                        s: &s,
                        im: &im,
                    },
                    with_cross.then_some(cross),
                );
                kick.run_scalar(
                    base,
                    KickRun {
                        v: &mut vb,
                        f: &mut fb,
                        s: &s,
                        im: &im,
                    },
                    with_cross.then_some(cross),
                    0,
                );
                let bits = |w: &Vector3<f64>| w.map(f64::to_bits);
                for i in 0..n {
                    assert_eq!(
                        bits(&fa[i]),
                        bits(&fb[i]),
                        "force {i}, alpha {alpha}, cross {with_cross}"
                    );
                    assert_eq!(
                        bits(&va[i]),
                        bits(&vb[i]),
                        "velocity {i}, alpha {alpha}, cross {with_cross}"
                    );
                }
                assert!(
                    fa[3] != f[3] || (alpha == 0.0 && !with_cross),
                    "the kick changed the forces"
                );
            }
        }
    }
}
