//! Rigid-body solution of a round body released from rest on an inclined plane (seed section 2).
//!
//! The body is a sphere (I = 2/5 m r²) or a disk (I = 1/2 m r², per unit thickness). Friction is
//! Coulomb with coefficient μ = tan φ. With k = I/(m r²), rolling without slip needs a friction force
//! F = m g sin β · k/(1+k), available while μ m g cos β ≥ F, which gives the limiting angle
//! tan φ_L = k/(1+k) · tan β (2/7 for the sphere, 1/3 for the disk). Below it the body slides with the
//! full Coulomb force μ m g cos β. Every quantity is constant in time or grows linearly or
//! quadratically from the release at t = 0.

use serde::{Deserialize, Serialize};

/// Shape of the released body.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    Sphere,
    Disk,
}

impl Shape {
    /// k = I / (m r²).
    pub fn inertia_factor(self) -> f64 {
        match self {
            Shape::Sphere => 0.4,
            Shape::Disk => 0.5,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Disk => "disk",
        }
    }
}

/// Whether the contact point slips.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Regime {
    Rolling,
    Sliding,
}

impl Regime {
    pub fn name(self) -> &'static str {
        match self {
            Regime::Rolling => "rolling",
            Regime::Sliding => "sliding",
        }
    }
}

/// Limiting friction angle φ_L (rad) between sliding and rolling: tan φ_L = k/(1+k) tan β.
pub fn limiting_friction_angle(shape: Shape, incline_angle: f64) -> f64 {
    let k = shape.inertia_factor();
    (k / (1.0 + k) * incline_angle.tan()).atan()
}

/// The disk's limiting angle as printed in the seed's eq. (2.1), φ_L = atan(sin(β/3)): an erratum,
/// kept so that the report can set it beside the corrected value and the simulated transition.
pub fn seed_eq_2_1_disk_limit(incline_angle: f64) -> f64 {
    (incline_angle / 3.0).sin().atan()
}

/// One release on the incline, SI units, angles in radians.
#[derive(Clone, Copy, Debug)]
pub struct Incline {
    pub shape: Shape,
    pub radius: f64,
    pub mass: f64,
    pub angle: f64,
    pub friction_angle: f64,
    pub gravity: f64,
}

impl Incline {
    pub fn inertia(&self) -> f64 {
        self.shape.inertia_factor() * self.mass * self.radius * self.radius
    }

    pub fn limiting_friction_angle(&self) -> f64 {
        limiting_friction_angle(self.shape, self.angle)
    }

    /// Rolling where the available friction suffices (equality rolls: no slip is needed).
    pub fn regime(&self) -> Regime {
        let k = self.shape.inertia_factor();
        if self.friction_angle.tan() >= k / (1.0 + k) * self.angle.tan() {
            Regime::Rolling
        } else {
            Regime::Sliding
        }
    }

    /// Normal contact force (N), eq. (2.2).
    pub fn normal_force(&self) -> f64 {
        self.mass * self.gravity * self.angle.cos()
    }

    /// The Coulomb cap μ N (N).
    pub fn coulomb_cap(&self) -> f64 {
        self.normal_force() * self.friction_angle.tan()
    }

    /// Friction force (N), acting up the slope: eq. (2.3) when sliding, m g sin β k/(1+k) when rolling.
    pub fn friction_force(&self) -> f64 {
        let k = self.shape.inertia_factor();
        match self.regime() {
            Regime::Sliding => self.coulomb_cap(),
            Regime::Rolling => self.mass * self.gravity * self.angle.sin() * k / (1.0 + k),
        }
    }

    /// Torque of the friction force about the centre (N m), positive in the sense of rolling downhill.
    pub fn torque(&self) -> f64 {
        self.friction_force() * self.radius
    }

    /// Acceleration of the centre down the slope (m/s²), eq. (2.4) when sliding.
    pub fn acceleration(&self) -> f64 {
        self.gravity * self.angle.sin() - self.friction_force() / self.mass
    }

    /// Angular acceleration θ̈ (rad/s²), eq. (2.5) for the sliding sphere.
    pub fn angular_acceleration(&self) -> f64 {
        self.torque() / self.inertia()
    }

    pub fn velocity(&self, t: f64) -> f64 {
        self.acceleration() * t
    }

    pub fn displacement(&self, t: f64) -> f64 {
        0.5 * self.acceleration() * t * t
    }

