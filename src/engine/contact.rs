//! Contact laws. A law maps the overlap to an elastic normal force and to the stiffnesses and
//! viscous coefficients of the contact; one shared routine turns those into forces, with the
//! tangential displacement history and the Coulomb cap, so every law treats friction alike.

use nalgebra::Vector3;

/// What a law needs to know of one contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Overlap δ > 0 (m).
    pub overlap: f64,
    /// Unit normal pointing from the other body into this one.
    pub normal: Vector3<f64>,
    /// Velocity of this body's contact point relative to the other body's (m/s), at the force
    /// time (what the dashpots see).
    pub rel_velocity: Vector3<f64>,
    /// The same relative velocity over the step, the half-step one the bodies drift with: the
    /// tangential spring advances by it (m/s).
    pub drift_velocity: Vector3<f64>,
    /// R* (m), wall: the particle radius.
    pub eff_radius: f64,
    /// m* (kg), wall: the particle mass.
    pub eff_mass: f64,
}

/// Coefficients of a contact at one overlap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactCoefficients {
    /// Elastic normal force (N).
    pub normal_force: f64,
    /// Tangent normal stiffness dFn/dδ (N/m).
    pub normal_stiffness: f64,
    /// Tangential stiffness (N/m).
    pub tangential_stiffness: f64,
    /// Normal viscous coefficient (N s/m).
    pub normal_damping: f64,
    /// Tangential viscous coefficient (N s/m).
    pub tangential_damping: f64,
}

/// Force on this body from one contact.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactForce {
    /// Normal force magnitude, ≥ 0 (the contact never pulls).
    pub normal: f64,
    /// Tangential force vector.
    pub tangential: Vector3<f64>,
    /// Whether the Coulomb cap was active.
    pub sliding: bool,
    /// Stiffnesses at this overlap (N/m). The tangential one is the spring's, also while sliding: a
    /// servo built on it then never overestimates how far a strain moves the stress.
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
}

impl ContactForce {
    pub fn total(&self, normal: &Vector3<f64>) -> Vector3<f64> {
        normal * self.normal + self.tangential
    }
}

/// A contact law: elastic and viscous coefficients as functions of the overlap, plus friction.
pub trait ContactLaw: Send + Sync {
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients;
    /// Coulomb coefficient μ = tan φ.
    fn friction(&self) -> f64;
    /// Whether the viscous coefficients can be non-zero. An undamped law skips them and their
    /// root (a zero coefficient adds exactly zero), and its capped spring is the trial spring times
    /// the cap's factor (what dividing the capped force by kt gives, to round-off).
    fn viscous(&self) -> bool {
        true
    }
}

/// Simplified Hertz–Mindlin (as in LIGGGHTS and EDEM): Fn = 4/3 E* √R* δ^(3/2),
/// Sn = 2 E* √(R* δ), St = 8 G* √(R* δ), viscous terms -2√(5/6) β √(S m*) v with
/// β = ln e / √(ln² e + π²).
#[derive(Clone, Copy, Debug)]
pub struct HertzMindlin {
    pub e_star: f64,
    pub g_star: f64,
    /// -2√(5/6) β ≥ 0.
    pub damping_factor: f64,
    pub friction: f64,
    /// -2√(5/6) β √(2E*) and -2√(5/6) β √(8G*): the viscous coefficients then need one square
    /// root per contact, √(a m*) with a = √(R* δ).
    normal_damping_scale: f64,
    tangential_damping_scale: f64,
}

impl HertzMindlin {
    pub fn new(e_star: f64, g_star: f64, restitution_beta: f64, friction: f64) -> Self {
        let damping_factor = -2.0 * (5.0f64 / 6.0).sqrt() * restitution_beta;
        HertzMindlin {
            e_star,
            g_star,
            damping_factor,
            friction,
            normal_damping_scale: damping_factor * (2.0 * e_star).sqrt(),
            tangential_damping_scale: damping_factor * (8.0 * g_star).sqrt(),
        }
    }
}

