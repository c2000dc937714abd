//! The kinetic part of the cell's stress, Σ m u ⊗ u, summed in fixed chunks of particles (the
//! pieces of the per-particle passes) and the chunks in order: the same bits on any number of
//! threads, whether `World::stress` sums it in a pass of its own or the step's last pass sums it
//! on the way (`Requests::kinetic`).

use nalgebra::{Matrix3, Vector3};

use super::integrate::PIECE;

/// Σ m v ⊗ v over one chunk, particle by particle in order: element (a, b) adds (m v_a) v_b.
/// With AVX2 each row of the sum is one four-lane vector, with the scalar sum's operations in its
/// order, so the bits are the same.
pub(super) fn chunk(v: &[Vector3<f64>], m: &[f64]) -> Matrix3<f64> {
    assert_eq!(v.len(), m.len(), "a velocity per mass");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has just been found to have AVX2.
        return unsafe { chunk_avx2(v, m) };
    }
    chunk_scalar(v, m)
}

fn chunk_scalar(v: &[Vector3<f64>], m: &[f64]) -> Matrix3<f64> {
    let mut k = Matrix3::zeros();
    for (v, m) in v.iter().zip(m) {
        k += *m * v * v.transpose();
    }
    k
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn chunk_avx2(v: &[Vector3<f64>], m: &[f64]) -> Matrix3<f64> {
    use std::arch::x86_64::*;
    let n = v.len();
    let mut rows = [_mm256_setzero_pd(); 3];
    let p = v.as_ptr().cast::<f64>();
    // The last velocity has no fourth lane after it to load.
    let three = _mm256_setr_epi64x(-1, -1, -1, 0);
    for (i, &mass) in m.iter().enumerate() {
        // SAFETY: particle i's three components are in `v`; the fourth lane, read only before
        // the last particle, is the next particle's first.
        let u = unsafe {
            if i + 1 < n {
                _mm256_loadu_pd(p.add(3 * i))
            } else {
                _mm256_maskload_pd(p.add(3 * i), three)
            }
        };
        let mu = _mm256_mul_pd(_mm256_set1_pd(mass), u);
        rows[0] = _mm256_add_pd(rows[0], _mm256_mul_pd(_mm256_permute4x64_pd::<0x00>(mu), u));
        rows[1] = _mm256_add_pd(rows[1], _mm256_mul_pd(_mm256_permute4x64_pd::<0x55>(mu), u));
        rows[2] = _mm256_add_pd(rows[2], _mm256_mul_pd(_mm256_permute4x64_pd::<0xAA>(mu), u));
    }
    let mut k = Matrix3::zeros();
    for (a, row) in rows.iter().enumerate() {
        let mut lanes = [0.0f64; 4];
        // SAFETY: four lanes to four f64.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), *row) };
        for b in 0..3 {
            k[(a, b)] = lanes[b];
        }
    }
    k
}

/// The chunks' sums of a run of particles whose first is a multiple of `PIECE`.
pub(super) fn chunks<'a>(v: &'a [Vector3<f64>], m: &'a [f64]) -> impl Iterator<Item = Matrix3<f64>> + 'a {
    v.chunks(PIECE).zip(m.chunks(PIECE)).map(|(v, m)| chunk(v, m))
}

/// The chunks' sums added in order.
pub(super) fn total(parts: impl IntoIterator<Item = Matrix3<f64>>) -> Matrix3<f64> {
    parts.into_iter().fold(Matrix3::zeros(), |a, b| a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vector_sum_gives_the_scalar_bits() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move |lo: f64, hi: f64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        };
        for n in [0, 1, 2, 3, 7, 2048, 2051] {
            let v: Vec<Vector3<f64>> = (0..n)
                .map(|i| {
                    // Some at rest and some with a negative zero: the signs of the sums' zeros.
                    if i % 11 == 3 {
                        Vector3::new(-0.0, 0.0, -0.0)
                    } else {
                        Vector3::from_fn(|_, _| uniform(-3.0, 3.0) * 10f64.powf(uniform(-8.0, 2.0)))
                    }
                })
                .collect();
            let m: Vec<f64> = (0..n).map(|_| uniform(1e-6, 1e3)).collect();
            let (fast, plain) = (chunk(&v, &m), chunk_scalar(&v, &m));
            for (a, b) in fast.iter().zip(plain.iter()) {
                assert_eq!(a.to_bits(), b.to_bits(), "{n} particles: {fast} against {plain}");
            }
            if n > 0 {
                assert!(plain[(0, 1)] != 0.0 && plain[(0, 0)] > 0.0, "a sum to compare");
            }
        }
    }
}