    /// θ̇(t), eq. (2.6).
    pub fn angular_velocity(&self, t: f64) -> f64 {
        self.angular_acceleration() * t
    }

    /// Accumulated rotation θ(t), eq. (2.7).
    pub fn rotation(&self, t: f64) -> f64 {
        0.5 * self.angular_acceleration() * t * t
    }

    /// Mass of the slip mode, 1/(1/m + r²/I).
    pub fn rolling_mass(&self) -> f64 {
        1.0 / (1.0 / self.mass + self.radius * self.radius / self.inertia())
    }

    /// Downhill component of gravity (m/s²).
    pub fn drive(&self) -> f64 {
        self.gravity * self.angle.sin()
    }

    /// Velocity of the material contact point relative to the plane, down the slope (m/s).
    pub fn slip_velocity(&self, t: f64) -> f64 {
        (self.acceleration() - self.angular_acceleration() * self.radius) * t
    }
}

/// The tangential contact of a compliant model: a spring k_t and a dashpot γ_t in parallel,
/// capped by Coulomb at μ N (the simplified Hertz–Mindlin law at constant overlap, or linear springs).
#[derive(Clone, Copy, Debug)]
pub struct TangentialContact {
    pub stiffness: f64,
    pub damping: f64,
}

/// The same release with a compliant tangential contact, starting unloaded at t = 0 with the normal
/// contact in equilibrium. Before the cap is reached the contact sticks and its displacement ξ obeys
/// m_r ξ̈ + γ_t ξ̇ + k_t ξ = m_r g sin β, with m_r = 1/(1/m + r²/I); the friction F = k_t ξ + γ_t ξ̇
/// rises from zero. Integrating m_r ṡ = m_r g sin β - F (s = ξ̇, the slip velocity) gives, exactly,
/// ∫F dt = m_r (g sin β t - ξ̇) and ∫∫F dt² = m_r (½ g sin β t² - ξ), from which ω, θ and v follow.
/// When F reaches μ N (sliding cases) the friction stays there. This is the rigid-body problem with
/// the start-up a real contact has: the friction needs a time to build up, which delays ω by a lag
/// of order the rise time and moves θ(t_end) by 2 lag / t_end relative.
#[derive(Clone, Copy, Debug)]
pub struct CompliantRelease {
    pub rigid: Incline,
    pub contact: TangentialContact,
    /// Time at which the friction reaches μ N (sliding), if it does.
    pub cap_time: Option<f64>,
    roots: [Complex<f64>; 2],
    amplitudes: [Complex<f64>; 2],
    critical: bool,
}

use nalgebra::Complex;

