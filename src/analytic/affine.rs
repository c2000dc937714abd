//! The exact quasi-static response of the layered FCC lattice of equal spheres with rotations
//! blocked: a Bravais lattice, so every contact has a partner −l and every sphere stays in
//! equilibrium while the lattice deforms affinely (until it bifurcates). Its stress path is then
//! that of one sphere's six contacts (two in-layer, four inter-layer) under the cell's stretch,
//! integrated in strain from the contact law itself, with no dynamics.
//!
//! Written from the formulas, sharing no code with the engine it checks. Compression positive;
//! the axial strain is ε = 1 − h/h0 (h the layer spacing).

/// How a code's tangential spring carries its force as the overlap changes. Both turn with the
/// contact and are capped at μ Fn with the spring alone holding the capped force; they part only
/// where a stuck contact's overlap changes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TangentialSpring {
    /// F = −kt(δ) ξ, the current stiffness times the whole displacement (LIGGGHTS, LAMMPS'
    /// `tangential mindlin`, demverify's engine).
    #[default]
    Total,
    /// ΔF = −kt(δ) Δu, the current stiffness times each increment, added to the force carried
    /// (YADE's `Law2_ScGeom_MindlinPhys_Mindlin`, Mindlin's tangent law without slip).
    Incremental,
}

impl TangentialSpring {
    /// How a report states the law.
    pub fn formula(self) -> &'static str {
        match self {
            TangentialSpring::Total => "total: F = −kt(δ) ξ",
            TangentialSpring::Incremental => "incremental: ΔF = −kt(δ) Δu",
        }
    }
}

/// The contact law of the lattice: simplified Hertz–Mindlin between equal spheres, Fn =
/// 4/3 E* √R* δ^(3/2), kt = 8 G* √(R* δ) acting on the tangential displacement as `spring` says
/// (turned with the contact, capped at μ Fn with the spring alone holding the capped force), and
/// the viscous terms −2√(5/6) β √(S m*) v at the affine relative velocity.
#[derive(Clone, Copy, Debug)]
pub struct Lattice {
    pub diameter: f64,
    pub e_star: f64,
    pub g_star: f64,
    /// β = ln e / √(ln² e + π²) ≤ 0 (0: undamped).
    pub beta: f64,
    /// Mass of one sphere (kg).
    pub mass: f64,
    pub friction: f64,
    pub spring: TangentialSpring,
}

/// The six contacts of a sphere in lattice coordinates: the branch is diag(a_x, a_y, h) u.
const BRANCHES: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.5, 0.5, 1.0],
    [0.5, -0.5, 1.0],
    [-0.5, 0.5, 1.0],
    [-0.5, -0.5, 1.0],
];

/// The lattice at one instant: in-layer spacings, layer spacing, and each contact's tangential
/// history: its displacement (of the sphere at +l relative to the one at the origin) with the
/// total spring, the elastic force on the sphere at +l with the incremental one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub spacing: [f64; 3],
    pub history: [[f64; 3]; 6],
}

/// What the lattice carries after an increment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Response {
    /// σxx, σyy, σzz (Pa).
    pub stress: [f64; 3],
    /// Contacts at their Coulomb cap, and contacts touching.
    pub sliding: usize,
    pub touching: usize,
    /// The largest angle (rad) between a sliding contact's friction force and the direction
    /// opposite to its slip in this increment: zero where the friction lies along the sliding
    /// direction, as the deformed-cell mechanism assumes; the history's memory of its earlier
    /// direction otherwise.
    pub misalignment: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn branch(spacing: [f64; 3], u: [f64; 3]) -> [f64; 3] {
    [spacing[0] * u[0], spacing[1] * u[1], spacing[2] * u[2]]
}

impl Lattice {
    /// The isotropic state under p0: every contact l = d − δ, 3√2 f / l² = ... solved by fixed
    /// point from σ = 2√2 f / l² (the twelve contacts of a sphere in the volume l³/√2).
    pub fn isotropic(&self, p0: f64) -> State {
        let r_star = self.diameter / 4.0;
        let mut l = self.diameter;
        for _ in 0..200 {
            let f = p0 * l * l / (2.0 * 2f64.sqrt());
            let delta = (3.0 * f / (4.0 * self.e_star * r_star.sqrt())).powf(2.0 / 3.0);
            l = self.diameter - delta;
        }
        State {
            spacing: [l, l, l / 2f64.sqrt()],
            history: [[0.0; 3]; 6],
        }
    }

