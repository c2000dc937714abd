//! Strength of a face-centred-cubic array of rigid, equal spheres with rotations blocked (Thornton
//! 1979), loaded normal to its square layers (z). Compression positive, μ = tan φ between spheres.

/// Axisymmetric triaxial compression (σxx = σyy): peak σzz/σxx = 2(1+μ)/(1−μ).
pub fn axisymmetric_ratio(mu: f64) -> f64 {
    2.0 * (1.0 + mu) / (1.0 - mu)
}

/// The same failure with the inter-layer contact normals at angle θ (rad) from z instead of 45°:
/// the four inter-layer contacts a sphere has above it slide (normal force N, friction μN up the
/// slope) while the in-layer contacts carry nothing, so
/// σzz V = 4 N l cos θ (cos θ + μ sin θ) and σxx V = 2 N l sin θ (sin θ − μ cos θ), i.e.
/// σzz/σxx = 2 cot θ (cos θ + μ sin θ) / (sin θ − μ cos θ). θ = 45° gives `axisymmetric_ratio`.
pub fn axisymmetric_ratio_at_angle(mu: f64, theta: f64) -> f64 {
    let (s, c) = theta.sin_cos();
    2.0 * c / s * (c + mu * s) / (s - mu * c)
}

/// Angle from z of the inter-layer contact normals of a layered FCC cell with in-layer spacings
/// (a_x, a_y) and layer spacing h: the neighbour above sits at (a_x/2, a_y/2, h).
pub fn interlayer_angle(a_x: f64, a_y: f64, h: f64) -> f64 {
    (0.5 * (a_x * a_x + a_y * a_y).sqrt()).atan2(h)
}

/// Principal stresses at failure (up to a common factor) for the mode whose strain increment is
/// ∝ diag(2a, 2b, −(a+b)), a + b = 1 (PFC verification manual, "Strength of a Face-Centered Cubic
/// Array of Spheres"): diag(1 − 2aμ/C, 1 − 2bμ/C, 2 + 2μ/C), C = √(3/2 (a² + b²) + ab).
pub fn mode_stresses(mu: f64, a: f64) -> [f64; 3] {
    let b = 1.0 - a;
    let c = (1.5 * (a * a + b * b) + a * b).sqrt();
    [1.0 - 2.0 * a * mu / c, 1.0 - 2.0 * b * mu / c, 2.0 + 2.0 * mu / c]
}

/// Plane strain (εyy fixed, a = 1): (σzz/σxx, σyy/σxx) = (2(√3+√2μ)/(√3−2√2μ), √3/(√3−2√2μ)).
pub fn plane_strain_ratios(mu: f64) -> (f64, f64) {
    let (r3, r2) = (3f64.sqrt(), 2f64.sqrt());
    (
        2.0 * (r3 + r2 * mu) / (r3 - 2.0 * r2 * mu),
        r3 / (r3 - 2.0 * r2 * mu),
    )
}

/// b = (σ2 − σ3)/(σ1 − σ3) of mode a ∈ [½, 1] (σ3 = σxx, σ2 = σyy, σ1 = σzz).
pub fn mode_b(mu: f64, a: f64) -> f64 {
    let [s3, s2, s1] = mode_stresses(mu, a);
    (s2 - s3) / (s1 - s3)
}

/// Largest b the failure modes reach: that of plane strain.
pub fn b_max(mu: f64) -> f64 {
    mode_b(mu, 1.0)
}