impl CompliantRelease {
    /// None where the closed form does not apply: a rolling case whose friction overshoots the cap
    /// (an underdamped spring) slips briefly and sticks again.
    pub fn new(rigid: Incline, contact: TangentialContact) -> Option<CompliantRelease> {
        let m_r = rigid.rolling_mass();
        let (k, c) = (contact.stiffness, contact.damping);
        let disc = Complex::new(c * c - 4.0 * m_r * k, 0.0).sqrt();
        let roots = [(-c + disc) / (2.0 * m_r), (-c - disc) / (2.0 * m_r)];
        let xi_ss = rigid.drive() * m_r / k;
        let critical = (roots[0] - roots[1]).norm() < 1e-9 * roots[0].norm();
        let amplitudes = if critical {
            // x = (C + D t) e^{λt}, x(0) = -ξ_ss, ẋ(0) = 0.
            [Complex::new(-xi_ss, 0.0), -roots[0] * (-xi_ss)]
        } else {
            let d = roots[1] - roots[0];
            [-roots[1] * xi_ss / d, roots[0] * xi_ss / d]
        };
        let mut release = CompliantRelease {
            rigid,
            contact,
            cap_time: None,
            roots,
            amplitudes,
            critical,
        };
        let cap = rigid.coulomb_cap();
        if cap == 0.0 {
            // Frictionless: capped from the start, no friction ever (exact zeros, not the
            // round-off of a spring stopped at its first step).
            release.cap_time = Some(0.0);
            return Some(release);
        }
        let rate = roots.iter().map(|r| r.norm()).fold(0.0, f64::max);
        // |Re λ|: an undamped spring's roots have Re λ = −0, whose −40/0 = −∞ skipped the
        // search (a sliding case lost its solution, a rolling one kept one that slips).
        let decay = roots.iter().map(|r| r.re.abs()).fold(f64::INFINITY, f64::min);
        let step = 0.01 / rate;
        // An underdamped friction peaks at its first overshoot, within one period of the
        // ringing: a cap it ever meets it meets by then (undamped, it rings for ever).
        let settle = if roots[0].im != 0.0 {
            std::f64::consts::TAU / roots[0].im.abs()
        } else {
            40.0 / decay
        };
        let mut t = 0.0;
        while t < settle {
            let next = t + step;
            if release.stuck_friction(next) >= cap {
                if rigid.regime() == Regime::Rolling {
                    return None;
                }
                let (mut lo, mut hi) = (t, next);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if release.stuck_friction(mid) >= cap {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                release.cap_time = Some(hi);
                return Some(release);
            }
            t = next;
        }
        // Never capped: a sliding case must reach the cap, since F → m_r g sin β > μ N.
        (rigid.regime() == Regime::Rolling).then_some(release)
    }

    /// Displacement ξ and its rate while stuck.
    fn spring(&self, t: f64) -> (f64, f64) {
        let [l1, l2] = self.roots;
        let [a, b] = self.amplitudes;
        let xi_ss = self.rigid.drive() * self.rigid.rolling_mass() / self.contact.stiffness;
        let (x, v) = if self.critical {
            let e = (l1 * t).exp();
            ((a + b * t) * e, (b + (a + b * t) * l1) * e)
        } else {
            let (e1, e2) = ((l1 * t).exp(), (l2 * t).exp());
            (a * e1 + b * e2, a * l1 * e1 + b * l2 * e2)
        };
        (xi_ss + x.re, v.re)
    }

    fn stuck_friction(&self, t: f64) -> f64 {
        let (xi, rate) = self.spring(t);
        self.contact.stiffness * xi + self.contact.damping * rate
    }

    /// ∫F dt and ∫∫F dt² while stuck.
    fn impulses(&self, t: f64) -> (f64, f64) {
        let (xi, rate) = self.spring(t);
        let m_r = self.rigid.rolling_mass();
        let g = self.rigid.drive();
        (m_r * (g * t - rate), m_r * (0.5 * g * t * t - xi))
    }

    /// (θ, ω, v) at time t.
    pub fn state(&self, t: f64) -> (f64, f64, f64) {
        let r = &self.rigid;
        let (lever, inertia, mass, g) = (r.radius, r.inertia(), r.mass, r.drive());
        let kinematics = |impulse: f64, moment: f64, t: f64| {
            (
                lever / inertia * moment,
                lever / inertia * impulse,
                g * t - impulse / mass,
            )
        };
        match self.cap_time {
            Some(tc) if t > tc => {
                let (theta_c, omega_c, v_c) = if tc == 0.0 {
                    (0.0, 0.0, 0.0)
                } else {
                    let (i1, i2) = self.impulses(tc);
                    kinematics(i1, i2, tc)
                };
                let cap = r.coulomb_cap();
                let dt = t - tc;
                let alpha = cap * lever / inertia;
                (
                    theta_c + omega_c * dt + 0.5 * alpha * dt * dt,
                    omega_c + alpha * dt,
                    v_c + (g - cap / mass) * dt,
                )
            }
            _ => {
                let (i1, i2) = self.impulses(t);
                kinematics(i1, i2, t)
            }
        }
    }

    /// How long ω lags the rigid-body value once the friction has built up (s).
    pub fn lag(&self, t: f64) -> f64 {
        t - self.state(t).1 / self.rigid.angular_acceleration()
    }

    /// What velocity Verlet leaves of θ, ω and v at time t, the largest of the three relative
    /// errors (an estimate of the error's order, not a bound), from its two sources:
    /// - the rise: the spring's fastest rate |λ| is shifted by (|λ| Δt)²/24, and the lag with it,
    ///   which moves θ by 2 δlag/t and ω by δlag/t;
    /// - in sliding, the kink where the friction meets its cap: a step straddling it resolves the
    ///   friction impulse to within Ḟ Δt²/8 (Ḟ the stuck friction's rate there), which moves ω by
    ///   that impulse's r/I, θ by it times (t − t_c), and v by it over m. A cap reached within the
    ///   first step misses at most the first half kick's μN Δt/2 (the contact is unloaded at
    ///   t = 0): first order, exactly Δt/(2t) of ω for a tiny cap.
    pub fn integrator_error(&self, dt: f64, t: f64) -> f64 {
        let r = &self.rigid;
        let (theta, omega, v) = self.state(t);
        if theta == 0.0 && omega == 0.0 {
            // Frictionless: exact zeros and a body that slides freely.
            return 0.0;
        }
        let rate = self.roots.iter().map(|l| l.norm()).fold(0.0, f64::max);
        let shift = self.lag(t).abs() * (rate * dt).powi(2) / 24.0;
        // θ's 2 δlag/t, twice ω's.
        let mut worst = 2.0 * shift / t;
        if self.cap_time.is_none() && self.roots[0].im != 0.0 {
            // Stuck and still ringing: the ring's phase drifts by Ω t (Ω Δt)²/24, on an ω
            // swing of r/I m_r ξ_ss Ω e^{−σt} (θ's of r/I m_r ξ_ss e^{−σt}).
            let (omega_d, sigma) = (self.roots[0].im.abs(), self.roots[0].re.abs());
            let xi_ss = r.drive() * r.rolling_mass() / self.contact.stiffness;
            let swing = r.radius / r.inertia() * r.rolling_mass() * xi_ss * (-sigma * t).exp();
            let drift = omega_d * t * (omega_d * dt).powi(2) / 24.0;
            worst = worst
                .max(swing * omega_d * drift / omega.abs())
                .max(swing * drift / theta.abs());
        }
        if let Some(tc) = self.cap_time.filter(|&tc| tc > 0.0 && tc < t) {
            let (xi_dot, friction) = (self.spring(tc).1, self.stuck_friction(tc));
            // Ḟ = k ξ̇ + γ ξ̈, with m_r ξ̈ = m_r g sin β − F.
            let rise = self.contact.stiffness * xi_dot
                + self.contact.damping * (r.drive() - friction / r.rolling_mass());
            let impulse = (rise.abs() * dt * dt / 8.0).min(r.coulomb_cap() * 0.5 * dt);
            let turn = r.radius / r.inertia() * impulse;
            worst = worst
                .max(turn / omega.abs())
                .max(turn * (t - tc) / theta.abs())
                .max(impulse / r.mass / v.abs());
        }
        worst
    }
}

/// A release, just touching, on undamped linear springs (normal k_n, tangential k_t): the body
/// drops onto the plane and the normal force never settles, N = m g cos β (1 − cos ω_n t) with
/// ω_n = √(k_n/m), between 0 and twice its rigid value for the whole run. What that costs the
/// rigid body, estimated before any run:
/// - sliding with the friction at μN throughout, ω = μ r m g cos β / I · (t − sin ω_n t / ω_n)
///   and so on: the oscillation leaves up to 2/(ω_n t)² of θ, 1/(ω_n t) of ω and
///   μ g cos β/(ω_n v) of v;
/// - but the friction follows a rising cap only while k_t s > μ dN/dt, s the slip velocity: with
///   the rigid slip s = ṡ t that holds after t* = μ m g cos β ω_n / (k_t ṡ), and before it the
///   friction lags μN. Up to t*/t of the friction impulse is missing (measured on a soft disk,
///   ks/kn = 0.1 on 30°: ω off by 3.7e-3 at 5° against t*/t = 8.5e-3, 8.8e-3 at 10° against 0.11);
/// - rolling: the contact slips every time N passes through zero, so rigid rolling is out of
///   reach (no estimate).
#[derive(Clone, Copy, Debug)]
pub struct UndampedRelease {
    pub rigid: Incline,
    pub normal_frequency: f64,
    pub tangential_stiffness: f64,
}

impl UndampedRelease {
    /// The same release as a ringing one that never decays (p = 1, δ_s = g cos β/ω_n²): its
    /// estimates are the ones below.
    pub fn ringing(&self) -> RingingRelease {
        let r = &self.rigid;
        let stiffness = r.mass * self.normal_frequency * self.normal_frequency;
        RingingRelease {
            rigid: *r,
            overlap: r.normal_force() / stiffness,
            stiffness,
            decay: 0.0,
            tangential_stiffness: self.tangential_stiffness,
        }
    }