    /// Moves the lattice from `state` to `spacing`, the cell stretching at `rates` (1/s,
    /// extension positive) at the end of the move: the viscous terms act on the affine relative
    /// velocity rates ∘ l (zero rates: the quasi-static path).
    pub fn advance(&self, state: &State, spacing: [f64; 3], rates: [f64; 3]) -> (State, Response) {
        let r_star = self.diameter / 4.0;
        let m_star = self.mass / 2.0;
        let damping = -2.0 * (5.0f64 / 6.0).sqrt() * self.beta;
        let mut next = State {
            spacing,
            history: [[0.0; 3]; 6],
        };
        let mut stress = [0.0; 3];
        let (mut sliding, mut touching) = (0, 0);
        let mut misalignment = 0.0f64;
        for (c, u) in BRANCHES.iter().enumerate() {
            let old = branch(state.spacing, *u);
            let l = branch(spacing, *u);
            let len = dot(l, l).sqrt();
            let delta = self.diameter - len;
            if delta <= 0.0 {
                continue;
            }
            touching += 1;
            let n = [l[0] / len, l[1] / len, l[2] / len];
            let step = [l[0] - old[0], l[1] - old[1], l[2] - old[2]];
            let along = dot(step, n);
            let slip = [
                step[0] - along * n[0],
                step[1] - along * n[1],
                step[2] - along * n[2],
            ];
            let a = (r_star * delta).sqrt();
            let (sn, kt) = (2.0 * self.e_star * a, 8.0 * self.g_star * a);
            let (gn, gt) = (damping * (sn * m_star).sqrt(), damping * (kt * m_star).sqrt());
            let v = [rates[0] * l[0], rates[1] * l[1], rates[2] * l[2]];
            let vn = dot(v, n);
            let vt = [v[0] - vn * n[0], v[1] - vn * n[1], v[2] - vn * n[2]];
            // The spheres separate along n as the branch grows: the contact closes when vn < 0.
            let normal = (2.0 / 3.0 * sn * delta - gn * vn).max(0.0);
            // The old displacement turned into the new tangent plane, its length kept.
            let h = state.history[c];
            let off = dot(h, n);
            let mut turned = [h[0] - off * n[0], h[1] - off * n[1], h[2] - off * n[2]];
            let (before, after) = (dot(h, h).sqrt(), dot(turned, turned).sqrt());
            if after > 0.0 {
                turned = turned.map(|t| t * before / after);
            }
            // The spring's force and what it keeps: the displacement, or the force itself.
            let (elastic, mut held) = match self.spring {
                TangentialSpring::Total => {
                    let spring = [turned[0] + slip[0], turned[1] + slip[1], turned[2] + slip[2]];
                    (spring.map(|s| -kt * s), spring)
                }
                TangentialSpring::Incremental => {
                    let force = [0, 1, 2].map(|k| turned[k] - kt * slip[k]);
                    (force, force)
                }
            };
            let mut force = [0.0; 3];
            for k in 0..3 {
                force[k] = elastic[k] - gt * vt[k];
            }
            let magnitude = dot(force, force).sqrt();
            let cap = self.friction * normal;
            if magnitude > cap {
                sliding += 1;
                // atan2(|f × s|, −f · s): accurate at small angles, where acos is not.
                let cross = [
                    force[1] * slip[2] - force[2] * slip[1],
                    force[2] * slip[0] - force[0] * slip[2],
                    force[0] * slip[1] - force[1] * slip[0],
                ];
                if magnitude > 0.0 && dot(slip, slip) > 0.0 {
                    let angle = dot(cross, cross).sqrt().atan2(-dot(force, slip));
                    misalignment = misalignment.max(angle);
                }
                let scale = if magnitude > 0.0 { cap / magnitude } else { 0.0 };
                for k in 0..3 {
                    force[k] *= scale;
                    // The spring alone then holds the capped force.
                    held[k] = match self.spring {
                        TangentialSpring::Total => -force[k] / kt,
                        TangentialSpring::Incremental => force[k],
                    };
                }
            }
            next.history[c] = held;
            // Force on the sphere at +l; σ = (1/V) Σ f ⊗ l, V = a_x a_y h per sphere.
            for k in 0..3 {
                stress[k] += (normal * n[k] + force[k]) * l[k];
            }
        }
        let volume = spacing[0] * spacing[1] * spacing[2];
        (
            next,
            Response {
                stress: stress.map(|s| s / volume),
                sliding,
                touching,
                misalignment,
            },
        )
    }
}

