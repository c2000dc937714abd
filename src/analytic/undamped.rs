//! The undamped release on linear springs, integrated exactly phase by phase.
//!
//! Released just touching, the body's normal motion is decoupled from the rest:
//! N = m g cos β (1 − cos ω_n t) with ω_n = √(k_n/m), for the whole run. With N known, the slip
//! mode (s = v − ω r, the contact point's velocity; ξ the tangential spring) has two phases, each
//! in closed form:
//! - elastic, |k_t ξ| < μ N: ξ̇ = s and m_r ṡ = m_r g sin β − k_t ξ, a harmonic oscillator of
//!   frequency Ω = √(k_t/m_r) about ξ_c = m_r g sin β / k_t;
//! - at the cap, F = ±μ N(t), a known function of time, and ξ = F/k_t follows it.
//!
//! The contact leaves the elastic phase when |k_t ξ| reaches μ N, and leaves the cap when the slip
//! can no longer keep the spring there: ±k_t s < μ Ṅ (a rising cap outruns the spring). Both
//! switches are located by sampling each phase finely and bisecting; everything between them is
//! evaluated from its formula. This is what the rigid body becomes on such a contact — the friction
//! lags the rising cap after the release and the contact slips whenever N passes through zero — so
//! a run of it measures the integrator, where the rigid body cannot. Shares no code with the engine.

use super::incline::UndampedRelease;

/// The motion at one instant: (θ, ω, v) and whether the friction is at the cap.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub rotation: f64,
    pub angular_velocity: f64,
    pub velocity: f64,
    pub capped: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Elastic,
    /// At the cap, the friction +μN (up the slope) or −μN.
    Capped(f64),
}

#[derive(Clone, Copy, Debug)]
struct State {
    t: f64,
    velocity: f64,
    omega: f64,
    theta: f64,
    spring: f64,
}

/// The motion of an [`UndampedRelease`], evaluated at any instants in increasing order.
#[derive(Clone, Copy, Debug)]
pub struct UndampedMotion {
    mass: f64,
    inertia: f64,
    radius: f64,
    drive: f64,
    weight: f64,
    mu: f64,
    normal_frequency: f64,
    kt: f64,
    rolling_mass: f64,
    slip_frequency: f64,
}

/// Phases longer than the sampling step are never missed; shorter excursions are a fraction of
/// the smaller period and carry an impulse of that order squared.
const SAMPLES_PER_PERIOD: f64 = 512.0;
/// After a switch the next phase is first probed this fraction of a sampling step later: leaving
/// the cap, the elastic switch function starts from a double root (it grows as τ²), and closer
/// than this its sign is round-off, which would switch back and forth without progress.
const MIN_PHASE: f64 = 1.0 / 64.0;
/// Switches allowed per period of the faster oscillation before the phases count as unresolved
/// (a contact switches a few times per period; more means a switch that does not progress).
const MAX_PHASES_PER_PERIOD: f64 = 64.0;

impl UndampedMotion {
    pub fn new(release: &UndampedRelease) -> UndampedMotion {
        let r = &release.rigid;
        let rolling_mass = r.rolling_mass();
        UndampedMotion {
            mass: r.mass,
            inertia: r.inertia(),
            radius: r.radius,
            drive: r.drive(),
            weight: r.normal_force(),
            mu: r.friction_angle.tan(),
            normal_frequency: release.normal_frequency,
            kt: release.tangential_stiffness,
            rolling_mass,
            slip_frequency: (release.tangential_stiffness / rolling_mass).sqrt(),
        }
    }

    fn normal(&self, t: f64) -> f64 {
        let half = 0.5 * self.normal_frequency * t;
        // 1 − cos x = 2 sin²(x/2), exact near the touches.
        2.0 * self.weight * half.sin().powi(2)
    }

    fn normal_rate(&self, t: f64) -> f64 {
        self.weight * self.normal_frequency * (self.normal_frequency * t).sin()
    }

