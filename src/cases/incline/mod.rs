//! Case `incline`: a sphere (3D) or a disk (2D) released from rest on an inclined plane (seed
//! section 2), for a sweep of friction angles, with the sliding–rolling transition found by
//! simulation alone.
//!
//! Geometry: the plane is y = 0 with its normal +y, and gravity is tilted by β so that "downhill"
//! is +x: g = g (sin β, -cos β, 0). The seed allows either form; tilting gravity keeps the overlap
//! computed from a coordinate of order r rather than from the travelled distance, which keeps the
//! normal force free of round-off as the body travels. Rolling downhill turns the body about -z, the
//! axis the torque, angular velocity and rotation are reported about (positive downhill).

use std::collections::BTreeMap;
use std::path::Path;

use indicatif::ProgressBar;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::{json, Value};

use crate::analytic::hertz;
use crate::analytic::incline::{
    limiting_friction_angle, seed_eq_2_1_disk_limit, CompliantRelease, Incline, Regime, RingingRelease,
    Shape, TangentialContact, UndampedRelease,
};
use crate::analytic::undamped::UndampedMotion;
use crate::cases::common::{ContactSpec, GivenTolerance, RawContact, RunError, Tolerances};
use crate::cases::{Case, CaseKind};
use crate::check::{Check, Tolerance};
use crate::engine::stability::{wall_contact_limit, StepLimit};
use crate::engine::{ContactLaw, Dimension, HertzMindlin, LinearSpring, Wall, World};
use crate::outcome::{Column, Outcome, Params, Run, Scalar, Series};
use crate::plan::{self, Plan};
use crate::report::format::{sci, sig, tol};
use crate::report::Presentation;
use crate::spec::{Bound, Common, SpecError, Validator};

mod figures;
mod grade;
mod judge;
pub mod report;
mod schematic;
mod simulate;
mod validate;

pub use judge::*;
pub use simulate::*;

/// The `incline` kind.
pub struct Kind;

/// The kind's narrative template.
pub const TEMPLATE: &str = include_str!("../../../templates/cases/incline.html");

impl CaseKind for Kind {
    fn name(&self) -> &'static str {
        "incline"
    }

    fn allowed(&self, field: &str) -> Option<String> {
        allowed(field)
    }

    fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
        let raw: RawInclineSpec = crate::spec::typed(path, text, allowed)?;
        Ok(Box::new(InclineSpec::from_raw(path, raw)?))
    }
}

impl Case for InclineSpec {
    fn common(&self) -> &Common {
        &self.common
    }

    /// Either spring: the body starts at its static overlap under a constant normal force and
    /// keeps it, and where the overlap does not change the two springs carry the same force.
    fn declare_spring(&mut self, _spring: crate::analytic::affine::TangentialSpring) -> Result<(), String> {
        Ok(())
    }

    fn plan(&self, _threads: usize) -> Plan {
        self.work()
    }

    fn run(&self, progress: &ProgressBar) -> Result<Outcome, RunError> {
        run(self, progress)
    }

    fn judge(&self, outcome: &Outcome) -> Result<Vec<Check>, String> {
        judge(self, outcome)
    }

    fn present(&self, outcome: &Outcome, checks: &[Check]) -> Presentation {
        report::present(self, outcome, checks)
    }

    fn parameters(&self) -> Params {
        parameters(self)
    }

    fn expected_runs(&self) -> Vec<(String, Params)> {
        grade::expected_runs(self)
    }

    fn series_columns(&self) -> Vec<Column> {
        columns(self.shape)
    }

    fn complete(&self, _label: &str, series: &mut Series) -> Result<Vec<String>, String> {
        grade::complete(self, series)
    }

    fn summarize(&self, label: &str, series: &Series) -> Params {
        grade::summarize(self, label, series)
    }

    fn derived_scalars(&self, runs: &[Run]) -> Vec<Scalar> {
        grade::bracket(self, runs)
    }

    fn compare_figures(&self, codes: &[(String, Outcome)]) -> Vec<crate::report::figure::Figure> {
        figures::compare(self, codes)
    }
}