/// The stress conditions of a test (the axial strain is imposed, the lateral spacings solved).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Conditions {
    /// σxx = σyy = p0.
    Axisymmetric,
    /// ε_yy = 0, σxx = p0.
    PlaneStrain,
    /// σxx = p0 and (σyy − σxx) = b (σzz − σxx).
    TrueTriaxial(f64),
}

/// One point of a stress path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub axial_strain: f64,
    pub state: State,
    pub response: Response,
}

/// The ideal test: from the isotropic state at p0, compress along z at `rate` (1/s; ∞ for the
/// rate-independent path, which an undamped law always follows) in increments of `increment` of axial strain up to `strain`, solving
/// the lateral spacings for the conditions at every increment (Newton's method on the
/// increment's stresses). Returns the path, one point per increment.
pub fn stress_path(
    lattice: &Lattice,
    p0: f64,
    conditions: Conditions,
    rate: f64,
    strain: f64,
    increment: f64,
) -> Result<Vec<PathPoint>, String> {
    stress_path_until(lattice, p0, conditions, rate, strain, increment, 0, f64::INFINITY)
}

/// `stress_path`'s increments, stopped after the first point beyond the axial strain `until`.
/// With `ramp` > 0 the increments rise as a run's loading does, the k-th (from 1) being
/// `increment` × min(k / ramp, 1), up to beyond `strain`: an incremental spring's path depends
/// on the steps it took (at first order), and a run's first steps are the ramp's.
#[allow(clippy::too_many_arguments)]
pub fn stress_path_until(
    lattice: &Lattice,
    p0: f64,
    conditions: Conditions,
    rate: f64,
    strain: f64,
    increment: f64,
    ramp: usize,
    until: f64,
) -> Result<Vec<PathPoint>, String> {
    let start = lattice.isotropic(p0);
    let (_, first) = lattice.advance(&start, start.spacing, [0.0; 3]);
    let h0 = start.spacing[2];
    let steps = (strain / increment).ceil() as usize;
    // Each increment's axial strain at its end, and its strain.
    let increments: Vec<(f64, f64)> = if ramp == 0 {
        (1..=steps)
            .map(|i| (strain * i as f64 / steps as f64, strain / steps as f64))
            .collect()
    } else {
        let mut v: Vec<(f64, f64)> = Vec::new();
        let mut e = 0.0;
        while e < strain {
            let step = increment * ((v.len() + 1) as f64 / ramp as f64).min(1.0);
            let last = e;
            e += step;
            v.push((e, e - last));
        }
        v
    };
    let mut path = vec![PathPoint {
        axial_strain: 0.0,
        state: start,
        response: first,
    }];
    let mut state = start;
    let mut lateral = [start.spacing[0], start.spacing[1]];
    let mut previous = lateral;
    let mut jacobian: Option<[[f64; 2]; 2]> = None;
    // What the spacings resolve of the stress: σ ∝ δ^(3/2), δ = d − l.
    let resolution = 16.0 * f64::EPSILON * lattice.diameter / (lattice.diameter - start.spacing[0]);
    for &(eps, step) in &increments {
        // The run's time step: through its ramp the rate rises, not the step (the rates reach
        // only the viscous terms).
        let dt = if !rate.is_finite() {
            f64::INFINITY
        } else if ramp > 0 {
            increment / rate
        } else {
            step / rate
        };
        let h = h0 * (1.0 - eps);
        let residual = |x: [f64; 2]| -> ([f64; 2], State, Response) {
            let spacing = match conditions {
                Conditions::PlaneStrain => [x[0], start.spacing[1], h],
                _ => [x[0], x[1], h],
            };
            let rates = [0, 1, 2].map(|k| (spacing[k] / state.spacing[k] - 1.0) / dt);
            let (next, r) = lattice.advance(&state, spacing, rates);
            let [sx, sy, sz] = r.stress;
            let second = match conditions {
                Conditions::Axisymmetric => (sy - p0) / p0,
                Conditions::PlaneStrain => x[1] - start.spacing[1],
                Conditions::TrueTriaxial(b) => (sy - sx - b * (sz - sx)) / p0,
            };
            ([(sx - p0) / p0, second], next, r)
        };
        // Newton on the two lateral spacings from the path's linear extrapolation, with the
        // Jacobian (central differences) of an earlier increment while it still converges, a
        // fresh one when the residual stops shrinking fourfold (the onset of sliding). The
        // spacings resolve the overlap to δ/d ulps only, so it stops when a step no longer moves
        // them.
        let scale = lattice.diameter * 1e-9;
        let mut x = [0, 1].map(|k| 2.0 * lateral[k] - previous[k]);
        let mut best: Option<(f64, State, Response)> = None;
        let mut last_size = f64::INFINITY;
        let mut fresh = false;
        for _ in 0..50 {
            let (r, next, resp) = residual(x);
            let size = r[0].abs().max(r[1].abs());
            if best.as_ref().is_none_or(|b| size < b.0) {
                best = Some((size, next, resp));
            }
            if size == 0.0 {
                break;
            }
            if jacobian.is_none() || (!fresh && size > 0.25 * last_size) {
                let mut j = [[0.0; 2]; 2];
                for k in 0..2 {
                    let (mut up, mut down) = (x, x);
                    up[k] += scale;
                    down[k] -= scale;
                    let (ru, _, _) = residual(up);
                    let (rd, _, _) = residual(down);
                    for row in 0..2 {
                        j[row][k] = (ru[row] - rd[row]) / (2.0 * scale);
                    }
                }
                jacobian = Some(j);
                fresh = true;
            }
            last_size = size;
            let j = jacobian.expect("set above");
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det == 0.0 || !det.is_finite() {
                return Err(format!("the lattice has no stiffness left at ε = {eps:e}"));
            }
            let dx = [
                (j[1][1] * r[0] - j[0][1] * r[1]) / det,
                (j[0][0] * r[1] - j[1][0] * r[0]) / det,
            ];
            x[0] -= dx[0];
            x[1] -= dx[1];
            if dx[0].abs().max(dx[1].abs()) < 4.0 * f64::EPSILON * lattice.diameter {
                break;
            }
        }
        let Some((size, next, response)) = best else {
            unreachable!("one iteration at least")
        };
        // The dashpots make the stress follow the spacings through the rate as well: what the
        // spacings resolve is then what the Jacobian says (the elastic estimate above, without).
        let resolved = jacobian.map_or(0.0, |j| {
            16.0 * f64::EPSILON * lattice.diameter * j.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
        });
        if size > resolution.max(resolved).max(1e-9) {
            return Err(format!(
                "the stress conditions cannot be met at ε = {eps:e} (residual {size:.1e} of p0)"
            ));
        }
        state = next;
        previous = lateral;
        lateral = [state.spacing[0], state.spacing[1]];
        path.push(PathPoint {
            axial_strain: eps,
            state,
            response,
        });
        if eps > until {
            break;
        }
    }
    Ok(path)
}