    /// t*: until then the friction lags its rising cap (sliding; infinite without slip).
    pub fn catch_up_time(&self) -> f64 {
        self.ringing().catch_up_time()
    }

    /// Upper estimate of the relative departure from the rigid body at t, for (θ, ω, v), of a
    /// sliding release; `None` rolling.
    pub fn elastic_cost(&self, t: f64) -> Option<(f64, f64, f64)> {
        self.ringing().elastic_cost(t)
    }
}

/// A release just touching on a contact whose normal force rings while it settles (a damped law,
/// or an undamped Hertz–Mindlin one; the undamped linear spring has its exact motion, above): the
/// body drops onto the plane and its normal momentum swings with amplitude m V, where
/// V² = 2 N δ_s p/((p + 1) m) for a force ∝ δ^p (the drop's work less the spring's energy at the
/// static overlap δ_s), and decays as e^{−σt}, σ = c_n/(2m) at δ_s. What that costs the rigid
/// body at t, estimated before any run (the undamped spring's estimates, with the amplitude
/// decaying):
/// - sliding: ∫N dt misses the normal momentum, m V e^{−σt}/(N t) of ω, 2 m δ_s e^{−σt}/(N t²)
///   of θ and μ V e^{−σt}/v of v; and the friction lags its rising cap until
///   t* = μ k_n V/(k_t ṡ), t*/t of each;
/// - rolling: the contact slips while N dips under the rolling friction's need F/μ, until the
///   trough of the envelope, N (1 − e^{−σt}), clears it: t_s = ln(1/(1 − F/(μN)))/σ, for ever
///   undamped. What θ loses meanwhile is kept (no estimate).
#[derive(Clone, Copy, Debug)]
pub struct RingingRelease {
    pub rigid: Incline,
    /// δ_s (m).
    pub overlap: f64,
    /// k_n = dF_n/dδ at δ_s (N/m).
    pub stiffness: f64,
    /// σ (1/s).
    pub decay: f64,
    /// k_t at δ_s (N/m).
    pub tangential_stiffness: f64,
}

impl RingingRelease {
    /// V (m/s), with p = k_n δ_s / N.
    pub fn velocity_amplitude(&self) -> f64 {
        let r = &self.rigid;
        let exponent = self.stiffness * self.overlap / r.normal_force();
        (2.0 * r.normal_force() * self.overlap * exponent / ((exponent + 1.0) * r.mass)).sqrt()
    }

