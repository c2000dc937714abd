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
    limiting_friction_angle, seed_eq_2_1_disk_limit, CompliantRelease, Incline, Regime, Shape,
    TangentialContact,
};
use crate::check::{Check, Tolerance};
use crate::engine::stability::{wall_contact_limit, StepLimit};
use crate::engine::{ContactLaw, Dimension, HertzMindlin, Instability, LinearSpring, Wall, World};
use crate::outcome::{Column, Outcome, Params, Run, Scalar, Series};
use crate::plan::{self, Plan};
use crate::spec::{Bound, Common, ContactSpec, RawContact, SpecError, Validator};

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
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct InclineTolerances {
    /// Relative, on θ(t_end).
    pub rotation_at_end: f64,
    /// Relative, on θ̇(t_end).
    pub angular_velocity_at_end: f64,
    /// Relative, on v(t_end).
    pub velocity_at_end: f64,
    /// Relative, on the mean torque over the plateau window.
    pub torque_plateau: f64,
    /// Absolute (deg), on the transition angle found by bisection.
    pub transition_friction_deg: f64,
    /// Absolute, on the slip ratio (v - ω r)/v at t_end.
    pub slip_ratio: f64,
    /// A run whose end slip ratio is under this counts as rolling.
    pub regime_threshold: f64,
    /// Relative, on θ, θ̇ and v at t_end against the compliant start-up solution.
    pub compliant: f64,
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
        }
    }
}

/// Why each default has its value (the report and results.json carry these sentences).
pub const BASIS_KINEMATICS: &str = "A correct code differs from the rigid-body solution by the start-up \
transient of its compliant contact (of order 1e-5 to 1e-4 of θ(t_end) for a release from touching, \
a few contact periods out of t_end) and by lever-arm conventions (r or r - δ, δ/r ~ 1e-6); wrong \
inertia, friction or integration errs by 1e-2 or more. 1e-3 separates the two.";
pub const BASIS_TORQUE: &str = "The plateau torque is F r with F = μ m g cos β (sliding) or \
k/(1+k) m g sin β (rolling); a lever arm of r - δ/2 instead of r changes it by δ/(2r) ~ 1e-6, a \
normal force still ringing after a release from touching averages out over the window. 1e-3 \
flags a wrong friction force, not a convention.";
pub const BASIS_TRANSITION: &str = "Bisection brackets the angle to ±0.01°; with the slip ratio \
threshold the classification moves it by under 0.005°. 0.05° leaves room for a code's start-up \
transient near the transition, where the rolling friction need approaches μ m g cos β.";
pub const BASIS_SLIP: &str = "The slip ratio (v - ω r)/v is 0 when rolling and 1 - α r / a when \
sliding; the start-up lag of a compliant contact shifts it by about 3.5 lag/t_end, largest near \
φ_L. 1e-3 flags a wrong regime or inertia.";
pub const BASIS_COMPLIANT: &str = "Against the rigid-body motion after the compliant start-up (the \
friction of the case's own tangential spring and dashpot rising from zero, solved in closed \
form): what is left is the integrator's error, O(Δt²) in the rise, under 1e-7 at Δt ≤ 0.2 Δt_R; \
1e-6 leaves a factor ten.";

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
    tolerances: InclineTolerances,
    #[serde(default)]
    notes: BTreeMap<String, String>,
}