/// The lattice driven through given spacings (a run's recorded cell, sample by sample) at the
/// recorded stretching rates, interval i (from sample i − 1) cut into `substeps[i]` parts: the stresses the contact
/// law gives on that path, from `start`'s tangential displacements.
///
/// The friction's history depends on the path's shape, not only on its ends: between samples the
/// layer spacing moves linearly and the in-layer spacings follow, as functions of it, the cubic
/// with the recorded slopes at both ends (`slopes`), or where the rates do not give them the
/// cubic through the four nearest samples (chords instead cost 2e-6 of p0 at 10 steps per
/// sample, 2e-4 at 100, in plane strain). The end slopes keep a corner in one interval out of
/// its neighbours', which the four-sample cubic bends. An interval marked in `kinked` (the
/// contacts' state changed in it) is followed along the tangents at its ends, see `tangents`.
pub fn strain_path(
    lattice: &Lattice,
    start: &State,
    spacings: &[[f64; 3]],
    rates: &[[f64; 3]],
    kinked: &[bool],
    substeps: &[usize],
) -> Vec<Response> {
    let mut state = State {
        spacing: spacings.first().copied().unwrap_or(start.spacing),
        ..*start
    };
    let mut out = Vec::with_capacity(spacings.len());
    let (_, first) = lattice.advance(&state, state.spacing, rates.first().copied().unwrap_or([0.0; 3]));
    out.push(first);
    let n = spacings.len();
    for i in 1..n {
        let (a, b) = (spacings[i - 1], spacings[i]);
        let (ra, rb) = (rates[i - 1], rates[i]);
        let lo = stencil(spacings, i, lattice.spring);
        let near: Vec<[f64; 3]> = spacings[lo..(lo + 4).min(n)].to_vec();
        let corners = [0, 1].map(|k| {
            kinked
                .get(i)
                .copied()
                .unwrap_or(false)
                .then(|| tangents(a, b, ra, rb, k))
                .flatten()
        });
        let mut response = first;
        let substeps = substeps.get(i).copied().unwrap_or(1).max(1);
        for s in 1..=substeps {
            let f = s as f64 / substeps as f64;
            let h = a[2] + (b[2] - a[2]) * f;
            let lateral = |k: usize| -> f64 {
                if s == substeps {
                    return b[k];
                }
                if let Some(corner) = corners[k] {
                    return corner.at(h);
                }
                if let Some([ma, mb]) = slopes(a, b, ra, rb, k) {
                    let d = b[2] - a[2];
                    let t = (h - a[2]) / d;
                    let (t2, t3) = (t * t, t * t * t);
                    return (2.0 * t3 - 3.0 * t2 + 1.0) * a[k]
                        + (t3 - 2.0 * t2 + t) * d * ma
                        + (-2.0 * t3 + 3.0 * t2) * b[k]
                        + (t3 - t2) * d * mb;
                }
                if near.len() < 4 || near.windows(2).any(|w| w[0][2] == w[1][2]) {
                    return a[k] + (b[k] - a[k]) * f;
                }
                // Lagrange's cubic in h through the four samples.
                (0..4)
                    .map(|j| {
                        let weight: f64 = (0..4)
                            .filter(|&m| m != j)
                            .map(|m| (h - near[m][2]) / (near[j][2] - near[m][2]))
                            .product();
                        weight * near[j][k]
                    })
                    .sum()
            };
            let at = [lateral(0), lateral(1), h];
            let rate = [0, 1, 2].map(|k| match corners.get(k).copied().flatten() {
                Some(corner) if corner.before(h) => ra[k],
                Some(_) => rb[k],
                None => ra[k] + (rb[k] - ra[k]) * f,
            });
            let (next, r) = lattice.advance(&state, at, rate);
            state = next;
            response = r;
        }
        out.push(response);
    }
    out
}