    /// t* (sliding).
    pub fn catch_up_time(&self) -> f64 {
        let r = &self.rigid;
        let slip_rate = r.acceleration() - r.angular_acceleration() * r.radius;
        let mu = r.friction_angle.tan();
        mu * self.stiffness * self.velocity_amplitude() / (self.tangential_stiffness * slip_rate.abs())
    }

    /// Upper estimate of the relative departure at t, for (θ, ω, v), of a sliding release;
    /// `None` rolling.
    pub fn elastic_cost(&self, t: f64) -> Option<(f64, f64, f64)> {
        let r = &self.rigid;
        if r.regime() == Regime::Rolling {
            return None;
        }
        let envelope = (-self.decay * t).exp();
        let (n, m) = (r.normal_force(), r.mass);
        let lag = self.catch_up_time().min(t) / t;
        let mu = r.friction_angle.tan();
        let v_amp = self.velocity_amplitude() * envelope;
        Some((
            2.0 * m * self.overlap * envelope / (n * t * t) + lag,
            m * v_amp / (n * t) + lag,
            (mu * v_amp + mu * r.gravity * r.angle.cos() * lag * t) / r.velocity(t).abs(),
        ))
    }

    /// The rolling friction's need over the cap, F/(μN) (below 1 when rolling).
    pub fn rolling_need(&self) -> f64 {
        let r = &self.rigid;
        r.torque() / r.radius / r.coulomb_cap()
    }