/// The body's mass and inertia: a sphere, or a disk of unit thickness (mass per metre).
pub fn body(shape: Shape, radius: f64, density: f64) -> (f64, f64) {
    let mass = match shape {
        Shape::Sphere => density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3),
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
        "kind" => Some("\"incline\" or \"fcc-triaxial\"".into()),
        "title" | "reference" => Some("a non-empty string".into()),
        "particle" => Some("a table with shape, diameter and density".into()),
        "particle.shape" => Some("\"sphere\" or \"disk\"".into()),
        "particle.diameter" => bound(crate::spec::DIAMETER),
        "particle.density" => bound(crate::spec::DENSITY),
        "contact" | "contact.model" => Some(
            "model = \"hertz-mindlin\" with youngs_modulus, poisson_ratio and restitution, or \"linear\" with normal_stiffness, shear_stiffness and an optional damping_ratio".into(),
        ),
        "contact.youngs_modulus" => bound(crate::spec::MODULUS),
        "contact.poisson_ratio" => bound(crate::spec::POISSON),
        "contact.restitution" => bound(crate::spec::RESTITUTION),
        "contact.normal_stiffness" => bound(crate::spec::STIFFNESS),
        "contact.shear_stiffness" => bound(crate::spec::SHEAR_STIFFNESS),
        "contact.damping_ratio" => bound(crate::spec::DAMPING_RATIO),
        "incline" => Some("a table with angle_deg, friction_deg and duration".into()),
        "incline.angle_deg" => bound(ANGLE),
        "incline.gravity" => bound(GRAVITY),
        "incline.duration" => Some("a finite number > 0 s, at least ten time steps".into()),
        "incline.initial_state" => Some("\"touching\" or \"static-overlap\"".into()),
        f if f.starts_with("incline.friction_deg") => Some(format!(
            "a list of 1 to {} angles, each {}",
            crate::spec::MAX_LIST,
            FRICTION.describe()
        )),
        "numerics" => Some("a table with timestep or rayleigh_fraction".into()),
        "numerics.timestep" => Some("a number > 0 s, at most the stability limit".into()),
        "numerics.rayleigh_fraction" => Some("a number > 0, with a Hertz–Mindlin contact".into()),
        "numerics.output_interval" => Some("a number of seconds from the time step to the duration".into()),
        "numerics.plateau_start" => Some("a number of seconds in [0, duration)".into()),
        "tolerances.transition_friction_deg" => Some(format!("a number in (0, {CEILING_TRANSITION_DEG}] deg")),
        f if f.starts_with("tolerances") => Some(format!("a number in (0, {CEILING_RELATIVE}]")),
        f if f.starts_with("notes") => Some("a table of strings".into()),
        _ => None,
    }
}