/// An in-layer spacing's path through an interval as the two lines along its ends' recorded
/// slopes, meeting inside it.
#[derive(Clone, Copy, Debug)]
struct Corner {
    /// Layer spacing at the start, at the corner, and the slopes ds/dh before and after it.
    start: f64,
    at: f64,
    value: f64,
    before: f64,
    after: f64,
}

impl Corner {
    fn before(&self, h: f64) -> bool {
        (h - self.at) * (self.start - self.at) > 0.0
    }

    fn at(&self, h: f64) -> f64 {
        let slope = if self.before(h) { self.before } else { self.after };
        self.value + slope * (h - self.at)
    }
}

/// Where the contacts start or stop sliding between two samples the servo answers within a few
/// steps, and the in-layer spacings turn there: a corner no cubic through the samples follows,
/// which bends the stuck contacts' tangential history (a true-triaxial run with b = 0.9, μ =
/// 0.05, 500 steps per sample: 1.6e-4 of p0 off at the first sliding sample with the cubic). The
/// recorded rates give each end's slope, ds_k/dh = s_k ε̇_k / (h ε̇_z), and the two tangents meet
/// where the ends' values put the turn. `None` (the cubic then) where the layer's rates are not
/// both recorded and comparable, or the tangents do not meet inside the interval.
fn tangents(a: [f64; 3], b: [f64; 3], ra: [f64; 3], rb: [f64; 3], k: usize) -> Option<Corner> {
    let [before, after] = slopes(a, b, ra, rb, k)?;
    if before == after {
        return None;
    }
    let at = (b[k] - a[k] + before * a[2] - after * b[2]) / (before - after);
    let inside = (at - a[2]) * (b[2] - at) > 0.0;
    inside.then(|| Corner {
        start: a[2],
        at,
        value: a[k] + before * (at - a[2]),
        before,
        after,
    })
}

/// ds_k/dh at the two ends of an interval from the recorded rates, `None` where the layer's rates
/// are not both recorded and comparable (a sample of the loading ramp's start has no layer rate
/// to take a slope from).
fn slopes(a: [f64; 3], b: [f64; 3], ra: [f64; 3], rb: [f64; 3], k: usize) -> Option<[f64; 2]> {
    let (rza, rzb) = (ra[2], rb[2]);
    if rza * rzb <= 0.0 || !(0.5..=2.0).contains(&(rza / rzb)) || a[2] == b[2] {
        return None;
    }
    let m = [a[k] * ra[k] / (a[2] * rza), b[k] * rb[k] / (b[2] * rzb)];
    m.iter().all(|m| m.is_finite()).then_some(m)
}