    /// The state at t ≥ s.t within `phase`, from its closed form.
    fn advance(&self, s: &State, phase: Phase, t: f64) -> State {
        let tau = t - s.t;
        let (impulse, moment, spring) = match phase {
            Phase::Capped(sign) => {
                let w = self.normal_frequency;
                let f = sign * self.mu * self.weight;
                let (mid, half) = (0.5 * w * (t + s.t), 0.5 * w * tau);
                // sin wt − sin wt0 and cos wt0 − cos wt, without cancellation.
                let dsin = 2.0 * mid.cos() * half.sin();
                let dcos = 2.0 * mid.sin() * half.sin();
                let i1 = f * (tau - dsin / w);
                let i2 = f * (0.5 * tau * tau - dcos / (w * w) + tau * (w * s.t).sin() / w);
                (i1, i2, sign * self.mu * self.normal(t) / self.kt)
            }
            Phase::Elastic => {
                let o = self.slip_frequency;
                let centre = self.rolling_mass * self.drive / self.kt;
                let a = s.spring - centre;
                let b = (s.velocity - s.omega * self.radius) / o;
                let (sin, one_minus_cos) = ((o * tau).sin(), 2.0 * (0.5 * o * tau).sin().powi(2));
                let i1 = self.kt * (centre * tau + a * sin / o + b * one_minus_cos / o);
                let i2 = self.kt
                    * (0.5 * centre * tau * tau + a * one_minus_cos / (o * o) + b * (tau - sin / o) / o);
                let spring = centre + a * (o * tau).cos() + b * sin;
                (i1, i2, spring)
            }
        };
        State {
            t,
            velocity: s.velocity + self.drive * tau - impulse / self.mass,
            omega: s.omega + self.radius * impulse / self.inertia,
            theta: s.theta + s.omega * tau + self.radius * moment / self.inertia,
            spring,
        }
    }

    /// Positive once the phase no longer holds, and the phase that follows.
    fn exit(&self, s: &State, phase: Phase) -> (f64, Phase) {
        match phase {
            Phase::Elastic => {
                let force = self.kt * s.spring;
                (
                    force.abs() - self.mu * self.normal(s.t),
                    Phase::Capped(force.signum()),
                )
            }
            Phase::Capped(sign) => {
                let slip = s.velocity - s.omega * self.radius;
                (
                    self.mu * self.normal_rate(s.t) - sign * self.kt * slip,
                    Phase::Elastic,
                )
            }
        }
    }

    /// The phase right after the release: both the spring's force and the cap grow as t², so
    /// whichever grows faster decides (k_t g sin β against μ k_n g cos β).
    fn first_phase(&self) -> Phase {
        let spring = self.kt * self.drive;
        let cap = self.mu * self.weight * self.normal_frequency.powi(2);
        if spring > cap {
            Phase::Capped(1.0)
        } else {
            Phase::Elastic
        }
    }

