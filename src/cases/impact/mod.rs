//! Case `impact`: the particle-level checks a DEM suite runs before any assembly (Chung & Ooi
//! 2011, MFiX-DEM, LAMMPS `unittest/granular`), each a family of single-sphere runs with a closed
//! form: Hertz's elastic normal impact on a wall and on a sphere, the restitution each damping law
//! actually gives against its nominal value, the oblique rebound from a wall in gross sliding, and
//! a sliding sphere's slip to roll.
//!
//! Geometry: the wall is z = 0 with its normal +z; tangential motion is along +x; `spin` is ω_y,
//! positive for rolling towards +x, so the contact point slips at v_x − r ω_y. A pair impact runs
//! along x, and its series gives the pair's relative normal velocity (positive apart).

use std::collections::BTreeMap;
use std::path::Path;

use indicatif::ProgressBar;
use serde::Deserialize;
use serde_json::json;

use crate::analytic::hertz;
use crate::analytic::impact::{scaled_hertz_impact, HertzImpact, LinearImpact};
use crate::cases::common::{GivenTolerance, RunError, Tolerances};
use crate::cases::{Case, CaseKind};
use crate::check::Check;
use crate::outcome::{Column, Outcome, Params, Series};
use crate::plan::{self, Plan};
use crate::report::format::tol;
use crate::report::Presentation;
use crate::spec::{Bound, Common, SpecError, Validator};

mod judge;
mod report;
mod simulate;

pub use judge::*;
pub use simulate::*;

/// The `impact` kind.
pub struct Kind;

/// The kind's narrative template.
pub const TEMPLATE: &str = include_str!("../../../templates/cases/impact.html");

impl CaseKind for Kind {
    fn name(&self) -> &'static str {
        "impact"
    }

    fn allowed(&self, field: &str) -> Option<String> {
        allowed(field)
    }

    fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
        let raw: RawImpactSpec = crate::spec::typed(path, text, allowed)?;
        Ok(Box::new(ImpactSpec::from_raw(path, raw)?))
    }
}

impl Case for ImpactSpec {
    fn common(&self) -> &Common {
        &self.common
    }

    fn plan(&self, _threads: usize) -> Plan {
        let runs = self.runs();
        let steps: Vec<f64> = runs.iter().map(|r| self.setup(r).planned_steps()).collect();
        let rows: f64 = runs.iter().map(|r| self.setup(r).planned_rows()).sum();
        let samples = rows * columns().len() as f64;
        Plan {
            particle_steps: steps.iter().sum::<f64>(),
            largest_run: steps.iter().cloned().fold(0.0, f64::max),
            largest_shares: 1,
            runs: runs.len(),
            samples,
            peak_bytes: plan::BASE_BYTES + samples * plan::BYTES_PER_SAMPLE,
            rate: plan::INCLINE_RATE,
            work_fields: "numerics.contact_steps and the families' lists (one run per entry)",
            memory_fields: "numerics.contact_steps and the families' lists (one run per entry)",
        }
    }

    fn run(&self, progress: &ProgressBar) -> Result<Outcome, RunError> {
        simulate::run(self, progress)
    }

    fn judge(&self, outcome: &Outcome) -> Result<Vec<Check>, String> {
        judge::judge(self, outcome)
    }

    fn present(&self, outcome: &Outcome, checks: &[Check]) -> Presentation {
        report::present(self, outcome, checks)
    }

    fn parameters(&self) -> Params {
        simulate::parameters(self)
    }

    fn expected_runs(&self) -> Vec<(String, Params)> {
        self.runs().into_iter().map(|r| (r.label(), r.params())).collect()
    }

    fn series_columns(&self) -> Vec<Column> {
        columns()
    }

    fn complete(&self, _label: &str, series: &mut Series) -> Result<Vec<String>, String> {
        crate::grade::require(
            series,
            &["time", "overlap", "normal_force", "velocity_x", "velocity_z", "spin"],
            "an impact series needs time, overlap, normal_force, velocity_x, velocity_z and spin (tangential_force is optional)",
        )?;
        Ok(Vec::new())
    }
}

/// The columns of every impact series.
pub fn columns() -> Vec<Column> {
    vec![
        Column::new("time", "s"),
        Column::new("overlap", "m"),
        Column::new("normal_force", "N"),
        Column::new("tangential_force", "N"),
        Column::new("velocity_x", "m/s"),
        Column::new("velocity_z", "m/s"),
        Column::new("spin", "rad/s"),
    ]
}

/// What the sphere meets in a normal impact.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Partner {
    Wall,
    Sphere,
}