/// The first of the four samples whose cubic interpolates the interval [i − 1, i] of
/// `strain_path`: centred, shifted inward at the ends. With the incremental spring, the stencil one
/// sample either way where its third difference is under a quarter of the centred one's: a kink in
/// the lateral path (the servo's answer to the onset of sliding) bends a cubic through it, and that
/// spring's stuck force depends on the path, not only on its ends. The total spring's stuck force
/// does not, and where its contacts slide the centred cubic follows the friction's turn better
/// (Barreto's b = 0.1, μ = 0.1 run: 7.5e-5 of p0 with the shifted stencils, beyond its 5.6e-5
/// bound).
fn stencil(spacings: &[[f64; 3]], i: usize, spring: TangentialSpring) -> usize {
    let n = spacings.len();
    let centred = (i as isize - 2).clamp(0, n.saturating_sub(4) as isize) as usize;
    if spring == TangentialSpring::Total {
        return centred;
    }
    let limit = 0.25 * third_difference(&spacings[centred..(centred + 4).min(n)]);
    // Stencils holding samples i − 1 and i, within the samples.
    [centred.checked_sub(1), Some(centred + 1)]
        .into_iter()
        .flatten()
        .filter(|&lo| lo < i && lo + 3 >= i && lo + 4 <= n)
        .map(|lo| (third_difference(&spacings[lo..lo + 4]), lo))
        .filter(|&(d, _)| d < limit)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(centred, |(_, lo)| lo)
}

/// |Δ³| of the in-layer spacings as functions of the layer spacing over four samples, summed over
/// the two (infinite for fewer samples or repeated layer spacings: never the better stencil).
fn third_difference(near: &[[f64; 3]]) -> f64 {
    if near.len() < 4 || near.windows(2).any(|w| w[0][2] == w[1][2]) {
        return f64::INFINITY;
    }
    let h: Vec<f64> = near.iter().map(|p| p[2]).collect();
    (0..2)
        .map(|k| {
            let mut d: Vec<f64> = near.iter().map(|p| p[k]).collect();
            for order in 1..4 {
                d = (0..d.len() - 1)
                    .map(|j| (d[j + 1] - d[j]) / (h[j + order] - h[j]))
                    .collect();
            }
            d[0].abs()
        })
        .sum()
}

impl PathPoint {
    /// σzz/σxx.
    pub fn ratio(&self) -> f64 {
        self.response.stress[2] / self.response.stress[0]
    }
}