impl InclineSpec {
    pub fn from_raw(file: &Path, raw: RawInclineSpec) -> Result<Self, SpecError> {
        let v = Validator { file };
        v.identifier("id", &raw.id)?;
        v.text("title", &raw.title)?;
        v.text("reference", &raw.reference)?;
        let p = &raw.particle;
        v.bounded("particle.diameter", p.diameter, crate::spec::DIAMETER)?;
        v.bounded("particle.density", p.density, crate::spec::DENSITY)?;
        let contact = ContactSpec::from_raw(&v, &raw.contact)?;
        if p.shape == Shape::Disk && matches!(contact, ContactSpec::HertzMindlin { .. }) {
            return Err(v.err(
                "contact.model",
                "\"hertz-mindlin\" is a law of two 3D bodies meeting at a point and has no form per metre of a disk's thickness (two cylinders meet along a line, with no closed-form force–overlap law of this kind): a disk needs model = \"linear\"",
            ));
        }
        let inc = &raw.incline;
        v.bounded("incline.angle_deg", inc.angle_deg, ANGLE)?;
        v.list_len(
            "incline.friction_deg",
            inc.friction_deg.len(),
            crate::spec::MAX_LIST,
        )?;
        for (k, &phi) in inc.friction_deg.iter().enumerate() {
            v.bounded(&format!("incline.friction_deg[{k}]"), phi, FRICTION)?;
        }
        v.positive("incline.duration", inc.duration, "s")?;
        v.bounded("incline.gravity", inc.gravity, GRAVITY)?;

        let radius = 0.5 * p.diameter;
        let rayleigh_step = match contact {
            ContactSpec::HertzMindlin {
                youngs_modulus,
                poisson_ratio,
                ..
            } => Some(v.derived(
                "particle.diameter, particle.density, contact.youngs_modulus",
                "the Rayleigh time step",
                hertz::rayleigh_timestep(
                    radius,
                    p.density,
                    youngs_modulus / (2.0 * (1.0 + poisson_ratio)),
                    poisson_ratio,
                ),
            )?),
            ContactSpec::Linear { .. } => None,
        };
        let n = &raw.numerics;
        let (timestep, given_as) = match (n.timestep, n.rayleigh_fraction) {
            (Some(dt), None) => (v.positive("numerics.timestep", dt, "s")?, "timestep"),
            (None, Some(f)) => {
                let f = v.bounded("numerics.rayleigh_fraction", f, Bound::above(0.0, 10.0, ""))?;
                let rayleigh = rayleigh_step.ok_or_else(|| {
                    v.err("numerics.rayleigh_fraction", "needs a shear modulus: use contact.model = \"hertz-mindlin\" or give numerics.timestep")
                })?;
                (f * rayleigh, "rayleigh_fraction")
            }
            (Some(_), Some(_)) => {
                return Err(v.err("numerics", "give either timestep or rayleigh_fraction, not both"));
            }
            (None, None) => {
                return Err(v.err(
                    "numerics.timestep",
                    "missing (or give numerics.rayleigh_fraction)",
                ))
            }
        };
        if inc.duration / timestep > crate::spec::MAX_STEPS {
            return Err(v.err(
                "incline.duration",
                format!(
                    "{} s is {} steps of {} s: allowed up to {} steps",
                    crate::spec::short(inc.duration),
                    crate::spec::short(inc.duration / timestep),
                    crate::spec::short(timestep),
                    crate::spec::short(crate::spec::MAX_STEPS)
                ),
            ));
        }
        if inc.duration < 10.0 * timestep {
            return Err(v.err(
                "incline.duration",
                format!(
                    "{} s is under ten time steps of {} s: allowed ≥ {} s",
                    crate::spec::short(inc.duration),
                    crate::spec::short(timestep),
                    crate::spec::short(10.0 * timestep)
                ),
            ));
        }
        // A thousandth of a second, or a tenth of a shorter run.
        let output_interval = n.output_interval.unwrap_or((1e-3f64).min(0.1 * inc.duration));
        v.within(
            "numerics.output_interval",
            output_interval,
            (timestep, true),
            (inc.duration, true),
            "s (from the time step to the duration)",
        )?;
        let plateau_start = n.plateau_start.unwrap_or(0.05 * inc.duration);
        v.within(
            "numerics.plateau_start",
            plateau_start,
            (0.0, true),
            (inc.duration, false),
            "s",
        )?;
        let t = &raw.tolerances;
        for (field, value) in [
            ("rotation_at_end", t.rotation_at_end),
            ("angular_velocity_at_end", t.angular_velocity_at_end),
            ("velocity_at_end", t.velocity_at_end),
            ("torque_plateau", t.torque_plateau),
            ("slip_ratio", t.slip_ratio),
            ("regime_threshold", t.regime_threshold),
            ("compliant", t.compliant),
        ] {
            crate::spec::check_tolerance(
                &v,
                &format!("tolerances.{field}"),
                value,
                CEILING_RELATIVE,
                WHY_RELATIVE,
            )?;
        }
        crate::spec::check_tolerance(
            &v,
            "tolerances.transition_friction_deg",
            t.transition_friction_deg,
            CEILING_TRANSITION_DEG,
            WHY_TRANSITION,
        )?;

        let mut spec = InclineSpec {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            shape: p.shape,
            diameter: p.diameter,
            density: p.density,
            contact,
            angle_deg: inc.angle_deg,
            friction_deg: inc.friction_deg.clone(),
            duration: inc.duration,
            gravity: inc.gravity,
            initial_state: inc.initial_state,
            timestep,
            timestep_given_as: given_as,
            rayleigh_step,
            step_limit: StepLimit {
                dt: 0.0,
                mode: "",
                overlap: 0.0,
            },
            output_interval,
            plateau_start,
            tolerances: raw.tolerances,
            notes: raw.notes,
        };
        spec.step_limit = with_law(&spec, 0.0, StepLimitProbe);
        let limit = spec.step_limit;
        let fields = "particle.diameter, particle.density, contact";
        v.derived(fields, "the stability limit of the time step", limit.dt)?;
        v.derived(fields, "the static overlap", limit.overlap)?;
        if spec.timestep > limit.dt {
            return Err(v.err(
                format!("numerics.{given_as}").as_str(),
                format!(
                    "time step {:.4e} s is above the stability limit {:.4e} s of velocity Verlet (2/ω of the {} mode, stiffness at twice the static overlap {:.3e} m)",
                    spec.timestep, limit.dt, limit.mode, limit.overlap
                ),
            ));
        }
        crate::spec::check_timestep(
            &v,
            &format!("numerics.{given_as}"),
            spec.timestep,
            limit.dt,
            "stability limit of velocity Verlet",
        )?;
        spec.check_analytic(&v)?;
        spec.check_resolved(&v)?;
        Ok(spec)
    }