    /// The motion at each of `times` (increasing, ≥ 0); `None` if the phases do not resolve.
    pub fn samples(&self, times: &[f64]) -> Option<Vec<Sample>> {
        let period = std::f64::consts::TAU / self.normal_frequency.max(self.slip_frequency);
        let h = period / SAMPLES_PER_PERIOD;
        let mut state = State {
            t: 0.0,
            velocity: 0.0,
            omega: 0.0,
            theta: 0.0,
            spring: 0.0,
        };
        let mut phase = self.first_phase();
        let mut out = Vec::with_capacity(times.len());
        let mut next = times.iter().copied().peekable();
        let mut phases = 0usize;
        let end = times.last().copied().unwrap_or(0.0);
        let max_phases = (MAX_PHASES_PER_PERIOD * (end / period + 1.0)) as usize + 1000;
        let sample = |s: &State, p: Phase| Sample {
            rotation: s.theta,
            angular_velocity: s.omega,
            velocity: s.velocity,
            capped: matches!(p, Phase::Capped(_)),
        };
        while let Some(&first) = next.peek() {
            phases += 1;
            if phases > max_phases {
                return None;
            }
            // Where this phase ends: the first sampled instant at which it no longer holds,
            // narrowed by bisection; or the last instant asked for.
            let (mut lo, mut hi) = (state.t, state.t + MIN_PHASE * h);
            let mut switch = None;
            while lo < end {
                hi = hi.min(end.max(first));
                let value = self.exit(&self.advance(&state, phase, hi), phase).0;
                if !value.is_finite() {
                    return None;
                }
                if value > 0.0 {
                    for _ in 0..80 {
                        let mid = 0.5 * (lo + hi);
                        if mid <= lo || mid >= hi {
                            break;
                        }
                        if self.exit(&self.advance(&state, phase, mid), phase).0 > 0.0 {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    // The phase that follows, as it is at the switch itself (the cap's sign).
                    let following = self.exit(&self.advance(&state, phase, hi), phase).1;
                    switch = Some((hi, following));
                    break;
                }
                lo = hi;
                hi += h;
            }
            let until = switch.map_or(f64::INFINITY, |(t, _)| t);
            while let Some(&t) = next.peek() {
                if t > until {
                    break;
                }
                out.push(sample(&self.advance(&state, phase, t.max(state.t)), phase));
                next.next();
            }
            match switch {
                Some((t, following)) => {
                    state = self.advance(&state, phase, t);
                    phase = following;
                }
                None => break,
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic::incline::{Incline, Shape};

    fn disk(friction_deg: f64, kn: f64, kt: f64) -> UndampedRelease {
        let mass = 2650.0 * std::f64::consts::PI;
        UndampedRelease {
            rigid: Incline {
                shape: Shape::Disk,
                radius: 1.0,
                mass,
                angle: 30f64.to_radians(),
                friction_angle: friction_deg.to_radians(),
                gravity: 9.81,
            },
            normal_frequency: (kn / mass).sqrt(),
            tangential_stiffness: kt,
        }
    }

    /// A brute-force integration of the same equations (tiny explicit steps, the spring updated
    /// and capped each step), for comparison only.
    fn brute(release: &UndampedRelease, t_end: f64, dt: f64) -> (f64, f64, f64) {
        let r = &release.rigid;
        let (m, i, rad) = (r.mass, r.inertia(), r.radius);
        let kn = m * release.normal_frequency.powi(2);
        let (mut d, mut dv, mut v, mut w, mut th, mut xi) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0f64);
        let mu = r.friction_angle.tan();
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            let n = (kn * d).max(0.0);
            xi += (v - w * rad) * dt;
            let cap = mu * n / release.tangential_stiffness;
            xi = xi.clamp(-cap, cap);
            let f = release.tangential_stiffness * xi;
            let a_n = r.gravity * r.angle.cos() - n / m;
            dv += a_n * dt;
            d += dv * dt;
            v += (r.drive() - f / m) * dt;
            let alpha = f * rad / i;
            th += (w + 0.5 * alpha * dt) * dt;
            w += alpha * dt;
        }
        (th, w, v)
    }

    #[test]
    fn a_stiff_contact_tends_to_the_rigid_body() {
        for phi in [5.0, 20.0] {
            let release = disk(phi, 1e12, 1e11);
            let s = UndampedMotion::new(&release).samples(&[0.5]).unwrap()[0];
            let r = &release.rigid;
            let rel = (s.angular_velocity / r.angular_velocity(0.5) - 1.0).abs();
            assert!(rel < 2e-3, "φ {phi}: {rel}");
            assert!((s.velocity / r.velocity(0.5) - 1.0).abs() < 2e-3);
        }
    }

    #[test]
    fn agrees_with_a_brute_force_integration() {
        // The soft disk of the regime fixture, at a sliding and a rolling angle, over 0.3 s.
        for phi in [5.0, 20.0] {
            let release = disk(phi, 1e8, 1e7);
            let exact = UndampedMotion::new(&release).samples(&[0.3]).unwrap()[0];
            let coarse = brute(&release, 0.3, 2e-7);
            let fine = brute(&release, 0.3, 1e-7);
            for (e, c, f) in [
                (exact.rotation, coarse.0, fine.0),
                (exact.angular_velocity, coarse.1, fine.1),
                (exact.velocity, coarse.2, fine.2),
            ] {
                // The first-order brute force halves its error with its step, towards the exact one.
                let (ec, ef) = ((c - e).abs(), (f - e).abs());
                assert!(ef < 0.7 * ec + 1e-12 * e.abs(), "φ {phi}: {e} {c} {f}");
                assert!(ef < 2e-4 * e.abs(), "φ {phi}: {e} {f}");
            }
        }
    }

    #[test]
    fn slip_is_the_spring_rate_while_elastic() {
        let release = disk(20.0, 1e8, 1e7);
        let motion = UndampedMotion::new(&release);
        let s0 = State {
            t: 0.1,
            velocity: 0.3,
            omega: 0.25,
            theta: 0.0,
            spring: 1e-6,
        };
        let (a, b) = (
            motion.advance(&s0, Phase::Elastic, 0.1 + 1e-7),
            motion.advance(&s0, Phase::Elastic, 0.1 + 2e-7),
        );
        let rate = (b.spring - s0.spring) / 2e-7;
        let slip = a.velocity - a.omega;
        assert!((rate - slip).abs() < 1e-6 * slip.abs(), "{rate} {slip}");
    }

    #[test]
    fn rolling_above_the_limit_slips_only_near_the_touches() {
        let release = disk(20.0, 1e8, 1e7);
        let motion = UndampedMotion::new(&release);
        let times: Vec<f64> = (0..=2000).map(|k| 2.4 + k as f64 * 3e-4).collect();
        let samples = motion.samples(&times).unwrap();
        let capped = samples.iter().filter(|s| s.capped).count() as f64 / samples.len() as f64;
        assert!(capped > 0.0 && capped < 0.6, "{capped}");
        let below = UndampedMotion::new(&disk(10.0, 1e8, 1e7))
            .samples(&times)
            .unwrap();
        assert!(below.iter().all(|s| s.capped));
    }
}