    /// t_s (rolling; infinite without damping).
    pub fn slip_time(&self) -> Option<f64> {
        if self.rigid.regime() != Regime::Rolling {
            return None;
        }
        Some((1.0 / (1.0 - self.rolling_need())).ln() / self.decay)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn table1(friction_deg: f64) -> Incline {
        let radius = 0.5e-3;
        Incline {
            shape: Shape::Sphere,
            radius,
            mass: 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
            angle: 45f64.to_radians(),
            friction_angle: friction_deg.to_radians(),
            gravity: 9.81,
        }
    }

    #[test]
    fn limiting_angles_at_45_degrees() {
        let beta = 45f64.to_radians();
        assert_relative_eq!(
            limiting_friction_angle(Shape::Sphere, beta).to_degrees(),
            15.945,
            epsilon = 5e-4
        );
        assert_relative_eq!(
            limiting_friction_angle(Shape::Disk, beta).to_degrees(),
            18.435,
            epsilon = 5e-4
        );
        assert_relative_eq!(seed_eq_2_1_disk_limit(beta).to_degrees(), 14.51, epsilon = 5e-3);
    }

    #[test]
    fn table1_rotation_after_0_2_s() {
        // Rolling: θ = 5/14 g sin β t² / r = 198.19 rad; sliding: 5/4 g cos β tan φ t² / r = 693.67 tan φ.
        assert_relative_eq!(table1(20.0).rotation(0.2), 198.19, epsilon = 5e-3);
        for phi in [5.0, 10.0, 15.0] {
            let case = table1(phi);
            assert_eq!(case.regime(), Regime::Sliding);
            let tan_phi = f64::tan(phi.to_radians());
            assert_relative_eq!(case.rotation(0.2) / tan_phi, 693.67, epsilon = 5e-3);
        }
    }

    #[test]
    fn rolling_kinematics_have_no_slip_and_sliding_ones_do() {
        let rolling = table1(25.0);
        assert_eq!(rolling.regime(), Regime::Rolling);
        assert_relative_eq!(
            rolling.acceleration(),
            5.0 / 7.0 * 9.81 * 0.5f64.sqrt(),
            max_relative = 1e-14
        );
        assert!(rolling.slip_velocity(0.2).abs() < 1e-14);
        let sliding = table1(10.0);
        assert!(sliding.slip_velocity(0.2) > 0.1);
        // Sliding: the friction force is μ N and the torque is that force times r.
        assert_relative_eq!(
            sliding.torque(),
            sliding.normal_force() * 10f64.to_radians().tan() * 0.5e-3,
            max_relative = 1e-14
        );
    }

    #[test]
    fn compliant_release_tends_to_the_rigid_one() {
        // A stiff, well damped contact: the lag is tiny and θ approaches the rigid value.
        for (phi, stiff) in [(10.0, 1e4), (10.0, 1e6), (25.0, 1e4), (25.0, 1e6)] {
            let rigid = table1(phi);
            let m = rigid.mass;
            let contact = TangentialContact {
                stiffness: stiff,
                damping: 2.0 * (stiff * m).sqrt(),
            };
            let soft = CompliantRelease::new(rigid, contact).unwrap();
            let (theta, omega, v) = soft.state(0.2);
            let rel = (theta / rigid.rotation(0.2) - 1.0).abs();
            assert!(rel < 20.0 / stiff.sqrt() * 1e-3, "φ {phi} k {stiff}: {rel}");
            assert!((omega / rigid.angular_velocity(0.2) - 1.0).abs() < rel + 1e-12);
            assert!((v / rigid.velocity(0.2) - 1.0).abs() < 1e-3);
            assert_eq!(soft.cap_time.is_some(), rigid.regime() == Regime::Sliding);
        }
    }

    #[test]
    fn compliant_release_is_continuous_at_the_cap() {
        let rigid = table1(10.0);
        let contact = TangentialContact {
            stiffness: 2.7e4,
            damping: 0.24,
        };
        let soft = CompliantRelease::new(rigid, contact).unwrap();
        let tc = soft.cap_time.unwrap();
        let (a, b) = (soft.state(tc * (1.0 - 1e-9)), soft.state(tc * (1.0 + 1e-9)));
        assert!((a.1 - b.1).abs() <= 1e-6 * b.1.abs() && (a.2 - b.2).abs() <= 1e-6 * b.2.abs());
        assert!(soft.lag(0.2) > 0.0 && soft.lag(0.2) < tc);
    }

    #[test]
    fn disk_rolls_at_two_thirds_of_free_acceleration() {
        let disk = Incline {
            shape: Shape::Disk,
            radius: 1.0,
            mass: 2650.0 * std::f64::consts::PI,
            angle: 45f64.to_radians(),
            friction_angle: 30f64.to_radians(),
            gravity: 9.81,
        };
        assert_relative_eq!(
            disk.acceleration(),
            2.0 / 3.0 * 9.81 * 0.5f64.sqrt(),
            max_relative = 1e-14
        );
        let sliding = Incline {
            friction_angle: 10f64.to_radians(),
            ..disk
        };
        assert_relative_eq!(
            sliding.angular_acceleration(),
            2.0 * 9.81 * 0.5f64.sqrt() * 10f64.to_radians().tan(),
            max_relative = 1e-14
        );
    }
}