impl ContactLaw for HertzMindlin {
    fn viscous(&self) -> bool {
        self.damping_factor != 0.0
    }

    #[inline]
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        let contact_radius = (eff_radius * overlap).sqrt();
        let sn = 2.0 * self.e_star * contact_radius;
        let st = 8.0 * self.g_star * contact_radius;
        let root = (contact_radius * eff_mass).sqrt();
        ContactCoefficients {
            // 4/3 E* √R* δ^(3/2) = 2/3 Sn δ.
            normal_force: 2.0 / 3.0 * sn * overlap,
            normal_stiffness: sn,
            tangential_stiffness: st,
            normal_damping: self.normal_damping_scale * root,
            tangential_damping: self.tangential_damping_scale * root,
        }
    }

    fn friction(&self) -> f64 {
        self.friction
    }
}

/// A law with another friction coefficient: walls of their own friction (a frictionless wall
/// keeps a lattice's symmetry).
#[derive(Clone, Copy, Debug)]
pub struct WithFriction<'a, L> {
    pub law: &'a L,
    pub friction: f64,
}

impl<L: ContactLaw> ContactLaw for WithFriction<'_, L> {
    #[inline]
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        self.law.coefficients(overlap, eff_radius, eff_mass)
    }

    fn friction(&self) -> f64 {
        self.friction
    }

    fn viscous(&self) -> bool {
        self.law.viscous()
    }
}

/// A law whose `viscous` is known when compiled (`V`, which must be what the law says): a loop of
/// many steps of one law then tests it nowhere.
#[derive(Clone, Copy, Debug)]
pub(super) struct KnownViscous<'a, L, const V: bool>(&'a L);

impl<'a, L: ContactLaw, const V: bool> KnownViscous<'a, L, V> {
    pub(super) fn new(law: &'a L) -> Self {
        assert_eq!(law.viscous(), V, "a law told it is viscous only when it is");
        KnownViscous(law)
    }
}

impl<L: ContactLaw, const V: bool> ContactLaw for KnownViscous<'_, L, V> {
    #[inline(always)]
    fn coefficients(&self, overlap: f64, eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        self.0.coefficients(overlap, eff_radius, eff_mass)
    }

    fn friction(&self) -> f64 {
        self.0.friction()
    }

    fn viscous(&self) -> bool {
        V
    }
}

/// Linear springs (Ke & Bray 1995): Fn = kn δ, tangential spring ks, optional viscous damping
/// at a fraction ζ of the critical value 2√(k m*).
#[derive(Clone, Copy, Debug)]
pub struct LinearSpring {
    pub normal_stiffness: f64,
    pub shear_stiffness: f64,
    pub damping_ratio: f64,
    pub friction: f64,
}

impl ContactLaw for LinearSpring {
    fn viscous(&self) -> bool {
        self.damping_ratio != 0.0
    }

    #[inline]
    fn coefficients(&self, overlap: f64, _eff_radius: f64, eff_mass: f64) -> ContactCoefficients {
        let critical = 2.0 * self.damping_ratio;
        ContactCoefficients {
            normal_force: self.normal_stiffness * overlap,
            normal_stiffness: self.normal_stiffness,
            tangential_stiffness: self.shear_stiffness,
            normal_damping: critical * (self.normal_stiffness * eff_mass).sqrt(),
            tangential_damping: critical * (self.shear_stiffness * eff_mass).sqrt(),
        }
    }

    fn friction(&self) -> f64 {
        self.friction
    }
}

/// a b + c rounded once: fewer instructions and the same bits on every instruction set.
#[inline(always)]
pub fn mad(a: f64, b: f64, c: f64) -> f64 {
    a.mul_add(b, c)
}