impl Partner {
    pub fn name(self) -> &'static str {
        match self {
            Partner::Wall => "wall",
            Partner::Sphere => "sphere",
        }
    }
}

/// The wall's material.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum WallMaterial {
    /// Rigid (Chung & Ooi's walls): E* = E/(1 − ν²), G* = E/(2(2 − ν)(1 + ν)).
    Rigid,
    /// Of the sphere's material: E* = E/(2(1 − ν²)), G* = E/(4(2 − ν)(1 + ν)).
    Same,
}

impl WallMaterial {
    pub fn name(self) -> &'static str {
        match self {
            WallMaterial::Rigid => "rigid",
            WallMaterial::Same => "same",
        }
    }
}

/// A damping law whose restitution is mapped against its nominal value.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum DampingLaw {
    /// Hertz–Mindlin with the dashpot −2 √(5/6) β √(S_n m*).
    HertzMindlin,
    /// Linear spring and dashpot at ζ = −ln e / √(ln² e + π²).
    Linear,
}

impl DampingLaw {
    pub fn name(self) -> &'static str {
        match self {
            DampingLaw::HertzMindlin => "hertz-mindlin",
            DampingLaw::Linear => "linear",
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParticle {
    diameter: f64,
    density: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    youngs_modulus: f64,
    poisson_ratio: f64,
    friction: f64,
    #[serde(default = "default_wall")]
    wall: WallMaterial,
}

fn default_wall() -> WallMaterial {
    WallMaterial::Rigid
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NormalFamily {
    /// Approach speeds (m/s): of the sphere towards the wall, of the two spheres towards each other.
    pub speeds: Vec<f64>,
    pub partners: Vec<Partner>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RestitutionFamily {
    pub speed: f64,
    pub nominal: Vec<f64>,
    pub laws: Vec<DampingLaw>,
    /// k_n of the linear law (N/m).
    pub linear_stiffness: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObliqueFamily {
    /// The resultant speed (m/s), the same at every incidence.
    pub speed: f64,
    /// Nominal restitution of the Hertz–Mindlin dashpot.
    pub restitution: f64,
    /// Incidence from the wall's normal (deg).
    pub incidence_deg: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpinningFamily {
    /// Normal approach speed (m/s).
    pub speed: f64,
    /// Nominal restitution of the Hertz–Mindlin dashpot.
    pub restitution: f64,
    /// Spins ω_y before the impact (rad/s).
    pub spins: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BounceFamily {
    /// Drop height of the sphere's lowest point above the wall (m).
    pub height: f64,
    /// Nominal restitutions of the linear dashpot, one run each.
    pub nominal: Vec<f64>,
    /// k_n (N/m).
    pub linear_stiffness: f64,
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Apexes judged.
    pub bounces: usize,
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RollingFamily {
    /// Launch speeds (m/s), without spin.
    pub speeds: Vec<f64>,
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Nominal restitution of the Hertz–Mindlin dashpot (it damps the stuck spring's ringing).
    pub restitution: f64,
}

fn default_gravity() -> f64 {
    9.81
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNumerics {
    contact_steps: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawImpactSpec {
    id: String,
    kind: String,
    title: String,
    reference: String,
    particle: RawParticle,
    material: RawMaterial,
    normal: Option<NormalFamily>,
    restitution: Option<RestitutionFamily>,
    oblique: Option<ObliqueFamily>,
    spinning: Option<SpinningFamily>,
    bounce: Option<BounceFamily>,
    rolling: Option<RollingFamily>,
    #[serde(default)]
    numerics: Option<RawNumerics>,
    #[serde(default)]
    tolerances: BTreeMap<String, GivenTolerance>,
    #[serde(default)]
    notes: BTreeMap<String, String>,
}

/// Pass/fail tolerances, all relative. They grade other codes too: each is set from what a correct
/// code resolving the contact in `contact_steps` steps differs from the closed form by.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpactTolerances {
    /// On the contact duration.
    pub duration: f64,
    /// On the peak normal force and the largest overlap.
    pub peak: f64,
    /// On the rebound's normal restitution.
    pub restitution: f64,
    /// On the tangential velocity and the spin after an oblique impact in gross sliding.
    pub tangential: f64,
    /// On the slip-to-roll time, the rolling speed and the rolling spin.
    pub rolling: f64,
    /// On a bouncing sphere's apex heights (before the dashpot's first-touch term).
    pub bounce: f64,
    pub reasons: BTreeMap<String, String>,
}

impl Default for ImpactTolerances {
    fn default() -> Self {
        ImpactTolerances {
            duration: 1e-3,
            peak: 1e-3,
            restitution: 1e-3,
            tangential: 1e-3,
            rolling: 1e-3,
            bounce: 1e-3,
            reasons: BTreeMap::new(),
        }
    }
}

impl Tolerances for ImpactTolerances {
    fn fields_mut(&mut self) -> Vec<(&'static str, &mut f64)> {
        vec![
            ("duration", &mut self.duration),
            ("peak", &mut self.peak),
            ("restitution", &mut self.restitution),
            ("tangential", &mut self.tangential),
            ("rolling", &mut self.rolling),
            ("bounce", &mut self.bounce),
        ]
    }
    fn reasons_mut(&mut self) -> &mut BTreeMap<String, String> {
        &mut self.reasons
    }
    fn reasons(&self) -> &BTreeMap<String, String> {
        &self.reasons
    }
}

/// A looser tolerance would pass a wall 20 % too stiff (E/(1 − ν) for E/(1 − ν²) at ν = 0.45), which
/// shortens the contact by 7 %, or a sphere with a disk's inertia, which rolls 7 % slower.
pub const CEILING: f64 = 0.02;
const WHY_CEILING: &str =
    "a looser one would pass a wall 20 % too stiff (7 % shorter contact) or a disk's inertia (7 % slower rolling)";

/// Steps per contact duration: fewer do not resolve the contact, more only multiply the work.
pub const CONTACT_STEPS: Bound = Bound::closed(50.0, 1e5, "");
pub const SPEED: Bound = Bound::closed(1e-4, 1e3, "m/s");
pub const FRICTION: Bound = Bound::closed(0.0, 10.0, "");
pub const INCIDENCE: Bound = Bound::closed(0.0, 89.0, "deg");
/// Spins before a normal impact: a contact point up to 1e4 m/s at the largest sphere is still far
/// beyond any test, and the sign sets the direction.
pub const SPIN: Bound = Bound::closed(-1e7, 1e7, "rad/s");
pub const HEIGHT: Bound = Bound::closed(1e-6, 1e3, "m");
pub const MAX_BOUNCES: usize = 20;
pub const GRAVITY: Bound = Bound::closed(1e-3, 1e5, "m/s²");
/// A contact that dissipates more than this (e < 0.05) barely rebounds: the restitution measured is
/// then a difference of small numbers.
pub const NOMINAL: Bound = Bound::closed(0.05, 1.0, "");
pub const DEFAULT_CONTACT_STEPS: f64 = 1000.0;

/// What each field of an impact case file allows.
pub fn allowed(field: &str) -> Option<String> {
    let bound = |b: Bound| Some(b.describe());
    let list = |what: &str, b: Bound| {
        Some(format!(
            "a list of 1 to {} {what}, each {}",
            crate::cases::common::MAX_LIST,
            b.describe()
        ))
    };
    match field {
        "id" => Some("1–80 characters of a–z, 0–9, '-' or '_'".into()),
        "title" | "reference" => Some("a non-empty string".into()),
        "particle" => Some("a table with diameter and density".into()),
        "particle.diameter" => bound(crate::cases::common::DIAMETER),
        "particle.density" => bound(crate::cases::common::DENSITY),
        "material" => {
            Some("a table with youngs_modulus, poisson_ratio, friction and an optional wall".into())
        }
        "material.youngs_modulus" => bound(crate::cases::common::MODULUS),
        "material.poisson_ratio" => bound(crate::cases::common::POISSON),
        "material.friction" => bound(FRICTION),
        "material.wall" => Some("\"rigid\" or \"same\" (of the sphere's material)".into()),
        "normal" => Some("a table with speeds and partners".into()),
        f if f.starts_with("normal.speeds") => list("speeds", SPEED),
        f if f.starts_with("normal.partners") => Some("a list of \"wall\" and/or \"sphere\"".into()),
        "restitution" => Some("a table with speed, nominal, laws and linear_stiffness".into()),
        "restitution.speed" | "oblique.speed" => bound(SPEED),
        f if f.starts_with("restitution.nominal") => list("restitutions", NOMINAL),
        f if f.starts_with("restitution.laws") => {
            Some("a list of \"hertz-mindlin\" and/or \"linear\"".into())
        }
        "restitution.linear_stiffness" => bound(crate::cases::common::STIFFNESS),
        "oblique" => Some("a table with speed, restitution and incidence_deg".into()),
        "oblique.restitution" | "rolling.restitution" => bound(NOMINAL),
        f if f.starts_with("oblique.incidence_deg") => list("angles", INCIDENCE),
        "spinning" => Some("a table with speed, restitution and spins".into()),
        "spinning.speed" => bound(SPEED),
        "spinning.restitution" => bound(NOMINAL),
        f if f.starts_with("spinning.spins") => list("spins", SPIN),
        "bounce" => {
            Some("a table with height, nominal, linear_stiffness, bounces and an optional gravity".into())
        }
        "bounce.height" => bound(HEIGHT),
        f if f.starts_with("bounce.nominal") => list("restitutions", NOMINAL),
        "bounce.linear_stiffness" => bound(crate::cases::common::STIFFNESS),
        "bounce.gravity" => bound(GRAVITY),
        "bounce.bounces" => Some(format!("an integer, 1 to {MAX_BOUNCES}")),
        "rolling" => Some("a table with speeds, restitution and an optional gravity".into()),
        f if f.starts_with("rolling.speeds") => list("speeds", SPEED),
        "rolling.gravity" => bound(GRAVITY),
        "numerics" => Some("a table with an optional contact_steps".into()),
        "numerics.contact_steps" => bound(CONTACT_STEPS),
        f if f.starts_with("tolerances") => {
            crate::cases::common::tolerance_hint(f, &format!("(0, {CEILING}]"))
        }
        f if f.starts_with("notes") => Some("a table of strings".into()),
        _ => None,
    }
}

/// A validated impact case.
#[derive(Clone, Debug)]
pub struct ImpactSpec {
    pub common: Common,
    pub diameter: f64,
    pub density: f64,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub friction: f64,
    pub wall: WallMaterial,
    pub normal: Option<NormalFamily>,
    pub restitution: Option<RestitutionFamily>,
    pub oblique: Option<ObliqueFamily>,
    pub spinning: Option<SpinningFamily>,
    pub bounce: Option<BounceFamily>,
    pub rolling: Option<RollingFamily>,
    /// Steps per contact duration (per normal period at rest, for rolling).
    pub contact_steps: f64,
    pub tolerances: ImpactTolerances,
    pub notes: BTreeMap<String, String>,
}

/// One run of the case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunKind {
    Normal {
        partner: Partner,
        speed: f64,
    },
    Restitution {
        law: DampingLaw,
        nominal: f64,
        speed: f64,
    },
    Oblique {
        incidence_deg: f64,
        speed: f64,
        nominal: f64,
    },
    Spinning {
        spin: f64,
        speed: f64,
        nominal: f64,
    },
    Bounce {
        nominal: f64,
    },
    Rolling {
        speed: f64,
        gravity: f64,
        nominal: f64,
    },
}

fn number(v: f64) -> String {
    format!("{v}").replace('.', "p")
}

impl RunKind {
    pub fn family(&self) -> &'static str {
        match self {
            RunKind::Normal { .. } => "normal",
            RunKind::Restitution { .. } => "restitution",
            RunKind::Oblique { .. } => "oblique",
            RunKind::Spinning { .. } => "spinning",
            RunKind::Bounce { .. } => "bounce",
            RunKind::Rolling { .. } => "rolling",
        }
    }

    /// The run's CSV stem.
    pub fn label(&self) -> String {
        match *self {
            RunKind::Normal { partner, speed } => format!("normal_{}_{}ms", partner.name(), number(speed)),
            RunKind::Restitution { law, nominal, .. } => {
                format!(
                    "restitution_{}_e{}",
                    law.name().replace('-', "_"),
                    number(nominal)
                )
            }
            RunKind::Oblique { incidence_deg, .. } => format!("oblique_{}deg", number(incidence_deg)),
            RunKind::Spinning { spin, .. } => format!("spinning_{}rads", number(spin).replace('-', "m")),
            RunKind::Bounce { nominal } => format!("bounce_e{}", number(nominal)),
            RunKind::Rolling { speed, .. } => format!("rolling_{}ms", number(speed)),
        }
    }

    pub fn params(&self) -> Params {
        let mut p = Params::new();
        p.insert("family".into(), json!(self.family()));
        match *self {
            RunKind::Normal { partner, speed } => {
                p.insert("partner".into(), json!(partner.name()));
                p.insert("speed_m_s".into(), json!(speed));
            }
            RunKind::Restitution { law, nominal, .. } => {
                p.insert("law".into(), json!(law.name()));
                p.insert("nominal_restitution".into(), json!(nominal));
            }
            RunKind::Oblique { incidence_deg, .. } => {
                p.insert("incidence_deg".into(), json!(incidence_deg));
            }
            RunKind::Spinning { spin, .. } => {
                p.insert("spin_rad_s".into(), json!(spin));
            }
            RunKind::Bounce { nominal } => {
                p.insert("nominal_restitution".into(), json!(nominal));
            }
            RunKind::Rolling { speed, .. } => {
                p.insert("speed_m_s".into(), json!(speed));
            }
        }
        p
    }

    /// The run a series' parameters name.
    pub fn of(spec: &ImpactSpec, params: &Params) -> Option<RunKind> {
        spec.runs().into_iter().find(|r| &r.params() == params)
    }
}

impl ImpactSpec {
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    pub fn mass(&self) -> f64 {
        crate::cases::common::sphere_mass(self.radius(), self.density)
    }

    pub fn inertia(&self) -> f64 {
        0.4 * self.mass() * self.radius().powi(2)
    }

    /// E* and G* of the sphere against the wall.
    pub fn wall_moduli(&self) -> (f64, f64) {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        match self.wall {
            WallMaterial::Rigid => (e / (1.0 - nu * nu), e / (2.0 * (2.0 - nu) * (1.0 + nu))),
            WallMaterial::Same => (
                hertz::effective_modulus(e, nu, e, nu),
                hertz::effective_shear_modulus(e, nu, e, nu),
            ),
        }
    }

    /// E* and G* of two spheres of the material.
    pub fn pair_moduli(&self) -> (f64, f64) {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        (
            hertz::effective_modulus(e, nu, e, nu),
            hertz::effective_shear_modulus(e, nu, e, nu),
        )
    }

    /// Every run, family by family.
    pub fn runs(&self) -> Vec<RunKind> {
        let mut runs = Vec::new();
        if let Some(n) = &self.normal {
            for &partner in &n.partners {
                for &speed in &n.speeds {
                    runs.push(RunKind::Normal { partner, speed });
                }
            }
        }
        if let Some(r) = &self.restitution {
            for &law in &r.laws {
                for &nominal in &r.nominal {
                    runs.push(RunKind::Restitution {
                        law,
                        nominal,
                        speed: r.speed,
                    });
                }
            }
        }
        if let Some(o) = &self.oblique {
            for &incidence_deg in &o.incidence_deg {
                runs.push(RunKind::Oblique {
                    incidence_deg,
                    speed: o.speed,
                    nominal: o.restitution,
                });
            }
        }
        if let Some(f) = &self.spinning {
            for &spin in &f.spins {
                runs.push(RunKind::Spinning {
                    spin,
                    speed: f.speed,
                    nominal: f.restitution,
                });
            }
        }
        if let Some(b) = &self.bounce {
            for &nominal in &b.nominal {
                runs.push(RunKind::Bounce { nominal });
            }
        }
        if let Some(r) = &self.rolling {
            for &speed in &r.speeds {
                runs.push(RunKind::Rolling {
                    speed,
                    gravity: r.gravity,
                    nominal: r.restitution,
                });
            }
        }
        runs
    }

    /// Hertz's elastic impact of a normal run (and of the normal part of any wall impact).
    pub fn hertz_impact(&self, partner: Partner, speed: f64) -> HertzImpact {
        let (m, r) = (self.mass(), self.radius());
        match partner {
            Partner::Wall => HertzImpact {
                mass: m,
                radius: r,
                modulus: self.wall_moduli().0,
                speed,
            },
            Partner::Sphere => HertzImpact {
                mass: m / 2.0,
                radius: r / 2.0,
                modulus: self.pair_moduli().0,
                speed,
            },
        }
    }

    /// The linear law of the restitution family: k_n as given, the damping ratio of `nominal`.
    pub fn linear_impact(&self, nominal: f64) -> LinearImpact {
        LinearImpact {
            mass: self.mass(),
            stiffness: self
                .restitution
                .as_ref()
                .and_then(|r| r.linear_stiffness)
                .unwrap_or(f64::NAN),
            damping_ratio: LinearImpact::damping_for(nominal),
        }
    }

    /// The largest δ_max/r of the oblique runs (the lever-arm conventions' spread).
    pub fn oblique_lever(&self) -> f64 {
        self.oblique.as_ref().map_or(0.0, |o| {
            self.hertz_impact(Partner::Wall, o.speed).max_overlap() / self.radius()
        })
    }

    /// The duration of a damped Hertz–Mindlin wall impact at `speed` with nominal restitution
    /// `nominal` (the scaled impact's, times δ_max/v).
    pub fn damped_hertz_duration(&self, speed: f64, nominal: f64) -> f64 {
        let elastic = self.hertz_impact(Partner::Wall, speed);
        let d = -2.0 * (5.0f64 / 6.0).sqrt() * hertz::restitution_beta(nominal);
        scaled_hertz_impact(d, 1e-4).duration * elastic.max_overlap() / speed
    }
}

/// Why each tolerance has its value, with the value applied and this case's numbers.
pub fn basis_duration(v: f64, steps: f64) -> String {
    format!(
        "Velocity Verlet resolves the contact in {} steps: it shifts the contact's frequency by about \
         (π Δt/T)²/24 = {} and places the contact's start and end inside a step, which the series' \
         linear interpolation of the overlap (or of the force, where the force vanishes before the \
         overlap) recovers to O((Δt/T)²) = {}. A wall 20 % too stiff shortens the contact by 7 %, a \
         force law of the wrong exponent by more; {} separates the two.",
        crate::report::format::sig(steps, 4),
        tol((std::f64::consts::PI / steps).powi(2) / 24.0),
        tol(steps.powi(-2)),
        tol(v)
    )
}
pub fn basis_peak(v: f64, steps: f64) -> String {
    format!(
        "The peak force and the largest overlap fall between samples: a parabola through the three \
         samples around the largest recovers them to O((Δt/T)³) at {} steps per contact; the \
         integrator's energy error, O((ω Δt)²), moves δ_max by {} of that. A wall of E/(1 − ν) in place of \
         E/(1 − ν²) moves δ_max by 8 % at ν = 0.45 and the peak force by 11 %; {} separates the two.",
        crate::report::format::sig(steps, 4),
        tol((std::f64::consts::PI / steps).powi(2) * 0.4),
        tol(v)
    )
}
pub fn basis_restitution(v: f64, steps: f64) -> String {
    format!(
        "Undamped, velocity Verlet returns the approach speed to O((ω Δt)²) = {} at {} steps per \
         contact. Damped, the dashpot's force is evaluated with velocities predicted to the step's \
         end, and a linear dashpot's force jumps to c v at first touch inside a step: an error of \
         O(ζ Δt/T) = {} at ζ = 0.6. The nominal-versus-clamped difference this check exists to see is \
         5e-2 at a nominal 0.5; {} separates the two.",
        tol((std::f64::consts::PI / steps).powi(2)),
        crate::report::format::sig(steps, 4),
        tol(0.6 / steps),
        tol(v)
    )
}
pub fn basis_tangential(v: f64, lever: f64) -> String {
    format!(
        "In gross sliding the friction sits at μ N throughout, so the tangential impulse is μ times the \
         normal one, μ (1 + e) m v_z, whatever the tangential spring. What is left: the restitution's \
         error; and for the spin, the lever arm (r or r − δ: δ_max/r is up to {} here). A code that \
         holds spring and dashpot together at the cap (LAMMPS' gran/hertz/history rule) misses here: \
         in the first steps of contact the dashpot alone exceeds μ N, the held spring turns against \
         the cap, and the rising k_t pushes the slip forward (1.2e-4 of the friction impulse at 35° \
         on Chung & Ooi's alumina, 1–4 % on glass at a nominal e of 0.7). A friction \
         impulse of μ m v_z (the restitution left out) errs by 50 %, a wrong moment of inertia by 25 %; \
         {} separates them.",
        tol(lever),
        tol(v)
    )
}
pub fn basis_rolling(v: f64) -> String {
    format!(
        "While the sphere slides the friction μ M g is constant and velocity Verlet integrates it exactly. \
         The slip time's reference includes the start-up of the tangential spring (k_t and γ_t at the \
         resting overlap, integrated to round-off until the spring reaches the cap): nanoseconds on a \
         stiff wall, 1.4 % of the slide at 0.05 m/s on E = 10 MPa. The ringing of the stuck spring once \
         it rolls (of order μ g/Ω against the rolling speed, damped by the dashpot) is what a correct \
         code differs by. A sphere rolling with a disk's inertia stops slipping 17 % later and rolls 7 % \
         slower; {} separates them.",
        tol(v)
    )
}

pub fn basis_bounce(v: f64) -> String {
    format!(
        "Against the exact bounces of the clamped linear dashpot with gravity during contact (each \
         contact in closed form, each flight a parabola): the flight is integrated exactly by velocity \
         Verlet and a parabola through three samples gives its apex exactly, so what is left is each \
         contact's first-touch error, which compounds as h_k ∝ e^{{2k}}. A code that ignores the clamp \
         rises to h₀ e^{{2k}} instead, 10 % low at the first apex of a nominal 0.9; {} separates them.",
        tol(v)
    )
}

impl ImpactSpec {
    /// The bouncing sphere of a run, in closed form.
    pub fn linear_bounce(&self, nominal: f64) -> Option<crate::analytic::impact::LinearBounce> {
        let b = self.bounce.as_ref()?;
        Some(crate::analytic::impact::LinearBounce {
            natural: (b.linear_stiffness / self.mass()).sqrt(),
            damping_ratio: LinearImpact::damping_for(nominal),
            gravity: b.gravity,
            height: b.height,
        })
    }

    pub fn from_raw(file: &Path, raw: RawImpactSpec) -> Result<Self, SpecError> {
        let v = Validator { file };
        v.identifier("id", &raw.id)?;
        v.text("title", &raw.title)?;
        v.text("reference", &raw.reference)?;
        v.bounded(
            "particle.diameter",
            raw.particle.diameter,
            crate::cases::common::DIAMETER,
        )?;
        v.bounded(
            "particle.density",
            raw.particle.density,
            crate::cases::common::DENSITY,
        )?;
        let m = &raw.material;
        v.bounded(
            "material.youngs_modulus",
            m.youngs_modulus,
            crate::cases::common::MODULUS,
        )?;
        v.bounded(
            "material.poisson_ratio",
            m.poisson_ratio,
            crate::cases::common::POISSON,
        )?;
        v.bounded("material.friction", m.friction, FRICTION)?;
        let max = crate::cases::common::MAX_LIST;
        let each = |field: &str, values: &[f64], bound: Bound| -> Result<(), SpecError> {
            v.list_len(field, values.len(), max)?;
            for (k, &x) in values.iter().enumerate() {
                v.bounded(&format!("{field}[{k}]"), x, bound)?;
            }
            v.distinct(field, values)
        };
        let distinct_names = |field: &str, names: Vec<&str>| -> Result<(), SpecError> {
            v.list_len(field, names.len(), max)?;
            for (k, n) in names.iter().enumerate() {
                if names[..k].contains(n) {
                    return Err(v.err(&format!("{field}[{k}]"), format!("\"{n}\" is listed twice")));
                }
            }
            Ok(())
        };
        if let Some(n) = &raw.normal {
            each("normal.speeds", &n.speeds, SPEED)?;
            distinct_names("normal.partners", n.partners.iter().map(|p| p.name()).collect())?;
        }
        if let Some(r) = &raw.restitution {
            v.bounded("restitution.speed", r.speed, SPEED)?;
            each("restitution.nominal", &r.nominal, NOMINAL)?;
            distinct_names("restitution.laws", r.laws.iter().map(|l| l.name()).collect())?;
            match (r.laws.contains(&DampingLaw::Linear), r.linear_stiffness) {
                (true, None) => {
                    return Err(v.err(
                        "restitution.linear_stiffness",
                        format!(
                            "missing: laws lists \"linear\", whose k_n it gives (allowed: {})",
                            crate::cases::common::STIFFNESS.describe()
                        ),
                    ))
                }
                (_, Some(k)) => {
                    v.bounded("restitution.linear_stiffness", k, crate::cases::common::STIFFNESS)?;
                }
                (false, None) => {}
            }
        }
        if let Some(o) = &raw.oblique {
            v.bounded("oblique.speed", o.speed, SPEED)?;
            v.bounded("oblique.restitution", o.restitution, NOMINAL)?;
            each("oblique.incidence_deg", &o.incidence_deg, INCIDENCE)?;
        }
        if let Some(f) = &raw.spinning {
            v.bounded("spinning.speed", f.speed, SPEED)?;
            v.bounded("spinning.restitution", f.restitution, NOMINAL)?;
            each("spinning.spins", &f.spins, SPIN)?;
        }
        if let Some(b) = &raw.bounce {
            v.bounded("bounce.height", b.height, HEIGHT)?;
            each("bounce.nominal", &b.nominal, NOMINAL)?;
            v.bounded(
                "bounce.linear_stiffness",
                b.linear_stiffness,
                crate::cases::common::STIFFNESS,
            )?;
            v.bounded("bounce.gravity", b.gravity, GRAVITY)?;
            if !(1..=MAX_BOUNCES).contains(&b.bounces) {
                return Err(v.err(
                    "bounce.bounces",
                    format!("{} is not allowed: must be 1 to {MAX_BOUNCES}", b.bounces),
                ));
            }
            // The sphere must still bounce clear of the wall at its last apex: its static sag
            // M g / k_n small against the heights judged.
            let sag = crate::cases::common::sphere_mass(0.5 * raw.particle.diameter, raw.particle.density)
                * b.gravity
                / b.linear_stiffness;
            let lowest = b.nominal.iter().cloned().fold(1.0, f64::min);
            let last = b.height * lowest.powi(2 * b.bounces as i32);
            if sag > 1e-2 * last {
                return Err(v.err(
                    "bounce.linear_stiffness",
                    format!(
                        "the static sag M g/k_n = {} m is over 1e-2 of the last apex judged ({} m): the sphere would come to rest rather than bounce (a stiffer spring, fewer bounces or a larger restitution)",
                        crate::spec::short(sag),
                        crate::spec::short(last)
                    ),
                ));
            }
        }
        if let Some(r) = &raw.rolling {
            each("rolling.speeds", &r.speeds, SPEED)?;
            v.bounded("rolling.gravity", r.gravity, GRAVITY)?;
            v.bounded("rolling.restitution", r.restitution, NOMINAL)?;
            if m.friction == 0.0 {
                return Err(v.err(
                    "material.friction",
                    "0 is not allowed with [rolling]: without friction the sphere never stops slipping",
                ));
            }
        }
        if raw.normal.is_none()
            && raw.restitution.is_none()
            && raw.oblique.is_none()
            && raw.spinning.is_none()
            && raw.bounce.is_none()
            && raw.rolling.is_none()
        {
            return Err(v.err(
                "normal",
                "the case has no family: give at least one of [normal], [restitution], [oblique], [spinning], [bounce], [rolling]",
            ));
        }
        let contact_steps = raw
            .numerics
            .as_ref()
            .and_then(|n| n.contact_steps)
            .unwrap_or(DEFAULT_CONTACT_STEPS);
        v.bounded("numerics.contact_steps", contact_steps, CONTACT_STEPS)?;
        if contact_steps.fract() != 0.0 {
            return Err(v.err(
                "numerics.contact_steps",
                format!("{contact_steps} is not a whole number of steps"),
            ));
        }
        let tolerances = ImpactTolerances::from_file(&v, &raw.tolerances)?;
        let mut t = tolerances.clone();
        for (field, value) in t.fields_mut() {
            crate::cases::common::check_tolerance(
                &v,
                &format!("tolerances.{field}"),
                *value,
                CEILING,
                WHY_CEILING,
            )?;
        }
        let spec = ImpactSpec {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            diameter: raw.particle.diameter,
            density: raw.particle.density,
            youngs_modulus: m.youngs_modulus,
            poisson_ratio: m.poisson_ratio,
            friction: m.friction,
            wall: m.wall,
            normal: raw.normal,
            restitution: raw.restitution,
            oblique: raw.oblique,
            spinning: raw.spinning,
            bounce: raw.bounce,
            rolling: raw.rolling,
            contact_steps,
            tolerances,
            notes: raw.notes,
        };
        // Every run's contact must stay a small-strain contact: the fastest impact's δ_max.
        for run in spec.runs() {
            let s = spec.setup(&run);
            let ratio = s.reference_overlap / spec.radius();
            if !(ratio.is_finite() && ratio < 0.02) {
                return Err(v.err(
                    s.speed_field,
                    format!(
                        "{}: the impact overlaps by {} of the radius, beyond a small-strain contact (allowed < 0.02: a slower impact or a stiffer material)",
                        run.label(),
                        crate::spec::short(ratio)
                    ),
                ));
            }
            // The health check stops a run whose sphere moves by more than an admissible overlap in
            // a step: refused here, before any run is lost.
            let moved = spec.top_speed(&run) * s.dt / spec.radius();
            if moved >= crate::engine::MAX_OVERLAP_RATIO {
                let needed = (spec.contact_steps * moved / crate::engine::MAX_OVERLAP_RATIO).ceil();
                return Err(v.err(
                    s.speed_field,
                    format!(
                        "{}: the sphere would move by {} of its radius in a step ({} s at contact_steps = {}), above the {} whose contacts are resolved (allowed: a slower run, or numerics.contact_steps ≥ {needed})",
                        run.label(),
                        crate::spec::short(moved),
                        crate::spec::short(s.dt),
                        spec.contact_steps,
                        crate::engine::MAX_OVERLAP_RATIO,
                    ),
                ));
            }
            if let Some(limit) = spec.rolling_step_limit(&run) {
                if s.dt >= limit.dt || limit.dt.is_nan() {
                    let needed = (spec.contact_steps * s.dt / limit.dt).ceil();
                    return Err(v.err(
                        "numerics.contact_steps",
                        format!(
                            "{}: a rolling run steps its normal period at rest {} times ({} × contact_steps), a step of {} s, above its {} limit {} s at the resting overlap (allowed ≥ {needed}, or leave out [rolling])",
                            run.label(),
                            crate::spec::short(spec.contact_steps * ROLLING_STEP_FRACTION),
                            ROLLING_STEP_FRACTION,
                            crate::spec::short(s.dt),
                            limit.mode,
                            crate::spec::short(limit.dt),
                        ),
                    ));
                }
            }
            if s.planned_steps() > crate::cases::common::MAX_STEPS {
                return Err(v.err(
                    "numerics.contact_steps",
                    format!(
                        "{} needs {} steps",
                        run.label(),
                        crate::spec::short(s.planned_steps())
                    ),
                ));
            }
        }
        Ok(spec)
    }
}