/// How the body starts.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum InitialState {
    /// Resting at the overlap where the elastic normal force carries m g cos β, with the
    /// tangential spring unloaded: the friction then needs about a microsecond (Table 1) to rise
    /// to μN, a lag the rigid body does not have (see `CompliantRelease`).
    StaticOverlap,
    /// Just touching (zero overlap), the default: the closest to the rigid-body problem. Once the
    /// normal motion has settled, ∫N dt = m g cos β t exactly (the normal momentum is zero again),
    /// and while N builds up the friction sits at its cap μN, so a sliding body receives exactly
    /// the rigid body's friction impulse. Measured on Table 1: θ(0.2 s) within 4e-9 for every φ,
    /// against 3e-6 to 1e-5 (sliding) from the static overlap.
    Touching,
}

impl InitialState {
    pub fn name(self) -> &'static str {
        match self {
            InitialState::StaticOverlap => "static-overlap",
            InitialState::Touching => "touching",
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParticle {
    shape: Shape,
    diameter: f64,
    density: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIncline {
    angle_deg: f64,
    friction_deg: Vec<f64>,
    duration: f64,
    #[serde(default = "default_gravity")]
    gravity: f64,
    #[serde(default = "default_initial_state")]
    initial_state: InitialState,
}

fn default_gravity() -> f64 {
    9.81
}

fn default_initial_state() -> InitialState {
    InitialState::Touching
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNumerics {
    timestep: Option<f64>,
    rayleigh_fraction: Option<f64>,
    output_interval: Option<f64>,
    plateau_start: Option<f64>,
}

/// Pass/fail tolerances. They grade other codes too, so they are set from what a correct code with
/// a compliant contact can differ from the rigid-body solution by, not from what our engine reaches.
#[derive(Clone, Debug, PartialEq)]
pub struct InclineTolerances {
    /// Relative, on θ(t_end).
    pub rotation_at_end: f64,
    /// Relative, on θ̇(t_end).
    pub angular_velocity_at_end: f64,
    /// Relative, on v(t_end).
    pub velocity_at_end: f64,
    /// Relative, on the torque over the plateau window (I times the slope of ω).
    pub torque_plateau: f64,
    /// Absolute (deg), on the transition angle found by bisection.
    pub transition_friction_deg: f64,
    /// Absolute, on the slip ratio (v - ω r)/v at t_end.
    pub slip_ratio: f64,
    /// A run whose end slip ratio is under this counts as rolling.
    pub regime_threshold: f64,
    /// Relative, on θ, θ̇ and v at t_end against the compliant start-up solution.
    pub compliant: f64,
    /// Why the case file sets the fields it sets, by field.
    pub reasons: BTreeMap<String, String>,
}

impl Tolerances for InclineTolerances {
    fn fields_mut(&mut self) -> Vec<(&'static str, &mut f64)> {
        vec![
            ("rotation_at_end", &mut self.rotation_at_end),
            ("angular_velocity_at_end", &mut self.angular_velocity_at_end),
            ("velocity_at_end", &mut self.velocity_at_end),
            ("torque_plateau", &mut self.torque_plateau),
            ("transition_friction_deg", &mut self.transition_friction_deg),
            ("slip_ratio", &mut self.slip_ratio),
            ("regime_threshold", &mut self.regime_threshold),
            ("compliant", &mut self.compliant),
        ]
    }
    fn reasons_mut(&mut self) -> &mut BTreeMap<String, String> {
        &mut self.reasons
    }
    fn reasons(&self) -> &BTreeMap<String, String> {
        &self.reasons
    }
}

impl Default for InclineTolerances {
    fn default() -> Self {
        InclineTolerances {
            rotation_at_end: 1e-3,
            angular_velocity_at_end: 1e-3,
            velocity_at_end: 1e-3,
            torque_plateau: 1e-3,
            transition_friction_deg: 0.05,
            slip_ratio: 1e-3,
            regime_threshold: 1e-5,
            compliant: 1e-6,
            reasons: BTreeMap::new(),
        }
    }
}

/// Why each tolerance has its value, stated with the value applied (the report and results.json
/// carry these sentences).
pub fn basis_kinematics(v: f64) -> String {
    format!(
        "A correct code differs from the rigid-body solution by the start-up transient of its compliant \
         contact (of order 1e-5 to 1e-4 of θ(t_end) for a release from touching, a few contact periods \
         out of t_end) and by lever-arm conventions (r or r - δ, δ/r ~ 1e-6); wrong inertia, friction or \
         integration errs by 1e-2 or more. {} separates the two.",
        tol(v)
    )
}
pub fn basis_torque(v: f64) -> String {
    format!(
        "The plateau torque is F r with F = μ m g cos β (sliding) or k/(1+k) m g sin β (rolling); a \
         lever arm of r - δ/2 instead of r changes it by δ/(2r) ~ 1e-6. The plateau is I times the \
         slope of the least-squares line through θ̇ over the window: a normal force still ringing \
         after a release from touching averages out of it, where the samples of the torque alias at \
         the output interval and a difference quotient I Δθ̇/Δt keeps the normal momentum held at \
         the window's ends. {} flags a wrong friction force, not a convention.",
        tol(v)
    )
}
/// The search's bracket width for a transition tolerance `v` (deg).
pub fn transition_resolution(v: f64) -> f64 {
    TRANSITION_RESOLUTION_DEG.min(0.4 * v)
}

pub fn basis_transition(v: f64) -> String {
    format!(
        "Bisection brackets the angle to ±{}°; with the slip ratio threshold the classification moves \
         it by under 0.005°. {}° leaves room for a code's start-up transient near the transition, where \
         the rolling friction need approaches μ m g cos β.",
        sig(transition_resolution(v) / 2.0, 2),
        tol(v)
    )
}
pub fn basis_slip(v: f64) -> String {
    format!(
        "The slip ratio (v - ω r)/v is 0 when rolling and 1 - α r / a when sliding; the start-up lag \
         of a compliant contact shifts it by about 3.5 lag/t_end, largest near φ_L. {} flags a wrong \
         regime or inertia.",
        tol(v)
    )
}
/// The compliant checks admit four times the integrator's estimated error (`CompliantRelease::
/// integrator_error`): the estimate gives its order, not a bound, and the errors measured over a
/// soft rubber sphere (2° and 5° on 20°) and a stiffer one (30°, 57° and 58° on 80°, ζ_t = 0.37
/// near φ_L), each at four time steps, reach 2.6 times it. A spring advanced by the predicted
/// velocity (first order) misses by 4-8 times this tolerance.
pub const COMPLIANT_SAFETY: f64 = 4.0;

/// Why the `*_compliant` checks of a damped contact have their tolerance: the field `v` (round-off
/// and the closed form's own error) plus `integrator`, the run's estimated integrator error times
/// `COMPLIANT_SAFETY`.
pub fn basis_compliant(v: f64, integrator: f64) -> String {
    format!(
        "Against the rigid-body motion after the compliant start-up (the friction of the case's own \
         tangential spring and dashpot rising from zero, solved in closed form): what is left is the \
         integrator's error, O(Δt²): the rise's rate |λ| shifted by (|λ| Δt)²/24, which moves the lag \
         with it, and in sliding the kink where the friction meets its cap, whose impulse a step \
         resolves to Ḟ Δt²/8 (at most μN Δt/2, the first half kick's, for a cap reached within the \
         first step). Estimated at {} of θ, θ̇ or v for this run and allowed four times (measured up \
         to 2.6 times), on top of {} for round-off: {} in all.",
        sci(integrator / COMPLIANT_SAFETY),
        tol(v),
        tol(v + integrator)
    )
}

/// Relative round-off allowed on top of the undamped motion's integrator error: up to 10⁶ steps of
/// about 1e-16 each.
pub const UNDAMPED_ROUND_OFF: f64 = 1e-10;

/// The undamped checks admit twice the estimated integrator error: the estimate gives its order
/// (measured at 0.37 of it on the soft disk and at most 0.73 over eight configurations), not a bound.
pub const UNDAMPED_SAFETY: f64 = 2.0;

/// Why the undamped `*_compliant` checks have their tolerance, with the applied values.
pub fn basis_undamped(tolerance: f64, normal: f64, slip: f64, dt: f64, duration: f64) -> String {
    format!(
        "Against the exact motion of the undamped release (the normal force M g cos β (1 − cos ω_n t), \
         the friction elastic or at its cap, phase by phase in closed form): what is left is the \
         integrator's. Velocity Verlet shifts each contact oscillation's frequency by (ω Δt)²/24, \
         which the undamped motion keeps for the whole run; with ω_n = {} rad/s, Ω = √(k_t/m_r) = {} rad/s \
         and Δt = {} s the two sum to {}. That is the error's order, not a bound: twice it, plus {} \
         of round-off, is {} relative. A first-order spring (the friction a step early or late) \
         errs by Δt/t_end = {} instead.",
        sig(normal, 4),
        sig(slip, 4),
        sig(dt, 3),
        tol((tolerance - UNDAMPED_ROUND_OFF) / UNDAMPED_SAFETY),
        tol(UNDAMPED_ROUND_OFF),
        tol(tolerance),
        tol(dt / duration),
    )
}

/// A validated incline case.
#[derive(Clone, Debug)]
pub struct InclineSpec {
    pub common: Common,
    pub shape: Shape,
    pub diameter: f64,
    pub density: f64,
    pub contact: ContactSpec,
    pub angle_deg: f64,
    pub friction_deg: Vec<f64>,
    pub duration: f64,
    pub gravity: f64,
    pub initial_state: InitialState,
    /// Resolved time step (s).
    pub timestep: f64,
    /// As given: `timestep` or `rayleigh_fraction`.
    pub timestep_given_as: &'static str,
    pub rayleigh_step: Option<f64>,
    pub step_limit: StepLimit,
    pub output_interval: f64,
    pub plateau_start: f64,
    pub tolerances: InclineTolerances,
    pub notes: BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInclineSpec {
    id: String,
    kind: String,
    title: String,
    reference: String,
    particle: RawParticle,
    contact: RawContact,
    incline: RawIncline,
    numerics: RawNumerics,
    #[serde(default)]
    tolerances: BTreeMap<String, GivenTolerance>,
    #[serde(default)]
    notes: BTreeMap<String, String>,
}

/// The body's mass and inertia: a sphere, or a disk of unit thickness (mass per metre).
pub fn body(shape: Shape, radius: f64, density: f64) -> (f64, f64) {
    let mass = match shape {
        Shape::Sphere => crate::cases::common::sphere_mass(radius, density),
        Shape::Disk => density * std::f64::consts::PI * radius * radius,
    };
    (mass, shape.inertia_factor() * mass * radius * radius)
}

/// Allowed ranges of an incline case.
pub const ANGLE: Bound = Bound::closed(0.1, 89.9, "deg");
pub const FRICTION: Bound = Bound::closed(0.0, 89.9, "deg");
pub const GRAVITY: Bound = Bound::closed(1e-3, 1e5, "m/s²");
/// Relative tolerances must stay below what a wrong inertia does: a sphere taken as a disk rolls
/// with 2/3 g sin β instead of 5/7 g sin β, 7 % less.
pub const CEILING_RELATIVE: f64 = 0.05;
const WHY_RELATIVE: &str = "a looser one would pass a sphere rolling with a disk's inertia (7 % slower)";
/// The sphere's and the disk's limiting angles at β = 45° differ by 2.5°.
pub const CEILING_TRANSITION_DEG: f64 = 1.0;
const WHY_TRANSITION: &str = "the sphere's and the disk's limiting angles at 45° differ by 2.5°";

/// What each field of an incline case file allows, for type errors and missing keys.
pub fn allowed(field: &str) -> Option<String> {
    let bound = |b: Bound| Some(b.describe());
    match field {
        "id" => Some("1–80 characters of a–z, 0–9, '-' or '_'".into()),
        "title" | "reference" => Some("a non-empty string".into()),
        "particle" => Some("a table with shape, diameter and density".into()),
        "particle.shape" => Some("\"sphere\" or \"disk\"".into()),
        "particle.diameter" => bound(crate::cases::common::DIAMETER),
        "particle.density" => bound(crate::cases::common::DENSITY),
        "contact" | "contact.model" => Some(
            "model = \"hertz-mindlin\" with youngs_modulus, poisson_ratio and restitution, or \"linear\" with normal_stiffness, shear_stiffness and an optional damping_ratio".into(),
        ),
        "contact.youngs_modulus" => bound(crate::cases::common::MODULUS),
        "contact.poisson_ratio" => bound(crate::cases::common::POISSON),
        "contact.restitution" => bound(crate::cases::common::RESTITUTION),
        "contact.normal_stiffness" => bound(crate::cases::common::STIFFNESS),
        "contact.shear_stiffness" => bound(crate::cases::common::SHEAR_STIFFNESS),
        "contact.damping_ratio" => bound(crate::cases::common::DAMPING_RATIO),
        "incline" => Some("a table with angle_deg, friction_deg and duration".into()),
        "incline.angle_deg" => bound(ANGLE),
        "incline.gravity" => bound(GRAVITY),
        "incline.duration" => Some("a finite number > 0 s, at least ten time steps".into()),
        "incline.initial_state" => Some("\"touching\" or \"static-overlap\"".into()),
        f if f.starts_with("incline.friction_deg") => Some(format!(
            "a list of 1 to {} angles, each {}",
            crate::cases::common::MAX_LIST,
            FRICTION.describe()
        )),
        "numerics" => Some("a table with timestep or rayleigh_fraction".into()),
        "numerics.timestep" => Some("a number > 0 s, at most the stability limit".into()),
        "numerics.rayleigh_fraction" => Some("a number in (0, 10], with a Hertz–Mindlin contact".into()),
        "numerics.output_interval" => Some("a number of seconds from the time step to the duration".into()),
        "numerics.plateau_start" => Some("a number of seconds in [0, duration)".into()),
        f if f.starts_with("tolerances.transition_friction_deg") => {
            crate::cases::common::tolerance_hint(f, &format!("(0, {CEILING_TRANSITION_DEG}] deg"))
        }
        f if f.starts_with("tolerances") => {
            crate::cases::common::tolerance_hint(f, &format!("(0, {CEILING_RELATIVE}]"))
        }
        f if f.starts_with("notes") => Some("a table of strings".into()),
        _ => None,
    }
}

impl InclineSpec {
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    /// Bracket width at which the transition search stops: 0.02°, or 0.4 of a tighter tolerance
    /// (so the search resolves what the check asks).
    pub fn transition_resolution(&self) -> f64 {
        transition_resolution(self.tolerances.transition_friction_deg)
    }

    pub fn angle(&self) -> f64 {
        self.angle_deg.to_radians()
    }

    pub fn mass_inertia(&self) -> (f64, f64) {
        body(self.shape, self.radius(), self.density)
    }

    pub fn analytic(&self, friction_deg: f64) -> Incline {
        Incline {
            shape: self.shape,
            radius: self.radius(),
            mass: self.mass_inertia().0,
            angle: self.angle(),
            friction_angle: friction_deg.to_radians(),
            gravity: self.gravity,
        }
    }

    pub fn steps(&self) -> u64 {
        (self.duration / self.timestep).round() as u64
    }

    pub fn steps_per_sample(&self) -> u64 {
        ((self.output_interval / self.timestep).round() as u64).max(1)
    }

    /// Work and memory of the sweep and of the transition search at its longest (a bracket as wide
    /// as β, split in three per round with two runs until it is `transition_resolution` wide).
    pub fn work(&self) -> Plan {
        let steps = self.steps() as f64;
        let runs = self.friction_deg.len();
        // The search cuts its bracket to a third per round while it is wider than the resolution;
        // at a bracket of exactly 3^k resolutions rounding can ask for one more round.
        let rounds = ((self.angle_deg / self.transition_resolution()).log(3.0) + 1e-6)
            .ceil()
            .max(0.0);
        let rows = (self.steps() / self.steps_per_sample() + 2) as f64;
        let samples = rows * columns(self.shape).len() as f64 * runs as f64;
        Plan {
            particle_steps: steps * (runs as f64 + 2.0 * rounds),
            largest_run: steps,
            largest_shares: 1,
            runs,
            samples,
            // Every series is held until the folder is written, as numbers and as CSV text.
            peak_bytes: plan::BASE_BYTES + samples * plan::BYTES_PER_SAMPLE,
            rate: plan::INCLINE_RATE,
            work_fields: "incline.duration / numerics.timestep (steps per run) and incline.friction_deg (runs)",
            memory_fields: "incline.duration / numerics.output_interval (samples per run) and incline.friction_deg (runs)",
        }
    }

    /// The compliant start-up solution at this friction angle; only for a release at the static
    /// overlap (the normal contact in equilibrium), and only where its closed form applies.
    pub fn compliant_release(&self, friction_deg: f64) -> Option<CompliantRelease> {
        if self.initial_state != InitialState::StaticOverlap {
            return None;
        }
        CompliantRelease::new(
            self.analytic(friction_deg),
            with_law(self, friction_deg, TangentialProbe),
        )
    }

    /// The undamped normal oscillation of a release from touching on undamped linear springs,
    /// where it never settles; `None` for any other contact or start.
    pub fn undamped_release(&self, friction_deg: f64) -> Option<UndampedRelease> {
        match self.contact {
            ContactSpec::Linear {
                normal_stiffness,
                shear_stiffness,
                damping_ratio,
            } if damping_ratio == 0.0 && self.initial_state == InitialState::Touching => {
                Some(UndampedRelease {
                    rigid: self.analytic(friction_deg),
                    normal_frequency: (normal_stiffness / self.mass_inertia().0).sqrt(),
                    tangential_stiffness: shear_stiffness,
                })
            }
            _ => None,
        }
    }

    /// The ringing of a release from touching whose normal force settles, or an undamped
    /// Hertz–Mindlin one (see [`RingingRelease`]); `None` for a release at the static overlap and
    /// for undamped linear springs, which have their exact motion.
    pub fn ringing_release(&self, friction_deg: f64) -> Option<RingingRelease> {
        if self.initial_state != InitialState::Touching || self.undamped_release(friction_deg).is_some() {
            return None;
        }
        let (overlap, c) = with_law(self, friction_deg, RestingContact);
        Some(RingingRelease {
            rigid: self.analytic(friction_deg),
            overlap,
            stiffness: c.normal_stiffness,
            // |c_n|: an undamped law's coefficient is −0, and σ = −0 made t_s −∞.
            decay: c.normal_damping.abs() / (2.0 * self.mass_inertia().0),
            tangential_stiffness: c.tangential_stiffness,
        })
    }

    /// The exact motion of an undamped release from touching (see [`UndampedRelease`]).
    pub fn undamped_motion(&self, friction_deg: f64) -> Option<UndampedMotion> {
        self.undamped_release(friction_deg)
            .map(|r| UndampedMotion::new(&r))
    }

    /// What velocity Verlet leaves of that motion, relative: twice its frequency error
    /// (ω Δt)²/24 for the normal (ω_n) and the slip (Ω = √(k_t/m_r)) oscillations, summed (an
    /// estimate of the error's order, not a bound), plus round-off. Returned with ω_n and Ω;
    /// `None` where there is no undamped release.
    pub fn undamped_tolerance(&self) -> Option<(f64, f64, f64)> {
        let release = self.undamped_release(self.friction_deg[0])?;
        let slip = (release.tangential_stiffness / release.rigid.rolling_mass()).sqrt();
        let (wn, dt) = (release.normal_frequency, self.timestep);
        let tolerance =
            UNDAMPED_SAFETY * ((wn * dt).powi(2) + (slip * dt).powi(2)) / 24.0 + UNDAMPED_ROUND_OFF;
        Some((tolerance, wn, slip))
    }

    /// Normal force the contact carries at rest, m g cos β (N).
    fn resting_normal_force(&self) -> f64 {
        self.mass_inertia().0 * self.gravity * self.angle().cos()
    }
}