/// Several contacts side by side, one per lane, each component an array over the lanes: the pair
/// loop resolves `W` pairs at once so that every step maps onto one vector instruction. The lanes
/// never mix, so one lane gives exactly the numbers of `resolve`.
#[derive(Clone, Copy, Debug)]
pub struct Lanes<const W: usize> {
    pub overlap: [f64; W],
    pub normal: [[f64; W]; 3],
    pub rel_velocity: [[f64; W]; 3],
    pub eff_radius: [f64; W],
    pub eff_mass: [f64; W],
}

/// Forces of `W` contacts, as `ContactForce` per lane.
#[derive(Clone, Copy, Debug)]
pub struct LaneForces<const W: usize> {
    pub normal: [f64; W],
    pub tangential: [[f64; W]; 3],
    pub sliding: [bool; W],
    pub normal_stiffness: [f64; W],
    pub tangential_stiffness: [f64; W],
}

/// Forces of one contact. `history` is the accumulated tangential displacement ξ: it is first
/// turned into the current tangent plane (keeping its length, so a rotating contact keeps its
/// spring), then advanced by the tangential part of `drift_velocity` times `dt`, the midpoint
/// rule: the displacement the bodies made over the step. (Advanced by the velocity at the force
/// time, which a damped world predicts half a step ahead, the spring runs ahead by v_t Δt/2: a
/// first-order lead of every damped friction force's rise, 0.34 Δt in ω on a soft sphere.) The
/// tangential force is
/// -kt ξ - γt vt, capped at μ Fn; when capped, ξ is set back to the displacement that the capped
/// force implies, so the spring holds exactly the sliding force when the slip reverses.
#[inline(always)]
pub fn resolve<L: ContactLaw>(
    law: &L,
    geo: &ContactGeometry,
    history: &mut Vector3<f64>,
    dt: f64,
) -> ContactForce {
    let lanes = Lanes::<1> {
        overlap: [geo.overlap],
        normal: [[geo.normal.x], [geo.normal.y], [geo.normal.z]],
        rel_velocity: [[geo.rel_velocity.x], [geo.rel_velocity.y], [geo.rel_velocity.z]],
        eff_radius: [geo.eff_radius],
        eff_mass: [geo.eff_mass],
    };
    let drift = [
        [geo.drift_velocity.x],
        [geo.drift_velocity.y],
        [geo.drift_velocity.z],
    ];
    let mut h = [[history.x], [history.y], [history.z]];
    let f = resolve_lanes_drifting::<L, 1, false>(law, &lanes, Some(&drift), &mut h, dt);
    *history = Vector3::new(h[0][0], h[1][0], h[2][0]);
    ContactForce {
        normal: f.normal[0],
        tangential: Vector3::new(f.tangential[0][0], f.tangential[1][0], f.tangential[2][0]),
        sliding: f.sliding[0],
        normal_stiffness: f.normal_stiffness[0],
        tangential_stiffness: f.tangential_stiffness[0],
    }
}

/// The two axes after `k` in cyclic order: e_a × e_b = e_k.
#[inline(always)]
pub(super) const fn tangent_axes(k: usize) -> (usize, usize) {
    ((k + 1) % 3, (k + 2) % 3)
}

/// `resolve_axis` for a normal along axis `K` < 3, `resolve` for any other (`K` = 3).
#[inline(always)]
pub fn resolve_along<L: ContactLaw, const K: usize>(
    law: &L,
    geo: &ContactGeometry,
    history: &mut Vector3<f64>,
    dt: f64,
) -> ContactForce {
    if K < 3 {
        resolve_axis::<L, K>(law, geo, history, dt)
    } else {
        resolve(law, geo, history, dt)
    }
}

