//! Closed forms of single-particle impacts, the contact-law checks a DEM suite runs before any
//! assembly (LAMMPS `unittest/granular`, MFiX-DEM DEM01–06, Chung & Ooi 2011): Hertz's elastic
//! impact, the linear spring–dashpot's duration and restitution (with the tensile force clamped at
//! zero, as DEM codes do, and without), an oblique impact in gross sliding, and a sliding sphere's
//! slip-to-roll transition.

/// ∫₀¹ (1 − x^{5/2})^{-1/2} dx = (2/5) B(2/5, 1/2): Hertz's contact lasts twice this times δ_max/v.
pub const HERTZ_DURATION_INTEGRAL: f64 = 1.471_637_592_162_352;

/// A normal elastic Hertz impact at speed `speed` (m/s) of effective mass `mass` (kg), effective
/// radius `radius` (m) and effective modulus `modulus` E* (Pa); F = (4/3) E* √R* δ^{3/2}.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzImpact {
    pub mass: f64,
    pub radius: f64,
    pub modulus: f64,
    pub speed: f64,
}

impl HertzImpact {
    /// δ_max from ½ m* v² = (8/15) E* √R* δ_max^{5/2}.
    pub fn max_overlap(&self) -> f64 {
        (15.0 * self.mass * self.speed * self.speed / (16.0 * self.modulus * self.radius.sqrt())).powf(0.4)
    }

    pub fn peak_force(&self) -> f64 {
        4.0 / 3.0 * self.modulus * self.radius.sqrt() * self.max_overlap().powf(1.5)
    }

    /// 2 δ_max/v ∫₀¹ (1 − x^{5/2})^{-1/2} dx = 2.94327 δ_max/v, which is the textbook
    /// 2.87 (m*²/(R* E*² v))^{1/5}.
    pub fn duration(&self) -> f64 {
        2.0 * HERTZ_DURATION_INTEGRAL * self.max_overlap() / self.speed
    }
}

/// A normal impact on a linear spring (k) and dashpot of damping ratio ζ = c / (2 √(k m*)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearImpact {
    pub mass: f64,
    pub stiffness: f64,
    pub damping_ratio: f64,
}

impl LinearImpact {
    fn natural(&self) -> f64 {
        (self.stiffness / self.mass).sqrt()
    }

    fn damped(&self) -> f64 {
        self.natural() * (1.0 - self.damping_ratio * self.damping_ratio).sqrt()
    }

    /// The damping ratio whose contact, force allowed to pull, rebounds at `restitution`.
    pub fn damping_for(restitution: f64) -> f64 {
        let l = restitution.ln();
        -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
    }

    /// With the force allowed to pull: contact until δ returns to 0, after π/ω_d, at
    /// e = exp(−ζπ/√(1 − ζ²)) (the nominal restitution).
    pub fn nominal_duration(&self) -> f64 {
        std::f64::consts::PI / self.damped()
    }

    pub fn nominal_restitution(&self) -> f64 {
        let z = self.damping_ratio;
        (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp()
    }

    /// With the force clamped at zero (k δ + c δ̇ ≥ 0): the force vanishes while δ > 0, at
    /// tan ω_d t = −2ζ√(1 − ζ²)/(1 − 2ζ²), and the body leaves with the speed it has then.
    pub fn clamped_duration(&self) -> f64 {
        let z = self.damping_ratio;
        (std::f64::consts::PI - (2.0 * z * (1.0 - z * z).sqrt()).atan2(1.0 - 2.0 * z * z)) / self.damped()
    }

    /// −δ̇/v at the clamped separation: above the nominal restitution for any ζ > 0 (0.550 at a
    /// nominal 0.5).
    pub fn clamped_restitution(&self) -> f64 {
        let (z, w0, wd) = (self.damping_ratio, self.natural(), self.damped());
        let t = self.clamped_duration();
        -(-z * w0 * t).exp() * ((wd * t).cos() - z * w0 / wd * (wd * t).sin())
    }
}

/// A sphere's rebound from a rigid wall in gross sliding (the friction at μ N throughout), rigid
/// impulse theory: tangential velocity `vx` of the centre, normal approach speed `vz` > 0, spin
/// `spin` (rad/s, positive when its contact point moves with +x, ω r adding to vx), radius `r`,
/// normal restitution `e`, friction `mu`, moment of inertia k m r² (k = 2/5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObliqueImpact {
    pub vx: f64,
    pub vz: f64,
    pub spin: f64,
    pub radius: f64,
    pub restitution: f64,
    pub friction: f64,
    pub inertia_factor: f64,
}