    /// Every analytic value the checks use, finite for every friction angle: what the judge
    /// compares with must be a number.
    fn check_analytic(&self, v: &Validator) -> Result<(), SpecError> {
        let t = self.duration;
        for (k, &phi) in self.friction_deg.iter().enumerate() {
            let a = self.analytic(phi);
            let values = [
                a.rotation(t),
                a.angular_velocity(t),
                a.velocity(t),
                a.torque(),
                a.slip_velocity(t),
                a.limiting_friction_angle(),
            ];
            if values.iter().any(|x| !x.is_finite()) {
                return Err(v.err(
                    &format!("incline.friction_deg[{k}]"),
                    "the rigid-body solution is not finite for this angle with these particle.*, incline.angle_deg and incline.gravity values",
                ));
            }
            if let Some(c) = self.compliant_release(phi) {
                let (x, w, u) = c.state(t);
                if ![x, w, u].iter().all(|x| x.is_finite()) {
                    return Err(v.err(
                        "numerics.timestep",
                        "the compliant start-up solution is not finite with this contact and time step",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The body must stay resolved to the end: the engine stops a run whose body moves more than
    /// `MAX_OVERLAP_RATIO` of its radius in one step (its contact would be skipped over), and the
    /// rigid body's end speed says beforehand whether that happens.
    fn check_resolved(&self, v: &Validator) -> Result<(), SpecError> {
        let limit = crate::engine::world::MAX_OVERLAP_RATIO * self.radius();
        let fastest = self
            .friction_deg
            .iter()
            .map(|&phi| {
                // What the engine bounds: the speed of the body's fastest point, v + |ω| r.
                let a = self.analytic(phi);
                a.velocity(self.duration) + a.angular_velocity(self.duration).abs() * self.radius()
            })
            .fold(0.0, f64::max);
        if fastest * self.timestep > limit {
            return Err(v.err(
                "incline.duration",
                format!(
                    "{} s: by then a point of the body moves at {} m/s, {} of its radius per step, beyond the {} a contact can be resolved with; allowed up to {} s at this time step",
                    crate::spec::short(self.duration),
                    crate::spec::short(fastest),
                    crate::spec::short(fastest * self.timestep / self.radius()),
                    crate::engine::world::MAX_OVERLAP_RATIO,
                    crate::spec::short(self.duration * limit / (fastest * self.timestep))
                ),
            ));
        }
        Ok(())
    }

    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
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
    /// as β, split in three per round with two runs until it is 0.02° wide).
    pub fn plan(&self) -> Plan {
        let steps = self.steps() as f64;
        let runs = self.friction_deg.len();
        let rounds = (self.angle_deg / TRANSITION_RESOLUTION_DEG)
            .log(3.0)
            .ceil()
            .max(0.0);
        let rows = (self.steps() / self.steps_per_sample() + 2) as f64;
        let samples = rows * columns().len() as f64 * runs as f64;
        Plan {
            particle_steps: steps * (runs as f64 + 2.0 * rounds),
            largest_run: steps,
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

    /// Normal force the contact carries at rest, m g cos β (N).
    fn resting_normal_force(&self) -> f64 {
        self.mass_inertia().0 * self.gravity * self.angle().cos()
    }
}

/// Something to do with the case's contact law, whatever its type (one dispatch per run, none in
/// the force loop).
pub trait WithLaw {
    type Output;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> Self::Output;
}

/// Overlap at which the elastic normal force equals a given force.
pub trait InverseNormal {
    fn overlap_for(&self, force: f64, eff_radius: f64) -> f64;
}

impl InverseNormal for HertzMindlin {
    fn overlap_for(&self, force: f64, eff_radius: f64) -> f64 {
        hertz::static_overlap(force, self.e_star, eff_radius)
    }
}

impl InverseNormal for LinearSpring {
    fn overlap_for(&self, force: f64, _eff_radius: f64) -> f64 {
        force / self.normal_stiffness
    }
}

/// Builds the contact law of the case at friction angle `friction_deg` and hands it to `job`.
/// The wall is of the particle's material (as with one atom type in LIGGGHTS):
/// E* = E / (2(1-ν²)), G* = E / (4(2-ν)(1+ν)).
pub fn with_law<J: WithLaw>(spec: &InclineSpec, friction_deg: f64, job: J) -> J::Output {
    let mu = friction_deg.to_radians().tan();
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus: e,
            poisson_ratio: nu,
            restitution,
        } => job.call(
            spec,
            HertzMindlin::new(
                hertz::effective_modulus(e, nu, e, nu),
                hertz::effective_shear_modulus(e, nu, e, nu),
                hertz::restitution_beta(restitution),
                mu,
            ),
        ),
        ContactSpec::Linear {
            normal_stiffness,
            shear_stiffness,
            damping_ratio,
        } => job.call(
            spec,
            LinearSpring {
                normal_stiffness,
                shear_stiffness,
                damping_ratio,
                friction: mu,
            },
        ),
    }
}

struct StepLimitProbe;

impl WithLaw for StepLimitProbe {
    type Output = StepLimit;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> StepLimit {
        let (mass, inertia) = spec.mass_inertia();
        // Twice the static overlap bounds the peak of a release from touching (1.84 δ0 for Hertz).
        let overlap = 2.0 * law.overlap_for(spec.resting_normal_force(), spec.radius());
        wall_contact_limit(&law, overlap, spec.radius(), mass, inertia)
    }
}

struct TangentialProbe;

impl WithLaw for TangentialProbe {
    type Output = TangentialContact;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> TangentialContact {
        let (mass, _) = spec.mass_inertia();
        let overlap = law.overlap_for(spec.resting_normal_force(), spec.radius());
        let c = law.coefficients(overlap, spec.radius(), mass);
        TangentialContact {
            stiffness: c.tangential_stiffness,
            damping: c.tangential_damping,
        }
    }
}

struct InitialOverlap;

impl WithLaw for InitialOverlap {
    type Output = f64;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> f64 {
        match spec.initial_state {
            InitialState::StaticOverlap => law.overlap_for(spec.resting_normal_force(), spec.radius()),
            InitialState::Touching => 0.0,
        }
    }
}

/// Columns of an incline series, in order.
pub fn columns() -> Vec<Column> {
    [
        ("time", "s"),
        ("torque", "N m"),
        ("angular_velocity", "rad/s"),
        ("rotation", "rad"),
        ("velocity", "m/s"),
        ("displacement", "m"),
        ("normal_force", "N"),
        ("friction_force", "N"),
        ("slip_velocity", "m/s"),
    ]
    .iter()
    .map(|(n, u)| Column::new(n, u))
    .collect()
}

/// The state at the end of a run, and its samples when asked for.
#[derive(Clone, Debug)]
pub struct Simulated {
    pub friction_deg: f64,
    pub series: Series,
    pub end: Vec<f64>,
}

/// A run that went unstable.
#[derive(Debug, thiserror::Error)]
#[error("case {case}, friction {friction_deg}°: unstable at t = {time:.6e} s: {reason}")]
pub struct RunError {
    pub case: String,
    pub friction_deg: f64,
    pub time: f64,
    pub reason: Instability,
}

/// One release at one friction angle.
pub struct Release<'a> {
    pub friction_deg: f64,
    pub sampled: bool,
    pub progress: &'a ProgressBar,
}

impl WithLaw for Release<'_> {
    type Output = Result<Simulated, RunError>;

    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> Self::Output {
        let mut world = build_world(spec, law);
        world.prepare();
        let mut series = Series::new(columns());
        let sample = |world: &World<L>| sample_row(spec, world);
        if self.sampled {
            series.rows.push(sample(&world));
        }
        let total = spec.steps();
        let chunk = spec.steps_per_sample();
        let mut done = 0;
        while done < total {
            let n = chunk.min(total - done);
            for _ in 0..n {
                world.step();
            }
            done += n;
            world.check_health().map_err(|reason| RunError {
                case: spec.common.id.clone(),
                friction_deg: self.friction_deg,
                time: world.time,
                reason,
            })?;
            if self.sampled {
                series.rows.push(sample(&world));
            }
            self.progress.inc(n);
        }
        Ok(Simulated {
            friction_deg: self.friction_deg,
            end: sample(&world),
            series,
        })
    }
}

/// The scene: one body on the plane y = 0 under tilted gravity.
pub fn build_world<L: ContactLaw + InverseNormal + Copy>(spec: &InclineSpec, law: L) -> World<L> {
    let dimension = match spec.shape {
        Shape::Sphere => Dimension::Three,
        Shape::Disk => Dimension::Two,
    };
    let overlap = InitialOverlap.call(spec, law);
    let mut world = World::new(dimension, law, spec.timestep);
    let beta = spec.angle();
    world.gravity = Vector3::new(beta.sin(), -beta.cos(), 0.0) * spec.gravity;
    world.walls.push(Wall {
        point: Vector3::zeros(),
        normal: Vector3::y(),
        velocity: Vector3::zeros(),
    });
    let (mass, inertia) = spec.mass_inertia();
    let r = spec.radius();
    world
        .particles
        .push(Vector3::new(0.0, r - overlap, 0.0), r, mass, inertia);
    world
}

/// Axis of downhill rolling: n × downhill = y × x = -z.
const ROLLING_AXIS: Vector3<f64> = Vector3::new(0.0, 0.0, -1.0);

fn sample_row<L: ContactLaw>(spec: &InclineSpec, world: &World<L>) -> Vec<f64> {
    let p = &world.particles;
    let contact = &world.wall_contacts[0];
    let r = spec.radius();
    let lever = Vector3::new(0.0, -r, 0.0);
    let torque = if contact.active {
        lever.cross(&contact.force.tangential).dot(&ROLLING_AXIS)
    } else {
        0.0
    };
    let slip = (p.velocity[0] + p.angular_velocity[0].cross(&lever)).x;
    vec![
        world.time,
        torque,
        p.angular_velocity[0].dot(&ROLLING_AXIS),
        p.rotation[0].dot(&ROLLING_AXIS),
        p.velocity[0].x,
        p.position[0].x,
        if contact.active { contact.force.normal } else { 0.0 },
        // Friction acts up the slope: -x.
        if contact.active {
            -contact.force.tangential.x
        } else {
            0.0
        },
        slip,
    ]
}

/// Regime from a simulated end state: rolling when the slip ratio is under the threshold.
pub fn classify(end_velocity: f64, end_slip: f64, threshold: f64) -> (Regime, f64) {
    let ratio = if end_velocity != 0.0 {
        end_slip / end_velocity
    } else {
        0.0
    };
    let regime = if ratio.abs() <= threshold {
        Regime::Rolling
    } else {
        Regime::Sliding
    };
    (regime, ratio)
}

fn end_regime(spec: &InclineSpec, sim: &Simulated) -> (Regime, f64) {
    let idx = |name: &str| columns().iter().position(|c| c.name == name).unwrap();
    classify(
        sim.end[idx("velocity")],
        sim.end[idx("slip_velocity")],
        spec.tolerances.regime_threshold,
    )
}

/// Bracket width at which the bisection stops: ±0.01°.
pub const TRANSITION_RESOLUTION_DEG: f64 = 0.02;

/// Finds the sliding–rolling transition from simulations alone: starts from the sweep's largest
/// sliding and smallest rolling angle (or from 0° and β), then splits the bracket in three with two
/// runs in parallel per round until it is under 0.02° wide.
fn find_transition(
    spec: &InclineSpec,
    sweep: &[Simulated],
    progress: &ProgressBar,
) -> Result<Scalar, RunError> {
    let mut lo = 0.0f64;
    let mut hi = spec.angle_deg;
    for sim in sweep {
        match end_regime(spec, sim).0 {
            Regime::Sliding => lo = lo.max(sim.friction_deg),
            Regime::Rolling => hi = hi.min(sim.friction_deg),
        }
    }
    let mut evaluations = Vec::new();
    let consistent = lo < hi;
    while consistent && hi - lo > TRANSITION_RESOLUTION_DEG {
        let third = (hi - lo) / 3.0;
        let probes = [lo + third, hi - third];
        progress.inc_length(2 * spec.steps());
        let found: Vec<Simulated> = probes
            .par_iter()
            .map(|&phi| {
                with_law(
                    spec,
                    phi,
                    Release {
                        friction_deg: phi,
                        sampled: false,
                        progress,
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        let regimes: Vec<(Regime, f64)> = found.iter().map(|s| end_regime(spec, s)).collect();
        for (phi, (regime, ratio)) in probes.iter().zip(&regimes) {
            evaluations.push(json!({"friction_deg": phi, "regime": regime.name(), "slip_ratio": ratio}));
        }
        match (regimes[0].0, regimes[1].0) {
            (Regime::Rolling, _) => hi = probes[0],
            (Regime::Sliding, Regime::Rolling) => {
                lo = probes[0];
                hi = probes[1];
            }
            (Regime::Sliding, Regime::Sliding) => lo = probes[1],
        }
    }
    Ok(Scalar {
        quantity: "transition_friction_deg".into(),
        unit: "deg".into(),
        params: Params::new(),
        value: if consistent { 0.5 * (lo + hi) } else { f64::NAN },
        uncertainty: consistent.then_some(0.5 * (hi - lo)),
        detail: json!({
            "bracket_deg": [lo, hi],
            "consistent": consistent,
            "evaluations": evaluations,
        }),
    })
}

fn friction_params(friction_deg: f64) -> Params {
    let mut p = Params::new();
    p.insert("friction_deg".into(), json!(friction_deg));
    p
}

/// Label of a run's CSV file.
pub fn run_label(friction_deg: f64) -> String {
    format!("friction_{}deg", format!("{friction_deg}").replace('.', "p"))
}

/// Runs the sweep (in parallel) and the transition search.
pub fn run(spec: &InclineSpec, progress: &ProgressBar) -> Result<Outcome, RunError> {
    let sweep: Vec<Simulated> = spec
        .friction_deg
        .par_iter()
        .map(|&phi| {
            with_law(
                spec,
                phi,
                Release {
                    friction_deg: phi,
                    sampled: true,
                    progress,
                },
            )
        })
        .collect::<Result<_, _>>()?;
    let transition = find_transition(spec, &sweep, progress)?;
    let runs = sweep
        .into_iter()
        .map(|sim| {
            let (regime, ratio) = end_regime(spec, &sim);
            let mut summary = Params::new();
            summary.insert("regime".into(), json!(regime.name()));
            summary.insert(
                "regime_analytic".into(),
                json!(spec.analytic(sim.friction_deg).regime().name()),
            );
            summary.insert("slip_ratio_at_end".into(), json!(ratio));
            Run {
                label: run_label(sim.friction_deg),
                params: friction_params(sim.friction_deg),
                series: sim.series,
                summary,
            }
        })
        .collect();
    Ok(Outcome {
        parameters: parameters(spec),
        runs,
        scalars: vec![transition],
    })
}

/// The parameters and numerics the report states, with units in the names' documentation.
pub fn parameters(spec: &InclineSpec) -> Params {
    let (mass, inertia) = spec.mass_inertia();
    let overlap = with_law(spec, 0.0, InitialOverlap);
    let mut p = Params::new();
    let mut put = |k: &str, v: Value| {
        p.insert(k.into(), v);
    };
    put("shape", json!(spec.shape.name()));
    put("radius_m", json!(spec.radius()));
    put("density_kg_m3", json!(spec.density));
    put("mass_kg", json!(mass));
    put("inertia_kg_m2", json!(inertia));
    put("angle_deg", json!(spec.angle_deg));
    put("friction_deg", json!(spec.friction_deg));
    put("duration_s", json!(spec.duration));
    put("gravity_m_s2", json!(spec.gravity));
    put(
        "contact",
        serde_json::to_value(contact_json(&spec.contact)).unwrap_or(Value::Null),
    );
    put("initial_state", json!(spec.initial_state.name()));
    put("initial_overlap_m", json!(overlap));
    put("timestep_s", json!(spec.timestep));
    put("timestep_given_as", json!(spec.timestep_given_as));
    put("rayleigh_step_s", json!(spec.rayleigh_step));
    put(
        "timestep_over_rayleigh",
        json!(spec.rayleigh_step.map(|r| spec.timestep / r)),
    );
    put("stability_limit_s", json!(spec.step_limit.dt));
    put("stability_limit_mode", json!(spec.step_limit.mode));
    put("timestep_over_limit", json!(spec.timestep / spec.step_limit.dt));
    put("steps_per_run", json!(spec.steps()));
    put("output_interval_s", json!(spec.output_interval));
    put("plateau_start_s", json!(spec.plateau_start));
    put(
        "integrator",
        json!("velocity Verlet; rotation accumulated by the midpoint rule"),
    );
    put(
        "limiting_friction_deg",
        json!(limiting_friction_angle(spec.shape, spec.angle()).to_degrees()),
    );
    if spec.shape == Shape::Disk {
        put(
            "seed_eq_2_1_limit_deg",
            json!(seed_eq_2_1_disk_limit(spec.angle()).to_degrees()),
        );
    }
    put("notes", json!(spec.notes));
    p
}

fn contact_json(contact: &ContactSpec) -> Value {
    match *contact {
        ContactSpec::HertzMindlin {
            youngs_modulus,
            poisson_ratio,
            restitution,
        } => {
            let (e, nu) = (youngs_modulus, poisson_ratio);
            json!({
                "model": "hertz-mindlin",
                "youngs_modulus_pa": e,
                "poisson_ratio": nu,
                "restitution": restitution,
                "e_star_pa": hertz::effective_modulus(e, nu, e, nu),
                "g_star_pa": hertz::effective_shear_modulus(e, nu, e, nu),
                "beta": hertz::restitution_beta(restitution),
            })
        }
        ContactSpec::Linear {
            normal_stiffness,
            shear_stiffness,
            damping_ratio,
        } => json!({
            "model": "linear",
            "normal_stiffness_n_m": normal_stiffness,
            "shear_stiffness_n_m": shear_stiffness,
            "damping_ratio": damping_ratio,
        }),
    }
}

/// Judges an outcome (from our engine or read from another code's CSV) against the rigid-body
/// solution. Needs only the series' `time`, `torque`, `angular_velocity`, `rotation`, `velocity`
/// and `slip_velocity` columns and the runs' `friction_deg`.
pub fn judge(spec: &InclineSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let tol = &spec.tolerances;
    let mut checks = Vec::new();
    for run in &outcome.runs {
        let phi = run
            .params
            .get("friction_deg")
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("run `{}` has no friction_deg", run.label))?;
        let col = |name: &str| {
            run.series
                .column(name)
                .ok_or_else(|| format!("run `{}` has no `{name}` column", run.label))
        };
        let (time, torque, omega, theta, velocity, slip) = (
            col("time")?,
            col("torque")?,
            col("angular_velocity")?,
            col("rotation")?,
            col("velocity")?,
            col("slip_velocity")?,
        );
        let last = time
            .len()
            .checked_sub(1)
            .ok_or_else(|| format!("run `{}` has no samples", run.label))?;
        let t_end = time[last];
        let a = spec.analytic(phi);
        let params = friction_params(phi);
        let rel = Tolerance::relative;
        checks.push(Check::compare(
            "rotation_at_end",
            "rad",
            params.clone(),
            theta[last],
            a.rotation(t_end),
            rel(tol.rotation_at_end),
            BASIS_KINEMATICS,
        ));
        checks.push(Check::compare(
            "angular_velocity_at_end",
            "rad/s",
            params.clone(),
            omega[last],
            a.angular_velocity(t_end),
            rel(tol.angular_velocity_at_end),
            BASIS_KINEMATICS,
        ));
        checks.push(Check::compare(
            "velocity_at_end",
            "m/s",
            params.clone(),
            velocity[last],
            a.velocity(t_end),
            rel(tol.velocity_at_end),
            BASIS_KINEMATICS,
        ));
        let window: Vec<f64> = time
            .iter()
            .zip(&torque)
            .filter(|(t, _)| **t >= spec.plateau_start)
            .map(|(_, q)| *q)
            .collect();
        if window.is_empty() {
            return Err(format!(
                "run `{}` has no samples after the plateau start",
                run.label
            ));
        }
        let plateau = window.iter().sum::<f64>() / window.len() as f64;
        checks.push(Check::compare(
            "torque_plateau",
            "N m",
            params.clone(),
            plateau,
            a.torque(),
            rel(tol.torque_plateau),
            BASIS_TORQUE,
        ));
        let (_, ratio) = classify(velocity[last], slip[last], tol.regime_threshold);
        let analytic_ratio = a.slip_velocity(t_end) / a.velocity(t_end);
        checks.push(Check::compare(
            "slip_ratio_at_end",
            "1",
            params,
            ratio,
            analytic_ratio,
            Tolerance::absolute(tol.slip_ratio),
            BASIS_SLIP,
        ));
        if let Some(model) = spec.compliant_release(phi) {
            let (theta_c, omega_c, v_c) = model.state(t_end);
            let tol_c = rel(tol.compliant);
            let mut p = friction_params(phi);
            p.insert("startup_lag_s".into(), json!(model.lag(t_end)));
            checks.push(Check::compare(
                "rotation_at_end_compliant",
                "rad",
                p.clone(),
                theta[last],
                theta_c,
                tol_c,
                BASIS_COMPLIANT,
            ));
            checks.push(Check::compare(
                "angular_velocity_at_end_compliant",
                "rad/s",
                p.clone(),
                omega[last],
                omega_c,
                tol_c,
                BASIS_COMPLIANT,
            ));
            checks.push(Check::compare(
                "velocity_at_end_compliant",
                "m/s",
                p,
                velocity[last],
                v_c,
                tol_c,
                BASIS_COMPLIANT,
            ));
        }
    }
    if let Some(found) = outcome.scalar("transition_friction_deg") {
        checks.push(Check::compare(
            "transition_friction_deg",
            "deg",
            Params::new(),
            found.value,
            limiting_friction_angle(spec.shape, spec.angle()).to_degrees(),
            Tolerance::absolute(tol.transition_friction_deg),
            BASIS_TRANSITION,
        ));
    }
    Ok(checks)
}