/// `resolve` for a contact whose normal is ±e_`K` (every wall of the cases is such a plane): the
/// products with the normal's zero components left out. Such a normal never turns, so the history
/// stays in the tangent plane (its `K` component is 0) and needs no turning: the turning factor of
/// `resolve` is exactly 1 there. The same numbers as `resolve`, up to the signs of zeros (a test
/// compares the two).
#[inline(always)]
pub fn resolve_axis<L: ContactLaw, const K: usize>(
    law: &L,
    geo: &ContactGeometry,
    history: &mut Vector3<f64>,
    dt: f64,
) -> ContactForce {
    debug_assert!(
        history[K] == 0.0,
        "a history off the tangent plane of an axis wall"
    );
    // The tangential axes, and the same axes in increasing order: the sums of squares of
    // `resolve` add the components from the last one.
    let (a, b) = tangent_axes(K);
    let (lo, hi) = (a.min(b), a.max(b));
    let sign = geo.normal[K];
    let (v, d) = (&geo.rel_velocity, &geo.drift_velocity);
    let c = law.coefficients(geo.overlap, geo.eff_radius, geo.eff_mass);
    let viscous = law.viscous();
    let normal = if viscous {
        mad(-c.normal_damping, sign * v[K], c.normal_force).max(0.0)
    } else {
        c.normal_force.max(0.0)
    };
    let kt = c.tangential_stiffness;
    let mut spring = Vector3::zeros();
    let mut trial = Vector3::zeros();
    trial[K] = -0.0;
    for j in [a, b] {
        spring[j] = history[j] + d[j] * dt;
        trial[j] = if viscous {
            -mad(spring[j], kt, v[j] * c.tangential_damping)
        } else {
            -(spring[j] * kt)
        };
    }
    let limit = law.friction() * normal;
    let m2 = mad(trial[lo], trial[lo], trial[hi] * trial[hi]);
    let sliding = m2 > limit * limit;
    if sliding {
        // As `resolve`: the spring alone holds the capped force.
        let scale = limit / m2.sqrt();
        let inv_kt = if viscous && kt > 0.0 { 1.0 / kt } else { 0.0 };
        for j in [a, b] {
            let capped = trial[j] * scale;
            spring[j] = if viscous {
                -capped * inv_kt
            } else {
                spring[j] * scale
            };
            trial[j] = capped;
        }
    }
    *history = spring;
    ContactForce {
        normal,
        tangential: trial,
        sliding,
        normal_stiffness: c.normal_stiffness,
        tangential_stiffness: kt,
    }
}

/// `resolve` for `W` contacts at once, their springs advanced by `rel_velocity` (the pair loop:
/// see `particles::PointState` for what that costs a damped contact). Written without branches
/// (both sides of each choice are computed and one is kept), so the lane loops become vector
/// instructions; the two exceptions are decided once per call: undamped laws skip the viscous
/// terms, and the Coulomb cap's root and divisions run only when some lane slides.
/// `BY_CONDITION` picks how the rare turning lanes are found (the same lanes either way): from
/// their condition, or from the NaN their factor holds. The first is the faster in the AVX-512
/// build (the second compiled to a scalar compare of every two lanes and a branch each), the
/// second in the AVX2 build (7 % of its pair loop, ten alternated rounds on the Zen 5).
#[inline(always)]
pub fn resolve_lanes<L: ContactLaw, const W: usize, const BY_CONDITION: bool>(
    law: &L,
    geo: &Lanes<W>,
    history: &mut [[f64; W]; 3],
    dt: f64,
) -> LaneForces<W> {
    resolve_lanes_drifting::<L, W, BY_CONDITION>(law, geo, None, history, dt)
}

/// `resolve_lanes` with the springs advanced by `drift` where given (`resolve`).
#[inline(always)]
fn resolve_lanes_drifting<L: ContactLaw, const W: usize, const BY_CONDITION: bool>(
    law: &L,
    geo: &Lanes<W>,
    drift: Option<&[[f64; W]; 3]>,
    history: &mut [[f64; W]; 3],
    dt: f64,
) -> LaneForces<W> {
    if law.viscous() {
        resolve_lanes_as::<L, W, true, BY_CONDITION>(law, geo, drift, history, dt)
    } else {
        resolve_lanes_as::<L, W, false, BY_CONDITION>(law, geo, drift, history, dt)
    }
}