/// Velocities after an impact: tangential, normal (away from the wall), spin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rebound {
    pub vx: f64,
    pub vz: f64,
    pub spin: f64,
}

impl ObliqueImpact {
    /// The contact point's initial slip velocity, vx + ω r.
    fn slip(&self) -> f64 {
        self.vx + self.spin * self.radius
    }

    /// Whether the contact slides throughout: the friction impulse μ(1 + e) m vz cannot stop its
    /// slip, |vx + ω r| > (1 + 1/k) μ (1 + e) vz (7/2 μ (1 + e) vz for a solid sphere).
    pub fn slides_throughout(&self) -> bool {
        self.slip().abs()
            > (1.0 + 1.0 / self.inertia_factor) * self.friction * (1.0 + self.restitution) * self.vz
    }

    /// v_z' = e v_z, v_x' = v_x ∓ μ (1 + e) v_z, ω' = ω ∓ μ (1 + e) v_z / (k r), the friction
    /// against the slip; where the slip stops first (no gross sliding) it leaves with none,
    /// v_x' + ω' r = 0 (v_x' = v_x / (1 + k) from no spin: 5/7 for a solid sphere).
    pub fn rebound(&self) -> Rebound {
        let k = self.inertia_factor;
        let vz = self.restitution * self.vz;
        if self.slides_throughout() {
            let impulse = self.friction * (1.0 + self.restitution) * self.vz * self.slip().signum();
            Rebound {
                vx: self.vx - impulse,
                vz,
                spin: self.spin - impulse / (k * self.radius),
            }
        } else {
            // The friction impulse J that stops the slip: J/m (1 + 1/k) = vx + ω r.
            let j = self.slip() * k / (1.0 + k);
            Rebound {
                vx: self.vx - j,
                vz,
                spin: self.spin - j / (k * self.radius),
            }
        }
    }
}

/// A sphere launched sliding on a horizontal plane at speed `speed` and spin `spin` (positive
/// rolling forward, ω r adding against the slip), under gravity `g` with friction `mu`: sliding
/// friction μ m g slows it and spins it up until it rolls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipToRoll {
    pub speed: f64,
    pub spin: f64,
    pub radius: f64,
    pub friction: f64,
    pub gravity: f64,
    pub inertia_factor: f64,
    /// The tangential spring the friction builds up in (`None`: rigid, the full μ M g at once).
    pub start_up: Option<StartUp>,
}

/// The stuck tangential contact a sliding sphere starts from: F = k_t ξ + γ_t ξ̇ with ξ̇ the slip,
/// until F reaches μ M g.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartUp {
    /// k_t (N/m) and γ_t (N s/m) at the resting overlap.
    pub stiffness: f64,
    pub damping: f64,
    /// The sphere's mass (kg).
    pub mass: f64,
}