/// Peak σ1/σ3 of a true-triaxial test holding b. For b ≤ b_max the mode a ∈ [½, 1] with that b
/// (b grows monotonically with a); beyond b_max the plane-strain value: our reading of the lattice
/// (in plane strain the in-layer y contacts do not move and can carry any extra σyy), to be
/// confirmed or refuted by the simulation.
pub fn true_triaxial_ratio(mu: f64, b: f64) -> f64 {
    if b >= b_max(mu) {
        return plane_strain_ratios(mu).0;
    }
    let (mut lo, mut hi) = (0.5, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if mode_b(mu, mid) < b {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let [s3, _, s1] = mode_stresses(mu, 0.5 * (lo + hi));
    s1 / s3
}

/// Stress ratios of a layered FCC cell at failure, for its actual geometry: in-layer spacings
/// (a_x, a_y), layer spacing h, deforming at strain rates `rate` (diagonal, extension positive).
/// The four inter-layer contacts above a sphere, normals n ∝ (±a_x/2, ±a_y/2, h), slide: each
/// carries N n + μ N t, t the unit tangent opposing its relative sliding (the tangential part of
/// −rate ∘ l). The in-layer x contacts are open. Returns (σzz/σxx, σyy_inter/σxx), where
/// σyy_inter is the inter-layer part of σyy (in-layer y contacts add their own force). For
/// a_x = a_y and rate_x = rate_y this is `axisymmetric_ratio_at_angle`; at 45° and the rigid
/// modes' rates, the (a, b) stresses of `mode_stresses`.
pub fn sliding_ratios(mu: f64, spacing: [f64; 3], rate: [f64; 3]) -> (f64, f64) {
    let [ax, ay, h] = spacing;
    let mut sum = [0.0f64; 3];
    for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let l = [sx * 0.5 * ax, sy * 0.5 * ay, h];
        let len = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        let n = [l[0] / len, l[1] / len, l[2] / len];
        // Velocity of the upper sphere relative to the lower one, and its tangential part.
        let v = [rate[0] * l[0], rate[1] * l[1], rate[2] * l[2]];
        let vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
        let vt = [v[0] - vn * n[0], v[1] - vn * n[1], v[2] - vn * n[2]];
        let vt_len = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
        for k in 0..3 {
            let t = if vt_len > 0.0 { -vt[k] / vt_len } else { 0.0 };
            sum[k] += (n[k] + mu * t) * l[k];
        }
    }
    (sum[2] / sum[0], sum[1] / sum[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_ratios_reduce_to_the_rigid_modes() {
        let d = 1.0;
        let h = d / 2f64.sqrt();
        let (zz, yy) = sliding_ratios(0.3, [d, d, h], [0.5, 0.5, -1.0]);
        assert!((zz - axisymmetric_ratio(0.3)).abs() < 1e-12 && (yy - 1.0).abs() < 1e-12);
        let theta = interlayer_angle(1.01, 1.01, 0.7);
        let (zz, _) = sliding_ratios(0.3, [1.01, 1.01, 0.7], [0.4, 0.4, -1.0]);
        assert!((zz - axisymmetric_ratio_at_angle(0.3, theta)).abs() < 1e-12);
        for a in [0.5, 0.7, 1.0] {
            let [s3, s2, s1] = mode_stresses(0.3, a);
            let (zz, yy) = sliding_ratios(0.3, [d, d, h], [2.0 * a, 2.0 * (1.0 - a), -1.0]);
            assert!((zz - s1 / s3).abs() < 1e-9, "a = {a}: {zz} vs {}", s1 / s3);
            assert!((yy - s2 / s3).abs() < 1e-9, "a = {a}: {yy} vs {}", s2 / s3);
        }
    }

    #[test]
    fn thornton_values() {
        assert!((axisymmetric_ratio(0.25) - 10.0 / 3.0).abs() < 1e-14);
        assert!((axisymmetric_ratio_at_angle(0.25, std::f64::consts::FRAC_PI_4) - 10.0 / 3.0).abs() < 1e-13);
        let [s3, s2, s1] = mode_stresses(0.3, 0.5);
        assert!((s1 / s3 - axisymmetric_ratio(0.3)).abs() < 1e-13 && (s2 - s3).abs() < 1e-15);
        let [p3, p2, p1] = mode_stresses(0.3, 1.0);
        let (zz, yy) = plane_strain_ratios(0.3);
        assert!((p1 / p3 - zz).abs() < 1e-12 && (p2 / p3 - yy).abs() < 1e-12);
        // b_max ≈ 0.25 at μ = 0.3 (DESIGN notes).
        assert!((b_max(0.3) - 0.25).abs() < 0.02, "{}", b_max(0.3));
        assert!((true_triaxial_ratio(0.3, 0.0) - axisymmetric_ratio(0.3)).abs() < 1e-9);
        assert_eq!(true_triaxial_ratio(0.3, 0.9), zz);
        let mid = true_triaxial_ratio(0.3, 0.1);
        assert!(mid > axisymmetric_ratio(0.3) && mid < zz);
    }

    #[test]
    fn undeformed_lattice_is_at_45_degrees() {
        let d = 2.0;
        let theta = interlayer_angle(d, d, d / 2f64.sqrt());
        assert!((theta - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    }
}

/// The twelve neighbour directions of the FCC lattice (unit vectors).
fn fcc_neighbours() -> [nalgebra::Vector3<f64>; 12] {
    let mut out = [nalgebra::Vector3::zeros(); 12];
    let mut k = 0;
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        for (sa, sb) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            out[k][a] = sa / 2f64.sqrt();
            out[k][b] = sb / 2f64.sqrt();
            k += 1;
        }
    }
    out
}

/// Largest eigenvalue of the lattice's dynamical matrix at wave vector q (neighbours at unit
/// distance): Σ_c K_c (1 − cos q·l_c), K_c = kn n⊗n + kt (I − n⊗n).
fn fcc_top_eigenvalue(kn: f64, kt: f64, q: &nalgebra::Vector3<f64>) -> f64 {
    use nalgebra::Matrix3;
    let mut d = Matrix3::zeros();
    for l in &fcc_neighbours() {
        let nn = l * l.transpose();
        d += (nn * kn + (Matrix3::identity() - nn) * kt) * (1.0 - q.dot(l).cos());
    }
    d.symmetric_eigenvalues().max()
}

/// Largest squared angular frequency of the linear FCC lattice with rotations blocked (contacts
/// of normal stiffness kn and tangential kt, particle mass m), by scanning the Brillouin zone:
/// D(q) = (1/m) Σ_c K_c (1 − cos q·l_c), over the 12 neighbours. For kt ≤ kn it is
/// 8(kn + kt)/m, at the X point (a unit test); above, the fastest mode leaves the symmetry points.
pub fn fcc_max_frequency_squared(kn: f64, kt: f64, mass: f64, grid: usize) -> f64 {
    let mut best = 0.0f64;
    for i in 0..grid {
        for j in 0..grid {
            for k in 0..grid {
                // Neighbour vectors of unit length; the reciprocal cell repeats every 2π√2 per axis.
                let q = nalgebra::Vector3::new(i as f64, j as f64, k as f64)
                    * (2.0 * std::f64::consts::PI * 2f64.sqrt() / grid as f64);
                best = best.max(fcc_top_eigenvalue(kn, kt, &q) / mass);
            }
        }
    }
    best
}

/// The lattice's largest stiffness eigenvalue max_q λ(Σ_c K_c (1 − cos q·l_c)) (N/m), to about
/// 1e-9: a grid over the wedge 0 ≤ q_z ≤ q_y ≤ q_x ≤ half the reciprocal period (the cubic
/// symmetry and q → −q give the rest), then a pattern search from its best point. kt may exceed
/// kn (a spring counted twice), where the maximum is at no symmetry point.
pub fn fcc_max_stiffness(kn: f64, kt: f64) -> f64 {
    use nalgebra::Vector3;
    const GRID: usize = 24;
    let half = std::f64::consts::PI * 2f64.sqrt();
    let step = half / GRID as f64;
    let mut best = (0.0f64, Vector3::zeros());
    for i in 0..=GRID {
        for j in 0..=i {
            for k in 0..=j {
                let q = Vector3::new(i as f64, j as f64, k as f64) * step;
                let top = fcc_top_eigenvalue(kn, kt, &q);
                if top > best.0 {
                    best = (top, q);
                }
            }
        }
    }
    let (mut top, mut q) = best;
    let mut h = step;
    while h > 1e-7 * half {
        let mut moved = false;
        for axis in 0..3 {
            for sign in [1.0, -1.0] {
                let mut trial = q;
                trial[axis] += sign * h;
                let t = fcc_top_eigenvalue(kn, kt, &trial);
                if t > top {
                    (top, q, moved) = (t, trial, true);
                }
            }
        }
        if !moved {
            h *= 0.5;
        }
    }
    top
}

#[cfg(test)]
mod lattice_tests {
    use super::*;

    #[test]
    fn critical_frequency_of_the_lattice_is_8_kn_plus_kt_over_m() {
        for (kn, kt) in [(1.0, 0.889), (1.0, 0.5), (2.0, 0.1)] {
            let scanned = fcc_max_frequency_squared(kn, kt, 1.0, 24);
            assert!(
                (scanned / (8.0 * (kn + kt)) - 1.0).abs() < 1e-9,
                "{kn} {kt}: {scanned}"
            );
            let searched = fcc_max_stiffness(kn, kt);
            assert!((searched / scanned - 1.0).abs() < 1e-9, "{kn} {kt}: {searched}");
        }
    }

    /// A tangential stiffness above the normal one (a spring counted twice) moves the fastest mode
    /// off the symmetry points: the search finds more than the X point's 4 kn + 12 kt and at least
    /// what a fine full grid does.
    #[test]
    fn the_search_finds_the_fastest_mode_off_the_symmetry_points() {
        for kt in [1.2, 1.64, 1.778, 2.0] {
            let searched = fcc_max_stiffness(1.0, kt);
            let grid = fcc_max_frequency_squared(1.0, kt, 1.0, 40);
            assert!(
                searched >= grid * (1.0 - 1e-12),
                "{kt}: {searched} below the grid's {grid}"
            );
            assert!(
                searched < grid * 1.002,
                "{kt}: {searched} far above the grid's {grid}"
            );
            assert!(searched >= (4.0 + 12.0 * kt) * (1.0 - 1e-12), "{kt}: {searched}");
        }
        // kt = 1.778 kn (ν = 0.2 counted twice): 25.42 against the X point's 25.34.
        let top = fcc_max_stiffness(1.0, 1.778);
        assert!((top - 25.4211).abs() < 1e-3, "{top}");
    }
}