// Lane loops index several arrays by the lane: that is what turns them into vector instructions.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn resolve_lanes_as<L: ContactLaw, const W: usize, const VISCOUS: bool, const BY_CONDITION: bool>(
    law: &L,
    geo: &Lanes<W>,
    drift: Option<&[[f64; W]; 3]>,
    history: &mut [[f64; W]; 3],
    dt: f64,
) -> LaneForces<W> {
    let mut out = LaneForces {
        normal: [0.0; W],
        tangential: [[0.0; W]; 3],
        sliding: [false; W],
        normal_stiffness: [0.0; W],
        tangential_stiffness: [0.0; W],
    };
    let mu = law.friction();
    let mut damping_t = [0.0; W];
    let (n, v) = (&geo.normal, &geo.rel_velocity);
    let mut vn = [0.0; W];
    for l in 0..W {
        let c = law.coefficients(geo.overlap[l], geo.eff_radius[l], geo.eff_mass[l]);
        vn[l] = mad(v[0][l], n[0][l], mad(v[1][l], n[1][l], v[2][l] * n[2][l]));
        out.normal[l] = if VISCOUS {
            mad(-c.normal_damping, vn[l], c.normal_force).max(0.0)
        } else {
            c.normal_force.max(0.0)
        };
        out.normal_stiffness[l] = c.normal_stiffness;
        out.tangential_stiffness[l] = c.tangential_stiffness;
        damping_t[l] = if VISCOUS { c.tangential_damping } else { 0.0 };
    }
    let mut vt = [[0.0; W]; 3];
    // The tangential velocity the spring advances by.
    let mut moved = [[0.0; W]; 3];
    let mut projected = [[0.0; W]; 3];
    let mut factor = [0.0; W];
    // The lanes whose factor is NaN (see `resolve_lanes` for the two ways).
    let mut asking = 0u32;
    for l in 0..W {
        let h = [history[0][l], history[1][l], history[2][l]];
        // 1/|ξ|² waits only on the history: the division is off the chain that waits on n.
        let h2 = mad(h[0], h[0], mad(h[1], h[1], h[2] * h[2]));
        let inv_h2 = 1.0 / h2;
        let off_plane = mad(h[0], n[0][l], mad(h[1], n[1][l], h[2] * n[2][l]));
        for k in 0..3 {
            vt[k][l] = mad(-n[k][l], vn[l], v[k][l]);
            projected[k][l] = mad(-n[k][l], off_plane, h[k]);
        }
        match drift {
            Some(d) => {
                let dn = mad(d[0][l], n[0][l], mad(d[1][l], n[1][l], d[2][l] * n[2][l]));
                for k in 0..3 {
                    moved[k][l] = mad(-n[k][l], dn, d[k][l]);
                }
            }
            None => {
                for k in 0..3 {
                    moved[k][l] = vt[k][l];
                }
            }
        }
        // Keep the length: factor |ξ|/|ξ − (ξ·n)n| = 1/√(1 − u), u = (ξ·n)²/|ξ|². For the tiny
        // turns of a contact in one step, 1 + u/2 + 3u²/8 is that to 3e-16 (NaN marks the lanes
        // that need the root). No history, no factor.
        let u = off_plane * off_plane * inv_h2;
        if BY_CONDITION {
            // Not `u >= 1e-5`: a NaN u takes the root's path too, as `factor` says.
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let turning = h2 > 0.0 && !(u < 1e-5);
            asking |= u32::from(turning) << l;
        }
        factor[l] = if h2 > 0.0 {
            if u < 1e-5 {
                mad(u, mad(0.375, u, 0.5), 1.0)
            } else {
                f64::NAN
            }
        } else {
            1.0
        };
    }
    // Rare (a contact turning by more than 3e-3 rad in a step): the roots only when a lane asks,
    // from the projection itself. With no projection left (ξ along n) it stands as it is.
    // A lane mask, which a compare and one mask move give; an early-exit search would be scalar.
    if !BY_CONDITION {
        for l in 0..W {
            asking |= u32::from(factor[l].is_nan()) << l;
        }
    }
    if asking != 0 {
        for l in 0..W {
            if factor[l].is_nan() {
                let p = [projected[0][l], projected[1][l], projected[2][l]];
                let p2 = mad(p[0], p[0], mad(p[1], p[1], p[2] * p[2]));
                let h = [history[0][l], history[1][l], history[2][l]];
                let h2 = mad(h[0], h[0], mad(h[1], h[1], h[2] * h[2]));
                factor[l] = if p2 > 0.0 { (h2 / p2).sqrt() } else { 1.0 };
            }
        }
    }
    // The trial (elastic) force, and whether it puts any lane past the cap.
    let mut spring = [[0.0; W]; 3];
    let mut trial = [[0.0; W]; 3];
    let mut sliding = 0u32;
    for l in 0..W {
        let kt = out.tangential_stiffness[l];
        for k in 0..3 {
            spring[k][l] = mad(projected[k][l], factor[l], moved[k][l] * dt);
            trial[k][l] = if VISCOUS {
                -mad(spring[k][l], kt, vt[k][l] * damping_t[l])
            } else {
                -(spring[k][l] * kt)
            };
        }
        let t = [trial[0][l], trial[1][l], trial[2][l]];
        let limit = mu * out.normal[l];
        let m2 = mad(t[0], t[0], mad(t[1], t[1], t[2] * t[2]));
        sliding |= u32::from(m2 > limit * limit) << l;
    }
    if sliding == 0 {
        *history = spring;
        out.tangential = trial;
        return out;
    }
    // Some lane slides: the cap, its root and the divisions, in every lane.
    for l in 0..W {
        let kt = out.tangential_stiffness[l];
        let h = [spring[0][l], spring[1][l], spring[2][l]];
        let t = [trial[0][l], trial[1][l], trial[2][l]];
        let limit = mu * out.normal[l];
        let m2 = mad(t[0], t[0], mad(t[1], t[1], t[2] * t[2]));
        let sliding = m2 > limit * limit;
        let scale = if sliding { limit / m2.sqrt() } else { 1.0 };
        // The spring alone holds the capped force while the contact slides. Holding spring and
        // dashpot together (−(cap + γ v_t)/k_t) turns the spring against the cap whenever the
        // dashpot alone exceeds μN, as it does in a damped impact's first steps: the rising k_t
        // then pushes the slip forward and the contact loses part of its friction impulse.
        // Undamped, this is the spring shrunk by the cap's factor.
        let inv_kt = if VISCOUS && kt > 0.0 { 1.0 / kt } else { 0.0 };
        for k in 0..3 {
            let capped = t[k] * scale;
            out.tangential[k][l] = if sliding { capped } else { t[k] };
            let held = if VISCOUS { -capped * inv_kt } else { h[k] * scale };
            history[k][l] = if sliding { held } else { h[k] };
        }
        out.sliding[l] = sliding;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn geometry(rel_velocity: Vector3<f64>) -> ContactGeometry {
        ContactGeometry {
            overlap: 1e-9,
            normal: Vector3::z(),
            rel_velocity,
            drift_velocity: rel_velocity,
            eff_radius: 5e-4,
            eff_mass: 1e-6,
        }
    }

    #[test]
    fn hertz_normal_force_and_stiffness_agree() {
        let law = HertzMindlin::new(3e10, 7e9, 0.0, 0.5);
        let (d, r) = (1e-9, 5e-4);
        let c = law.coefficients(d, r, 1e-6);
        assert_relative_eq!(
            c.normal_force,
            4.0 / 3.0 * 3e10 * r.sqrt() * d.powf(1.5),
            max_relative = 1e-14
        );
        let c2 = law.coefficients(d * (1.0 + 1e-6), r, 1e-6);
        let numeric = (c2.normal_force - c.normal_force) / (d * 1e-6);
        assert_relative_eq!(numeric, c.normal_stiffness, max_relative = 1e-5);
        assert_eq!(c.normal_damping, 0.0);
    }

    /// A linear contact of cap 0.3 × 1e6 × 1e-9 N, no history, slipping at 1 m/s along x.
    fn sliding_spring(damping_ratio: f64) -> (LinearSpring, Vector3<f64>, ContactGeometry) {
        let law = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            damping_ratio,
            friction: 0.3,
        };
        (law, Vector3::zeros(), geometry(Vector3::new(1.0, 0.0, 0.0)))
    }

    #[test]
    fn tangential_force_is_capped_and_history_consistent() {
        let (law, mut history, geo) = sliding_spring(0.0);
        let f = resolve(&law, &geo, &mut history, 1e-3);
        // Spring: 1e5 N/m × 1e-3 m = 100 N, cap 0.3 × 1e6 × 1e-9 N.
        assert!(f.sliding);
        assert_relative_eq!(f.tangential.norm(), 0.3 * 1e6 * 1e-9, max_relative = 1e-14);
        assert!(f.tangential.x < 0.0);
        assert_relative_eq!(history.x * 1e5, 0.3 * 1e-3, max_relative = 1e-12);
    }

    #[test]
    fn a_damped_sliding_contact_keeps_its_spring_on_the_caps_side() {
        // The dashpot alone (γ v_t) exceeds μN: the spring must still pull against the slip, so
        // that a stiffer spring next step cannot turn the friction forward.
        let (law, mut history, geo) = sliding_spring(0.7);
        let gamma = law
            .coefficients(geo.overlap, geo.eff_radius, geo.eff_mass)
            .tangential_damping;
        let cap = 0.3 * 1e6 * 1e-9;
        assert!(gamma * 1.0 > cap);
        let f = resolve(&law, &geo, &mut history, 1e-9);
        assert!(f.sliding);
        assert_relative_eq!(f.tangential.x, -cap, max_relative = 1e-14);
        // The spring's own force −k_t ξ is the cap.
        assert_relative_eq!(-1e5 * history.x, -cap, max_relative = 1e-12);
        // Slowing the slip tenfold keeps the contact sliding at the cap.
        let slower = geometry(Vector3::new(0.1, 0.0, 0.0));
        let g = resolve(&law, &slower, &mut history, 1e-9);
        assert!(g.sliding);
        assert_relative_eq!(g.tangential.x, -cap, max_relative = 1e-12);
    }

    #[test]
    fn history_turns_with_the_contact_and_keeps_its_length() {
        let law = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            damping_ratio: 0.0,
            friction: 1e9,
        };
        let mut history = Vector3::new(1e-6, 0.0, 1e-6);
        let f = resolve(&law, &geometry(Vector3::zeros()), &mut history, 1e-3);
        assert_relative_eq!(history.z, 0.0);
        assert_relative_eq!(history.x, 2f64.sqrt() * 1e-6, max_relative = 1e-14);
        assert_relative_eq!(f.tangential.x, -1e5 * 2f64.sqrt() * 1e-6, max_relative = 1e-14);
    }

    /// The series branch (turns under 3e-3 rad) against the exact rotation, at several angles.
    #[test]
    fn small_turns_keep_the_length_to_round_off() {
        let law = LinearSpring {
            normal_stiffness: 1e6,
            shear_stiffness: 1e5,
            damping_ratio: 0.0,
            friction: 1e9,
        };
        for angle in [1e-9f64, 1e-6, 1e-4, 3e-3, 1e-2] {
            let length = 2e-6;
            let mut history = Vector3::new(angle.cos(), 0.3, angle.sin()).normalize() * length;
            let tangential = (history - Vector3::z() * history.z).normalize();
            resolve(&law, &geometry(Vector3::zeros()), &mut history, 1e-3);
            assert!(history.z.abs() < 1e-22, "{angle}: off the plane by {}", history.z);
            assert_relative_eq!(history.norm(), length, max_relative = 2e-15);
            assert_relative_eq!(history.normalize(), tangential, epsilon = 1e-15);
        }
    }
}