impl SlipToRoll {
    /// The slip s = u − ω r falls at μ g (1 + 1/k) once the friction is at its cap:
    /// s₀ / (μ g (1 + 1/k)), 2 u₀/(7 μ g) for a solid sphere launched without spin, when the cap is
    /// there at once. A spring first holds the slip as a damped oscillator of mass M/(1 + 1/k),
    /// M' s̈ = −(k_t ξ + γ_t ṡ), until its force reaches μ M g at t_c; the slip then falls linearly
    /// and ends at t_c + M' s(t_c)/(μ M g) (at the first zero of s if the spring stops it first).
    /// Soft contacts at low speed slide measurably longer: 1.4 % at 0.05 m/s on E = 10 MPa.
    pub fn slip_time(&self) -> f64 {
        let rigid = self.rigid_slip_time();
        let Some(spring) = self.start_up else {
            return rigid;
        };
        let s0 = (self.speed - self.spin * self.radius).abs();
        let cap = self.friction * spring.mass * self.gravity;
        let (k, c) = (spring.stiffness, spring.damping);
        let mass = spring.mass / (1.0 + 1.0 / self.inertia_factor);
        if !(k.is_finite() && k > 0.0) || c * s0 >= cap || s0 == 0.0 {
            return rigid;
        }
        // (ξ, s) over a step, s the slip.
        let step = |state: (f64, f64), h: f64| rk4(&|x, v| -(k * x + c * v) / mass, state, h);
        // Where the stick ends: the force at the cap, or the slip gone (within the round-off that
        // `measure_rolling` reads as rolling; an overdamped spring never quite stops it).
        let ended = |(x, v): (f64, f64)| k * x + c * v >= cap || v <= 1e-9 * s0;
        let scale = (mass / k)
            .sqrt()
            .min(if c > 0.0 { mass / c } else { f64::INFINITY });
        let h = scale / 4096.0;
        let (mut t, mut state) = (0.0, (0.0, s0));
        for _ in 0..100_000_000u64 {
            let next = step(state, h);
            if ended(next) {
                break;
            }
            (state, t) = (next, t + h);
        }
        // The end within the last step, by bisection on its length.
        let (mut lo, mut hi) = (0.0, h);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if ended(step(state, mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let (x, v) = step(state, hi);
        if k * x + c * v >= cap && v > 0.0 {
            t + hi + mass * v / cap
        } else {
            t + hi
        }
    }

    /// `slip_time` with the cap there at once.
    pub fn rigid_slip_time(&self) -> f64 {
        let slip = self.speed - self.spin * self.radius;
        slip.abs() / (self.friction * self.gravity * (1.0 + 1.0 / self.inertia_factor))
    }

    /// The rolling speed, u₀ − μ g t_s with the friction against the slip and t_s the rigid slip
    /// time (5 u₀ / 7 from rest): the friction's impulse M' s₀ ends the slip whatever the spring.
    pub fn rolling_speed(&self) -> f64 {
        let slip = self.speed - self.spin * self.radius;
        self.speed - slip.signum() * self.friction * self.gravity * self.rigid_slip_time()
    }
}

/// A normal Hertz impact with the Hertz–Mindlin dashpot c = d √(S_n m*), S_n = 2 E* √(R* δ), the
/// force clamped at zero (as `engine::HertzMindlin` has it). Scaled by the elastic impact's δ_max
/// and by δ_max/v, the motion depends on d alone:
/// x'' = −(5/4) x^{3/2} − d √(15/8) x^{1/4} x', x(0) = 0, x'(0) = 1,
/// so the restitution is the same at every speed, mass, radius and modulus. There is no closed form
/// for d > 0; this integrates it to round-off (RK4, steps shrinking with x near the start, where
/// x^{1/4} is not smooth, and the separation located by bisecting the last step).
#[derive(Clone, Debug, PartialEq)]
pub struct ScaledHertzImpact {
    /// −x' at separation.
    pub restitution: f64,
    /// s at separation, in units of δ_max/v.
    pub duration: f64,
    /// Largest x, in units of δ_max.
    pub max_overlap: f64,
    /// Largest force, in units of (4/3) E* √R* δ_max^{3/2}.
    pub peak_force: f64,
    /// (s, x, force) at the integration's steps, for figures.
    pub curve: Vec<(f64, f64, f64)>,
}

/// The √(15/8) of the scaled dashpot.
const SCALED_DASHPOT: f64 = 1.369_306_393_762_915_3;

fn scaled_force(d: f64, x: f64, xdot: f64) -> f64 {
    let x = x.max(0.0);
    1.25 * x.powf(1.5) + d * SCALED_DASHPOT * x.powf(0.25) * xdot
}

fn rk4_scaled(d: f64, state: (f64, f64), h: f64) -> (f64, f64) {
    rk4(&|x, v| -scaled_force(d, x, v).max(0.0), state, h)
}

/// One step of classical RK4 for x'' = a(x, x').
fn rk4(a: &dyn Fn(f64, f64) -> f64, (x, v): (f64, f64), h: f64) -> (f64, f64) {
    let (k1x, k1v) = (v, a(x, v));
    let (k2x, k2v) = (v + 0.5 * h * k1v, a(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
    let (k3x, k3v) = (v + 0.5 * h * k2v, a(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
    let (k4x, k4v) = (v + h * k3v, a(x + h * k3x, v + h * k3v));
    (
        x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
        v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
    )
}

/// Whether the contact has ended at (x, x'): the overlap is gone or the force would pull.
fn separated(d: f64, (x, v): (f64, f64)) -> bool {
    x <= 0.0 || (v < 0.0 && scaled_force(d, x, v) <= 0.0)
}

/// The scaled impact with dashpot factor `d` = −2 √(5/6) β ≥ 0; `max_step` bounds the step in s
/// (1e-4 gives the restitution to 1e-12).
pub fn scaled_hertz_impact(d: f64, max_step: f64) -> ScaledHertzImpact {
    let (mut state, mut s) = ((0.0f64, 1.0f64), 0.0f64);
    let mut out = ScaledHertzImpact {
        restitution: f64::NAN,
        duration: f64::NAN,
        max_overlap: 0.0,
        peak_force: 0.0,
        curve: vec![(0.0, 0.0, 0.0)],
    };
    // The elastic impact lasts 2.94 and a damped one less; 10 bounds both.
    while s < 10.0 {
        let h = (0.02 * s).clamp(1e-9, max_step);
        let next = rk4_scaled(d, state, h);
        if separated(d, next) && s > 0.0 {
            // Bisect the step for the separation.
            let (mut lo, mut hi) = (0.0, h);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if separated(d, rk4_scaled(d, state, mid)) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let end = rk4_scaled(d, state, hi);
            out.restitution = -end.1;
            out.duration = s + hi;
            out.curve.push((out.duration, end.0.max(0.0), 0.0));
            return out;
        }
        state = next;
        s += h;
        let f = scaled_force(d, state.0, state.1).max(0.0);
        out.max_overlap = out.max_overlap.max(state.0);
        out.peak_force = out.peak_force.max(f / 1.25);
        out.curve.push((s, state.0, f / 1.25));
    }
    out
}

/// The restitution of a Hertz–Mindlin contact with the dashpot −2 √(5/6) β √(S_n m*), force
/// clamped at zero: exactly the clamped linear dashpot's at damping ratio ζ = −β. With the time
/// change dτ = x^{1/4} ds and z = x^{5/4}, the scaled motion of [`ScaledHertzImpact`] becomes
/// z_ττ + d √(15/8) z_τ + (25/16) z = 0, a linear oscillator of ω = 5/4 and ζ = d √(15/8) / (5/2)
/// = −β, whose force vanishes where the Hertz force does and whose z_τ = (5/4) x' at both ends.
/// So the nominal e is reached only by a force allowed to pull (0.5503 at a nominal 0.5).
pub fn hertz_mindlin_restitution(beta: f64) -> f64 {
    LinearImpact {
        mass: 1.0,
        stiffness: 1.0,
        damping_ratio: -beta,
    }
    .clamped_restitution()
}

/// A sphere dropped onto a linear spring and dashpot under gravity g (MFiX-DEM DEM02), its force
/// clamped at zero. Each contact solves δ̈ + 2ζω δ̇ + ω² δ = g from δ = 0 at the approach speed, in
/// closed form, until the force k δ + c δ̇ vanishes (found by bisection on that form); between
/// contacts the flight is a parabola. Gravity during contact makes each bounce's restitution differ
/// from the gravity-free one by O(g/(ω v)), which this keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearBounce {
    pub natural: f64,
    pub damping_ratio: f64,
    pub gravity: f64,
    /// Drop height of the lowest point above the wall (m).
    pub height: f64,
}

/// One bounce: when the apex is reached (from the release) and its height above touching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Apex {
    pub time: f64,
    pub height: f64,
}

impl LinearBounce {
    /// δ and δ̇ at time t into a contact entered at speed v.
    fn contact(&self, v: f64, t: f64) -> (f64, f64) {
        let (w, z, g) = (self.natural, self.damping_ratio, self.gravity);
        let wd = w * (1.0 - z * z).sqrt();
        let (a, b) = (-g / (w * w), (v - z * w * g / (w * w)) / wd);
        let decay = (-z * w * t).exp();
        let (s, c) = (wd * t).sin_cos();
        let d = g / (w * w) + decay * (a * c + b * s);
        let dd = decay * ((-z * w) * (a * c + b * s) + wd * (b * c - a * s));
        (d, dd)
    }

    /// The largest overlap of the first contact (MFiX-DEM DEM01's free fall onto the spring), where
    /// δ̇ of the closed form turns negative.
    pub fn first_max_overlap(&self) -> f64 {
        let v = (2.0 * self.gravity * self.height).sqrt();
        let wd = self.natural * (1.0 - self.damping_ratio * self.damping_ratio).sqrt();
        let (mut lo, mut hi) = (0.0, std::f64::consts::PI / wd);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.contact(v, mid).1 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.contact(v, lo).0
    }

    /// The first `n` apexes after the release.
    pub fn apexes(&self, n: usize) -> Vec<Apex> {
        let (w, z, g) = (self.natural, self.damping_ratio, self.gravity);
        let mut out = Vec::with_capacity(n);
        let mut time = (2.0 * self.height / g).sqrt();
        let mut v = g * time;
        let wd = w * (1.0 - z * z).sqrt();
        for _ in 0..n {
            // The force k δ + c δ̇ ∝ ω² δ + 2ζω δ̇ turns from positive to zero within a period.
            let force = |t: f64| {
                let (d, dd) = self.contact(v, t);
                w * w * d + 2.0 * z * w * dd
            };
            let step = std::f64::consts::PI / wd / 256.0;
            let mut hi = step;
            while force(hi) > 0.0 && self.contact(v, hi).0 > 0.0 {
                hi += step;
            }
            let mut lo = hi - step;
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if force(mid) > 0.0 && self.contact(v, mid).0 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let (d, dd) = self.contact(v, hi);
            // It leaves at δ (below touching) going up at −δ̇.
            let up = -dd;
            time += hi + up / g;
            let height = -d + up * up / (2.0 * g);
            out.push(Apex { time, height });
            // And falls back to touching.
            v = (2.0 * g * height).sqrt();
            time += v / g;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates a normal impact (force law `f(δ, δ̇)`, clamped at zero) with small RK4 steps:
    /// contact time and rebound speed.
    fn integrate(mass: f64, speed: f64, f: impl Fn(f64, f64) -> f64, dt: f64) -> (f64, f64) {
        let acc = |d: f64, v: f64| -f(d, v).max(0.0) / mass;
        let (mut d, mut v, mut t) = (0.0f64, speed, 0.0);
        loop {
            let (k1d, k1v) = (v, acc(d, v));
            let (k2d, k2v) = (v + 0.5 * dt * k1v, acc(d + 0.5 * dt * k1d, v + 0.5 * dt * k1v));
            let (k3d, k3v) = (v + 0.5 * dt * k2v, acc(d + 0.5 * dt * k2d, v + 0.5 * dt * k2v));
            let (k4d, k4v) = (v + dt * k3v, acc(d + dt * k3d, v + dt * k3v));
            let (nd, nv) = (
                d + dt / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d),
                v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            );
            // Contact ends when the force does (clamped) or the overlap does.
            if nd <= 0.0 || (t > 0.0 && f(nd, nv) <= 0.0) {
                // Linear interpolation of the crossing inside the step.
                let (g0, g1) = if nd <= 0.0 { (d, nd) } else { (f(d, v), f(nd, nv)) };
                let s = g0 / (g0 - g1);
                return (t + s * dt, -(v + s * (nv - v)));
            }
            (d, v, t) = (nd, nv, t + dt);
        }
    }

    #[test]
    fn the_duration_integral_is_the_beta_function() {
        // Midpoint rule after x = 1 − u², which removes the endpoint singularity.
        let n = 200_000;
        let sum: f64 = (0..n)
            .map(|i| {
                let u = (i as f64 + 0.5) / n as f64;
                let x: f64 = 1.0 - u * u;
                2.0 * u / (1.0 - x.powf(2.5)).sqrt() / n as f64
            })
            .sum();
        assert!((sum - HERTZ_DURATION_INTEGRAL).abs() < 1e-9, "{sum}");
    }

    #[test]
    fn hertz_impact_matches_an_integrated_one() {
        // Two 1 mm glass beads at 1 m/s: m* = m/2, R* = r/2, E* = E/(2(1 − ν²)).
        let (r, rho, e, nu) = (5e-4, 2500.0, 7e10, 0.25);
        let m = 4.0 / 3.0 * std::f64::consts::PI * r * r * r * rho;
        let impact = HertzImpact {
            mass: m / 2.0,
            radius: r / 2.0,
            modulus: e / (2.0 * (1.0 - nu * nu)),
            speed: 1.0,
        };
        let stiffness = 4.0 / 3.0 * impact.modulus * impact.radius.sqrt();
        let (t, back) = integrate(
            impact.mass,
            1.0,
            |d, _| stiffness * d.max(0.0).powf(1.5),
            impact.duration() * 1e-5,
        );
        assert!(
            (t / impact.duration() - 1.0).abs() < 1e-6,
            "{t} {}",
            impact.duration()
        );
        assert!((back - 1.0).abs() < 1e-9, "{back}");
        // The textbook form, 2.87 (m*²/(R* E*² v))^{1/5}, to its three digits.
        let textbook =
            2.87 * (impact.mass.powi(2) / (impact.radius * impact.modulus.powi(2) * 1.0)).powf(0.2);
        assert!((impact.duration() / textbook - 1.0).abs() < 2e-3);
        let energy = 0.5 * impact.mass;
        let stored = 8.0 / 15.0 * impact.modulus * impact.radius.sqrt() * impact.max_overlap().powf(2.5);
        assert!((stored / energy - 1.0).abs() < 1e-12);
        assert!(
            (impact.peak_force() - stiffness * impact.max_overlap().powf(1.5)).abs()
                < 1e-9 * impact.peak_force()
        );
    }

    #[test]
    fn the_clamped_dashpot_rebounds_above_its_nominal_restitution() {
        for nominal in [0.9, 0.5, 0.1] {
            let contact = LinearImpact {
                mass: 2e-3,
                stiffness: 1e5,
                damping_ratio: LinearImpact::damping_for(nominal),
            };
            assert!((contact.nominal_restitution() - nominal).abs() < 1e-12);
            let c = 2.0 * contact.damping_ratio * (contact.stiffness * contact.mass).sqrt();
            let dt = contact.nominal_duration() * 1e-5;
            let (t, e) = integrate(contact.mass, 0.3, |d, v| contact.stiffness * d + c * v, dt);
            assert!((t / contact.clamped_duration() - 1.0).abs() < 1e-5, "{t}");
            assert!(
                (e / 0.3 / contact.clamped_restitution() - 1.0).abs() < 1e-6,
                "{e}"
            );
            assert!(contact.clamped_restitution() > nominal);
        }
        let half = LinearImpact {
            mass: 1.0,
            stiffness: 1.0,
            damping_ratio: LinearImpact::damping_for(0.5),
        };
        assert!(
            (half.clamped_restitution() - 0.5503).abs() < 1e-4,
            "{}",
            half.clamped_restitution()
        );
    }

    #[test]
    fn oblique_impacts_slide_or_stop_slipping() {
        let sliding = ObliqueImpact {
            vx: 3.0,
            vz: 1.0,
            spin: 0.0,
            radius: 0.01,
            restitution: 0.5,
            friction: 0.3,
            inertia_factor: 0.4,
        };
        assert!(sliding.slides_throughout());
        let out = sliding.rebound();
        assert!((out.vx - (3.0 - 0.3 * 1.5)).abs() < 1e-12);
        assert!((out.vz - 0.5).abs() < 1e-12);
        assert!((out.spin + 2.5 * 0.3 * 1.5 / 0.01).abs() < 1e-9);
        let steep = ObliqueImpact { vx: 0.5, ..sliding };
        assert!(!steep.slides_throughout());
        let out = steep.rebound();
        assert!((out.vx - 0.5 * 5.0 / 7.0).abs() < 1e-12);
        assert!((out.vx + out.spin * steep.radius).abs() < 1e-12, "no slip left");
        // At the boundary both branches agree.
        let edge = ObliqueImpact {
            vx: 3.5 * 0.3 * 1.5,
            ..sliding
        };
        let slid = ObliqueImpact {
            vx: edge.vx * (1.0 + 1e-12),
            ..sliding
        };
        assert!((edge.rebound().vx - slid.rebound().vx).abs() < 1e-9);
    }

    #[test]
    fn a_sliding_sphere_rolls_at_five_sevenths() {
        let s = SlipToRoll {
            speed: 2.0,
            spin: 0.0,
            radius: 0.05,
            friction: 0.2,
            gravity: 9.81,
            inertia_factor: 0.4,
            start_up: None,
        };
        assert!((s.slip_time() - 2.0 * 2.0 / (7.0 * 0.2 * 9.81)).abs() < 1e-12);
        assert!((s.rolling_speed() - 5.0 * 2.0 / 7.0).abs() < 1e-12);
        // Backspin first reverses: the slip u − ω r with ω < 0 is larger and so is t_s.
        let back = SlipToRoll { spin: -20.0, ..s };
        assert!(back.slip_time() > s.slip_time());
        let v = back.rolling_speed();
        let w =
            back.spin + back.friction * back.gravity / (back.inertia_factor * back.radius) * back.slip_time();
        assert!((v - w * back.radius).abs() < 1e-12, "rolls at the end");
    }

    /// An undamped spring holds the slip as x = (s₀/Ω) sin Ωt (Ω² = k_t/M'): its force k_t x reaches
    /// the cap at asin(cap Ω/(k_t s₀))/Ω, or the spring stops the slip at a quarter period first.
    #[test]
    fn the_spring_start_up_is_the_oscillator_in_closed_form() {
        let rigid = SlipToRoll {
            speed: 0.05,
            spin: 0.0,
            radius: 0.01,
            friction: 0.8,
            gravity: 9.81,
            inertia_factor: 0.4,
            start_up: None,
        };
        let mass = 5e-3;
        let reduced = mass / (1.0 + 1.0 / 0.4);
        let cap = 0.8 * mass * 9.81;
        for stiffness in [5e3, 2e2, 20.0] {
            let soft = SlipToRoll {
                start_up: Some(StartUp {
                    stiffness,
                    damping: 0.0,
                    mass,
                }),
                ..rigid
            };
            let omega = (stiffness / reduced).sqrt();
            let reach = cap * omega / (stiffness * 0.05);
            let exact = if reach < 1.0 {
                let tc = reach.asin() / omega;
                tc + reduced * 0.05 * (omega * tc).cos() / cap
            } else {
                std::f64::consts::FRAC_PI_2 / omega
            };
            let got = soft.slip_time();
            assert!(
                (got / exact - 1.0).abs() < 1e-9,
                "k_t {stiffness}: {got} against {exact}"
            );
            assert!(got > rigid.slip_time(), "a spring slides longer");
            assert_eq!(soft.rolling_speed(), rigid.rolling_speed());
        }
        // A dashpot at the cap from the start: the rigid slide, to the bit.
        let damped = SlipToRoll {
            start_up: Some(StartUp {
                stiffness: 5e3,
                damping: cap / 0.05,
                mass,
            }),
            ..rigid
        };
        assert_eq!(damped.slip_time(), rigid.slip_time());
    }

    #[test]
    fn the_scaled_hertz_impact_is_hertz_undamped_and_converged_damped() {
        let elastic = scaled_hertz_impact(0.0, 1e-4);
        assert!(
            (elastic.restitution - 1.0).abs() < 1e-12,
            "{}",
            elastic.restitution
        );
        assert!(
            (elastic.duration - 2.0 * HERTZ_DURATION_INTEGRAL).abs() < 1e-10,
            "{}",
            elastic.duration
        );
        assert!((elastic.max_overlap - 1.0).abs() < 1e-8);
        assert!((elastic.peak_force - 1.0).abs() < 1e-8);
        for nominal in [0.98, 0.5, 0.1] {
            let d = -2.0 * (5.0f64 / 6.0).sqrt() * crate::analytic::hertz::restitution_beta(nominal);
            let fine = scaled_hertz_impact(d, 2.5e-5);
            let coarse = scaled_hertz_impact(d, 1e-4);
            assert!((fine.restitution - coarse.restitution).abs() < 1e-11, "{nominal}");
            assert!((fine.duration - coarse.duration).abs() < 1e-10, "{nominal}");
            let beta = crate::analytic::hertz::restitution_beta(nominal);
            assert!(
                (fine.restitution - hertz_mindlin_restitution(beta)).abs() < 1e-11,
                "{nominal}"
            );
            // Against an independent integration in physical units with the clamp.
            let (m, k) = (1e-3f64, 2e9f64);
            let c0 = d * (1.5 * k * m).sqrt();
            let v = 0.7f64;
            let dmax = (2.5 * m * v * v / (2.0 * k)).powf(0.4);
            let tau = dmax / v;
            let (t, back) = integrate(
                m,
                v,
                |x, xd| k * x.max(0.0).powf(1.5) + c0 * x.max(0.0).powf(0.25) * xd,
                tau * 1e-6,
            );
            assert!(
                (back / v - fine.restitution).abs() < 1e-5,
                "{nominal}: {} {}",
                back / v,
                fine.restitution
            );
            assert!((t / tau - fine.duration).abs() < 1e-4, "{nominal}");
        }
    }

    #[test]
    fn a_bouncing_sphere_rises_by_the_clamped_restitution_squared() {
        // Stiff: gravity during contact costs O(g/(ω v)) ≈ 5e-6 per bounce, and h_k = h₀ e_c^{2k}.
        let stiff = LinearBounce {
            natural: 1e6,
            damping_ratio: LinearImpact::damping_for(0.7),
            gravity: 9.81,
            height: 0.2,
        };
        let e = LinearImpact {
            mass: 1.0,
            stiffness: 1e12,
            damping_ratio: stiff.damping_ratio,
        }
        .clamped_restitution();
        for (k, apex) in stiff.apexes(4).iter().enumerate() {
            let expected = 0.2 * e.powi(2 * (k as i32 + 1));
            assert!(
                (apex.height / expected - 1.0).abs() < 5e-5,
                "{k}: {} {expected}",
                apex.height
            );
        }
        // Soft: against a direct integration with gravity in contact.
        let soft = LinearBounce {
            natural: 300.0,
            ..stiff
        };
        let (w, z, g) = (soft.natural, soft.damping_ratio, soft.gravity);
        let (mut x, mut v, mut t, dt) = (0.2f64, 0.0f64, 0.0f64, 1e-7);
        let mut apexes = Vec::new();
        let mut rising = false;
        while apexes.len() < 3 {
            let acc = |x: f64, v: f64| {
                let f = if x < 0.0 {
                    (-w * w * x - 2.0 * z * w * v).max(0.0)
                } else {
                    0.0
                };
                f - g
            };
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + 0.5 * dt * k1v, acc(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
            let (k3x, k3v) = (v + 0.5 * dt * k2v, acc(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
            let (k4x, k4v) = (v + dt * k3v, acc(x + dt * k3x, v + dt * k3v));
            let nv = v + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            t += dt;
            if rising && nv <= 0.0 && x > 0.0 {
                apexes.push((t, x));
            }
            rising = nv > 0.0;
            v = nv;
        }
        for (a, (t, h)) in soft.apexes(3).iter().zip(apexes) {
            assert!((a.height / h - 1.0).abs() < 1e-5, "{} {h}", a.height);
            assert!((a.time - t).abs() < 2e-6, "{} {t}", a.time);
        }
        // The first contact's deepest point, against the integration's (one sample per 1e-7 s).
        let deepest = {
            let (w, z, g) = (soft.natural, soft.damping_ratio, soft.gravity);
            let (mut x, mut v, dt) = (0.0f64, -(2.0 * g * 0.2f64).sqrt(), 1e-8);
            loop {
                let a = (-w * w * x - 2.0 * z * w * v).max(0.0) - g;
                let nv = v + a * dt;
                x += nv * dt;
                if nv >= 0.0 {
                    break -x;
                }
                v = nv;
            }
        };
        assert!(
            (soft.first_max_overlap() / deepest - 1.0).abs() < 1e-5,
            "{} {deepest}",
            soft.first_max_overlap()
        );
        // Gravity in contact lowers the soft bounce below h₀ e_c² by far more than the stiff one.
        assert!((soft.apexes(1)[0].height / (0.2 * e * e) - 1.0).abs() > 1e-4);
    }
}