/// The point of a path with the largest σzz/σxx.
pub fn peak(path: &[PathPoint]) -> Option<&PathPoint> {
    path.iter().max_by(|a, b| a.ratio().total_cmp(&b.ratio()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::thornton;

    fn knight(mu: f64) -> Lattice {
        // Knight's material: G = 29.2 GPa, ν = 0.2, d = 2 m, ρ = 1e4 (effective moduli of a pair).
        let (g, nu) = (2.92e10, 0.2);
        let e = 2.0 * g * (1.0 + nu);
        let d: f64 = 2.0;
        Lattice {
            diameter: d,
            e_star: e / (2.0 * (1.0 - nu * nu)),
            g_star: g / (2.0 * (2.0 - nu)),
            beta: 0.0,
            mass: 1e4 * std::f64::consts::PI * d.powi(3) / 6.0,
            friction: mu,
            spring: TangentialSpring::Total,
        }
    }

    #[test]
    fn the_isotropic_state_carries_p0_on_every_axis() {
        let lattice = knight(0.3);
        let s = lattice.isotropic(1e5);
        let (_, r) = lattice.advance(&s, s.spacing, [0.0; 3]);
        for k in 0..3 {
            assert!((r.stress[k] / 1e5 - 1.0).abs() < 1e-12, "{:?}", r.stress);
        }
        assert_eq!((r.touching, r.sliding), (6, 0));
    }

    #[test]
    fn the_axisymmetric_peak_tends_to_thorntons_as_the_overlap_vanishes() {
        // The peak is the deformed cell's value to round-off at every stress, and Thornton's rigid
        // value as δ/d ∝ p0^(2/3) → 0: a tenth of p0 takes a 4.64th of the deviation.
        for mu in [0.1, 0.3, 0.5] {
            let lattice = knight(mu);
            let mut last = f64::NAN;
            for p0 in [1e5, 1e4, 1e3, 1e2] {
                // The strain to the peak scales with the overlap too.
                let strain = 4e-3 * (p0 / 1e5f64).powf(2.0 / 3.0);
                let path = stress_path(
                    &lattice,
                    p0,
                    Conditions::Axisymmetric,
                    f64::INFINITY,
                    strain,
                    strain / 4000.0,
                )
                .unwrap();
                let top = peak(&path).unwrap();
                let [ax, ay, h] = top.state.spacing;
                let corrected =
                    thornton::axisymmetric_ratio_at_angle(mu, thornton::interlayer_angle(ax, ay, h));
                assert!(
                    (top.ratio() / corrected - 1.0).abs() < 1e-9,
                    "μ = {mu}, p0 = {p0}: {} vs {corrected}",
                    top.ratio()
                );
                let deviation = 1.0 - top.ratio() / thornton::axisymmetric_ratio(mu);
                if last.is_finite() {
                    let fall = last / deviation;
                    assert!(
                        (fall / 10f64.powf(2.0 / 3.0) - 1.0).abs() < 0.02,
                        "μ = {mu}, p0 = {p0}: {fall}"
                    );
                }
                last = deviation;
            }
            assert!(last > 0.0 && last < 5e-5, "μ = {mu}: {last}");
        }
    }

    #[test]
    fn the_incremental_spring_parts_from_the_total_before_the_peak_and_meets_it_there() {
        // Before the peak the inter-layer contacts stick while their overlaps grow: the total
        // spring re-scales its whole displacement by the stiffer kt, the incremental one only the
        // newest increments, so its stress ratio lags. Axisymmetric, every contact slides at the
        // peak at μ Fn whatever the spring held: the peaks are one.
        let path = |spring| {
            let lattice = Lattice {
                spring,
                ..knight(0.6)
            };
            stress_path(&lattice, 1e5, Conditions::Axisymmetric, f64::INFINITY, 6e-3, 2e-6).unwrap()
        };
        let (total, incremental) = (path(TangentialSpring::Total), path(TangentialSpring::Incremental));
        let (pt, pi) = (peak(&total).unwrap(), peak(&incremental).unwrap());
        assert!(
            (pi.ratio() / pt.ratio() - 1.0).abs() < 1e-9,
            "{} {}",
            pi.ratio(),
            pt.ratio()
        );
        let before = total
            .iter()
            .zip(&incremental)
            .take_while(|(t, _)| t.axial_strain < 0.5 * pt.axial_strain)
            .map(|(t, i)| 1.0 - i.ratio() / t.ratio())
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(before > 1e-2 && before < 0.2, "{before}");
    }

    #[test]
    fn a_loading_ramp_moves_only_the_incremental_spring_s_stuck_path() {
        // Stuck everywhere (early in the path), the total spring's force depends on the ends
        // alone: ramped or not, the same stress at the same strain. The incremental spring sums
        // kt(δ) over the steps taken, so the ramp's smaller first steps change its path.
        let path = |spring, ramp| {
            let lattice = Lattice {
                spring,
                ..knight(0.6)
            };
            let conditions = Conditions::Axisymmetric;
            stress_path_until(
                &lattice,
                1e5,
                conditions,
                f64::INFINITY,
                5e-5,
                1e-7,
                ramp,
                f64::INFINITY,
            )
            .unwrap()
        };
        // The ramped path's ratio at the plain path's last strain (linear between its increments,
        // which costs 2e-8 here), over the plain one's.
        let moved = |spring| {
            let (plain, ramped) = (path(spring, 0), path(spring, 100));
            let end = plain.last().unwrap();
            assert_eq!(end.response.sliding, 0);
            let k = ramped.partition_point(|p| p.axial_strain <= end.axial_strain);
            let (a, b) = (&ramped[k - 1], &ramped[k]);
            let f = (end.axial_strain - a.axial_strain) / (b.axial_strain - a.axial_strain);
            (a.ratio() + (b.ratio() - a.ratio()) * f) / end.ratio() - 1.0
        };
        let (total, incremental) = (
            moved(TangentialSpring::Total),
            moved(TangentialSpring::Incremental),
        );
        assert!(total.abs() < 1e-7, "{total}");
        // 5e-7 measured.
        assert!(incremental.abs() > 3e-7, "{incremental}");
    }

    #[test]
    fn the_path_converges_at_first_order_in_the_increment() {
        // Where the friction turns into a new sliding direction (plane strain), the incremental
        // law lags the continuous one by about half an increment's slip: halving the increment
        // halves the error, which Richardson's 2 f(h/2) − f(h) removes.
        let lattice = knight(0.25);
        let at = |inc: f64| {
            let path = stress_path(&lattice, 1e5, Conditions::PlaneStrain, f64::INFINITY, 1e-3, inc).unwrap();
            let top = peak(&path).unwrap();
            top.ratio()
        };
        let (f1, f2, f4) = (at(4e-7), at(2e-7), at(1e-7));
        let ratio = (f2 - f1) / (f4 - f2);
        assert!((ratio - 2.0).abs() < 0.1, "{f1} {f2} {f4}: {ratio}");
        assert!(f4 - f2 > 0.0 && (f4 - f2) < 1e-5 * f4);
    }

    #[test]
    fn the_true_triaxial_conditions_hold_and_b_zero_is_axisymmetric() {
        let lattice = knight(0.3);
        let axi = stress_path(&lattice, 1e5, Conditions::Axisymmetric, f64::INFINITY, 1e-3, 1e-6).unwrap();
        let tt = stress_path(
            &lattice,
            1e5,
            Conditions::TrueTriaxial(0.0),
            f64::INFINITY,
            1e-3,
            1e-6,
        )
        .unwrap();
        for (a, t) in axi.iter().zip(&tt) {
            for k in 0..3 {
                assert!(
                    (a.response.stress[k] - t.response.stress[k]).abs() < 1e-6,
                    "{a:?} {t:?}"
                );
            }
        }
        let b = stress_path(
            &lattice,
            1e5,
            Conditions::TrueTriaxial(0.5),
            f64::INFINITY,
            1e-3,
            1e-6,
        )
        .unwrap();
        for p in &b[1..] {
            let [sx, sy, sz] = p.response.stress;
            assert!(((sx - 1e5) / 1e5).abs() < 1e-10);
            // The spacings resolve the stresses to about 1e-12 of p0.
            assert!(((sy - sx) - 0.5 * (sz - sx)).abs() < 1e-10 * 1e5);
        }
    }

    #[test]
    fn the_tangents_at_an_intervals_ends_find_its_corner() {
        // s(h) turns at h = 0.9996 from slope 0.2 to −0.5 (h falls from 1 to 0.9990).
        let (turn, m1, m2) = (0.9996, 0.2, -0.5);
        let s = |h: f64| {
            if h > turn {
                1.0 + m1 * (h - 1.0)
            } else {
                1.0 + m1 * (turn - 1.0) + m2 * (h - turn)
            }
        };
        let (ha, hb, rz) = (1.0, 0.999, -0.03);
        // ε̇_k = (ds/dh) h ε̇_z / s at each end.
        let a = [s(ha), s(ha), ha];
        let b = [s(hb), s(hb), hb];
        let ra = [m1 * ha * rz / a[0], m1 * ha * rz / a[1], rz];
        let rb = [m2 * hb * rz / b[0], m2 * hb * rz / b[1], rz];
        let corner = tangents(a, b, ra, rb, 0).expect("the tangents meet inside");
        assert!((corner.at - turn).abs() < 1e-12, "{corner:?}");
        for h in [0.9999, 0.9997, 0.9995, 0.9991] {
            assert!((corner.at(h) - s(h)).abs() < 1e-12, "{h}");
        }
        // Parallel tangents, or a ramp's first sample without a layer rate: no corner.
        assert!(tangents(a, b, ra, ra, 0).is_none());
        assert!(tangents(a, b, [0.0; 3], rb, 0).is_none());
    }

    #[test]
    fn a_strain_path_through_the_stress_paths_spacings_gives_its_stresses() {
        let lattice = knight(0.3);
        let path = stress_path(&lattice, 1e5, Conditions::PlaneStrain, f64::INFINITY, 2e-3, 1e-6).unwrap();
        let spacings: Vec<[f64; 3]> = path.iter().map(|p| p.state.spacing).collect();
        let rates = vec![[0.0; 3]; spacings.len()];
        let again = strain_path(&lattice, &path[0].state, &spacings, &rates, &[], &[]);
        for (p, r) in path.iter().zip(&again) {
            for k in 0..3 {
                assert!((p.response.stress[k] - r.stress[k]).abs() < 1e-9 * 1e5);
            }
        }
    }
}
