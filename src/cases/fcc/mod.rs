//! Case `fcc-triaxial`: a face-centred-cubic array of equal spheres in a deformable periodic cell,
//! rotations blocked, compressed normal to its square layers (z) while the lateral stresses are
//! servo-controlled (seed section 3), against Thornton (1979).
//!
//! The lattice: square layers of k × k spheres at in-layer spacing a, layers a/√2 apart, odd layers
//! shifted by (a/2, a/2); each sphere touches 4 neighbours in its layer and 4 above and 4 below.
//! Every sphere of a perfect lattice under homogeneous strain sees the same surroundings, with a
//! neighbour at −l for each one at +l: the contact forces on it cancel, so the particles stay on the
//! affine field and the stress is an algebraic function of the cell's strain history. The response
//! is therefore rate-independent but for viscous contact damping (none unless a restitution is
//! given); the inertial number is recorded all the same.

use std::path::Path;

use indicatif::ProgressBar;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::{json, Value};

use crate::analytic::{hertz, thornton};
use crate::cases::common::{GivenTolerance, RunError, Tolerances};
use crate::cases::{Case, CaseKind, RunOptions};
use crate::check::{Check, Tolerance};
use crate::engine::{Cell, Dimension, HertzMindlin, PhaseTimes, StressServo, Wall, World};
use crate::outcome::{Column, Outcome, Params, Run, Series};
use crate::plan::{self, Plan};
use crate::report::format::tol;
use crate::report::Presentation;
use crate::spec::{Bound, Common, SpecError, Validator};

pub mod bounded;
mod exact;
mod figures;
mod grade;
mod judge;
pub mod report;
mod simulate;
mod validate;

pub use judge::*;
pub use simulate::*;

/// The `fcc-triaxial` kind.
pub struct Kind;

/// The kind's narrative template.
pub const TEMPLATE: &str = include_str!("../../../templates/cases/fcc-triaxial.html");

impl CaseKind for Kind {
    fn name(&self) -> &'static str {
        "fcc-triaxial"
    }

    fn allowed(&self, field: &str) -> Option<String> {
        allowed(field)
    }

    fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
        let raw: RawFccSpec = crate::spec::typed(path, text, allowed)?;
        Ok(Box::new(FccSpec::from_raw(path, raw)?))
    }
}

impl Case for FccSpec {
    fn common(&self) -> &Common {
        &self.common
    }

    fn apply(&mut self, options: &RunOptions) {
        self.full = options.full;
    }

    fn declare_spring(&mut self, spring: crate::analytic::affine::TangentialSpring) -> Result<(), String> {
        self.tangential_spring = spring;
        Ok(())
    }

    fn plan(&self, threads: usize) -> Plan {
        self.work(threads)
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
        grade::series_columns(self)
    }

    fn complete(&self, label: &str, series: &mut Series) -> Result<Vec<String>, String> {
        grade::complete(self, label, series)
    }

    fn contact_columns(
        &self,
        label: &str,
        contacts: &[crate::grade::contacts::ContactSet],
    ) -> Result<Vec<(Column, Vec<f64>, String)>, String> {
        grade::contact_columns(self, label, contacts)
    }

    fn compare_figures(&self, codes: &[(String, Outcome)]) -> Vec<crate::report::figure::Figure> {
        grade::compare(self, codes)
    }
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// σxx = σyy = p0.
    Axisymmetric,
    /// εyy fixed, σxx = p0.
    PlaneStrain,
    /// σxx = p0, σyy such that b = (σyy − σxx)/(σzz − σxx) holds its target.
    TrueTriaxial,
}

impl Mode {
    /// The mode a run's `mode` parameter names.
    pub fn from_name(name: &str) -> Option<Mode> {
        [Mode::Axisymmetric, Mode::PlaneStrain, Mode::TrueTriaxial]
            .into_iter()
            .find(|m| m.name() == name)
    }

    /// Thornton's peak σzz/σxx of rigid spheres in this mode (true triaxial at `b`).
    pub fn rigid_ratio(self, mu: f64, b: f64) -> f64 {
        match self {
            Mode::Axisymmetric => thornton::axisymmetric_ratio(mu),
            Mode::PlaneStrain => thornton::plane_strain_ratios(mu).0,
            Mode::TrueTriaxial => thornton::true_triaxial_ratio(mu, b),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Mode::Axisymmetric => "axisymmetric",
            Mode::PlaneStrain => "plane_strain",
            Mode::TrueTriaxial => "true_triaxial",
        }
    }
}

/// How the sample is bounded along z, the loading axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// Periodic on all three axes; the cell's z length follows the axial strain rate.
    Periodic,
    /// Periodic laterally, between two rigid frictionless walls normal to z that move at the
    /// axial strain rate.
    WallsZ,
    /// Between the same walls with no lateral periodicity: a block with free {100} lateral faces
    /// whose spheres carry the confining pressure as forces (O'Donovan 2013, Trubal's set-up).
    Bounded,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParticle {
    diameter: f64,
    density: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    per_layer: usize,
    layers: usize,
    boundary: String,
    reduced_per_layer: Option<usize>,
    reduced_layers: Option<usize>,
    /// A sample-size study: several [per_layer, layers] at the study's full sizes, and the
    /// reduced list the default run uses.
    sizes: Option<Vec<[usize; 2]>>,
    reduced_sizes: Option<Vec<[usize; 2]>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLoading {
    confining_stress: f64,
    strain_rate: f64,
    /// The rate of the reduced sample, where it differs (wall-driven columns: the same strain
    /// per wave transit).
    reduced_strain_rate: Option<f64>,
    axial_strain: f64,
    modes: Vec<Mode>,
    #[serde(default)]
    b: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    friction: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNumerics {
    rayleigh_fraction: Option<f64>,
    timestep: Option<f64>,
    #[serde(default)]
    local_damping: f64,
    output_points: Option<usize>,
    /// Extra runs at these fractions of the critical step (first friction, mode and size).
    #[serde(default)]
    timestep_study: Vec<f64>,
    /// Extra runs at these confining stresses, Pa (largest friction, first mode and size).
    #[serde(default)]
    confining_study: Vec<f64>,
}

/// Pass/fail tolerances, set to grade any correct code (see the `basis_*` texts).
#[derive(Clone, Debug, PartialEq)]
pub struct FccTolerances {
    /// Relative, peak σzz/σxx against the rigid-sphere value.
    pub peak_rigid: f64,
    /// Relative, peak σzz/σxx against the geometry-corrected value (axisymmetric).
    pub peak_corrected: f64,
    /// Relative, σyy/σxx at the peak in plane strain.
    pub intermediate: f64,
    /// Absolute, max |σxx/p0 − 1| during shear.
    pub servo: f64,
    /// Absolute, max |σzz(walls)/σzz(interior) − 1| after the walls' ramp (wall-bounded columns).
    pub walls: f64,
    /// Absolute, rms relative deviation from the geometry-corrected value over the sliding plateau.
    pub plateau: f64,
    /// Relative, σzz/σxx against the exact affine reference (periodic cells), at the peak, and
    /// along the path beyond twice the sample's servo error.
    pub exact: f64,
    /// Absolute, of p0: each stress component against the contact law driven through the run's
    /// recorded cell; the interpolation's estimated error between samples is added.
    pub strain_driven: f64,
    /// Absolute, max |σ_ii/p0 − 1| of a bounded block's inner part under isotropic p0.
    pub isotropic: f64,
    /// Why the case file sets the fields it sets, by field.
    pub reasons: std::collections::BTreeMap<String, String>,
}

impl Tolerances for FccTolerances {
    fn fields_mut(&mut self) -> Vec<(&'static str, &mut f64)> {
        vec![
            ("peak_rigid", &mut self.peak_rigid),
            ("peak_corrected", &mut self.peak_corrected),
            ("intermediate", &mut self.intermediate),
            ("servo", &mut self.servo),
            ("walls", &mut self.walls),
            ("plateau", &mut self.plateau),
            ("exact", &mut self.exact),
            ("strain_driven", &mut self.strain_driven),
            ("isotropic", &mut self.isotropic),
        ]
    }
    fn reasons_mut(&mut self) -> &mut std::collections::BTreeMap<String, String> {
        &mut self.reasons
    }
    fn reasons(&self) -> &std::collections::BTreeMap<String, String> {
        &self.reasons
    }
}

impl Default for FccTolerances {
    fn default() -> Self {
        FccTolerances {
            peak_rigid: 2e-3,
            peak_corrected: 2e-4,
            intermediate: 2e-3,
            servo: 5e-4,
            walls: 2e-3,
            plateau: 1e-4,
            exact: 1e-5,
            strain_driven: 1e-6,
            isotropic: 1e-9,
            reasons: Default::default(),
        }
    }
}

/// Why each tolerance has its value, stated with the value applied (the report and results.json
/// carry these sentences). Where a run's tolerance adds a measured term, the check says how.
pub fn basis_rigid(v: f64) -> String {
    format!(
        "Thornton's value is for rigid spheres. A compliant lattice departs from it: its inter-layer \
         normals tilt from 45° by an angle of order δ/d, amplified by the denominator sin θ − μ cos θ, \
         and where the sliding direction differs from the elastic one the friction turns into it over \
         a slip of about μ f / k_t. The exact reference measures that departure at the run's peak \
         (each check says by how much); the tolerance is that departure plus {} for what a code may \
         add.",
        tol(v)
    )
}
pub fn basis_rigid_walls(v: f64) -> String {
    format!(
        "Thornton's value is for rigid spheres; compliant contacts tilt the inter-layer normals away \
         from 45° by an angle of order δ/d, amplified by the denominator sin θ − μ cos θ. Between walls \
         the column's interior is the lattice: the exact reference of the periodic lattice under the \
         run's material, loading and step, at the lateral stress the interior carries at the peak (not \
         the p0 held on the whole sample, whose end layers touch a wall instead of four spheres), measures that \
         departure (each check says by how much), and the tolerance is that departure plus {} for what \
         the boundary and a code may add.",
        tol(v)
    )
}
pub fn basis_corrected(v: f64, servo: f64) -> String {
    format!(
        "Against the same failure mechanism evaluated for the deformed cell at the peak (inter-layer \
         normals from the actual spacings, sliding directions from the actual strain rates, in-layer x \
         contacts open), only the discretisation of the loading and the servo's error at the peak sample \
         remain; at the peak the servo has usually settled far inside the {} it is held to over the \
         shear, and {} admits what is left. In a periodic cell twice the servo's error at the peak \
         sample is added (a σxx off by e moves σzz/σxx by at most 2e): where a contact family starts \
         sliding at that sample the servo is still catching up. The mechanism assumes the \
         friction aligned with the sliding direction; where that direction differs from the elastic \
         one (plane strain, true triaxial) the friction turns into it over a slip of about μ f / k_t \
         and the peak falls inside that turn. The exact reference measures what that costs at the \
         sample (`friction_turning`, each check says by how much), and the tolerance adds it.",
        tol(servo),
        tol(v)
    )
}
pub fn basis_intermediate(v: f64) -> String {
    format!(
        "In plane strain the in-layer y contacts neither open nor slide: they keep the force of their \
         fixed overlap (the isotropic one), which adds about p0/2 to σyy beyond the rigid-sphere value \
         √3/(√3 − 2√2μ) of the PFC manual. Compared with the inter-layer part at the cell's geometry \
         plus that contact force; {} for what a code may add, plus what the friction's turn into the \
         plane-strain sliding direction does to σyy (measured on the exact reference at the peak, \
         `friction_turning`).",
        tol(v)
    )
}
/// A yes/no check (1 or 0) is judged against 1 with this absolute tolerance.
pub const YES_NO: f64 = 0.5;
pub fn basis_instability() -> String {
    format!(
        "Velocity Verlet is unstable above 2/ω_max: above the isotropic lattice's critical step (1.20 \
         times the stated Δt_crit, which takes the stiffness at 3 f0) the lattice's round-off grows by \
         a factor above 2 per step from the first step, and must be caught (overlap beyond 5 % of the \
         radius, a cell the servo loses, or a non-finite state) and reported, never judged as a \
         result: the check is 1 when the run was caught and 0 when it was not, against 1 within {}. \
         Between 1 and 1.20 Δt_crit whether a run goes unstable depends on how far the shear stiffens \
         the fastest mode's contacts: one that completes is judged as any run, one that is caught has \
         nothing to judge.",
        tol(YES_NO)
    )
}
pub fn basis_stopped() -> String {
    format!(
        "A run below the critical step that stops before its end (an instability caught, a \
         consolidation that does not settle, a cell the servo loses) has no peak to judge: it is one \
         failed check (0 against 1 within {}), its reason in the run's summary, and the case's other \
         runs are judged as usual.",
        tol(YES_NO)
    )
}
pub fn basis_servo(v: f64, peak_rigid: f64) -> String {
    let effect = 2.0 * v;
    format!(
        "The seed asks for σxx held at p0. A σxx off by e moves σzz/σxx by at most 2e (the lattice's \
         cross stiffness is below its direct one): {} at the {} allowed here, {} the {} the rigid \
         peak allows a code. Judged while the lattice stays homogeneous, as the peak is.",
        tol(effect),
        tol(v),
        if effect <= peak_rigid { "within" } else { "beyond" },
        tol(peak_rigid)
    )
}
/// Why `b_at_peak` allows twice the servo's tolerance; `reason` is the case file's for the servo's.
pub fn basis_b(servo: f64, reason: Option<&str>) -> String {
    let set = reason.map_or(String::new(), |r| {
        format!(" (the case file sets the servo's {}: {r})", tol(servo))
    });
    format!(
        "b = (σyy − σxx)/(σzz − σxx) is held by the servo on σyy; the errors of σyy and σxx, each \
         within the servo's {}{set} of p0, move it by at most their sum over σzz − σxx, which exceeds \
         p0 at the peak: twice the servo's tolerance, {}.",
        tol(servo),
        tol(2.0 * servo)
    )
}
pub fn basis_walls(v: f64) -> String {
    format!(
        "In a quasi-static column the force on each wall per area is the interior's σzz. Waves of the \
         loading make the two differ; the run's kinetic energy is held under 1e-6 of the elastic \
         energy, which bounds wave stresses at about 1e-3 relative: {} allows that and the difference \
         between an instantaneous wall force and a volume average.",
        tol(v)
    )
}
pub fn basis_exact(v: f64) -> String {
    format!(
        "The exact reference integrates the contact law over the affine lattice in the run's own \
         strain per step, solving the mode's stress conditions at every step, with no dynamics: the \
         run and it then differ only by the servo's error at that sample (a σxx off by e moves σzz/σxx \
         by at most 2e, the lattice's cross stiffness being below its direct one), the reference's \
         interpolation between its steps and the stress of the inertial number (about I², 1e-8). {} \
         admits those at the peak, where the servo has usually settled; twice the peak sample's servo \
         error is added for where it has not (a contact family starting to slide at that sample), \
         and along the whole path the check takes what exceeds twice the sample's own servo error, \
         over the samples whose fluctuating kinetic energy q (over the elastic) keeps √q, the stress \
         it may move, under the tolerance. What the step itself costs against the \
         continuous law (halving it) is stated beside the check, not charged to the run.",
        tol(v)
    )
}
pub fn basis_strain_driven(v: f64) -> String {
    format!(
        "The run's recorded cell (in-layer and layer spacings, stretching rates), fed through the \
         contact law, gives the stresses the run must carry whatever its servo did: this isolates the \
         force computation from the control. Between samples the path is interpolated in the layer \
         spacing, by the cubic with the recorded slopes at both ends (Hermite's) where the rates are \
         recorded; since the friction's history depends on the path's shape, that costs an error \
         which the same comparison at half the sample density bounds (the error falls at least in \
         proportion to the sample spacing). Where contacts start or stop sliding between two samples \
         the servo turns the path within a few steps: that interval follows the tangents at its ends \
         to where they meet, and what the same replay with the interval taken smooth gives instead \
         is added to the bound, since the record does not say which is nearer (this engine records \
         an extra sample where the count of sliding contacts changes). With contact dashpots the comparison stops at the first \
         sample where a contact slides: a sliding contact's spring keeps its dashpot's share of the \
         force at the step it slides, so from there on the stress depends on the strain rates \
         between samples, which the record does not hold (the exact reference, run at the run's own \
         steps, judges the whole path). {} of p0 is added for the quasi-static error of the run.",
        tol(v)
    )
}
pub fn basis_isotropic(v: f64) -> String {
    format!(
        "A face sphere carries p0 on the facets of its Voronoi cell (the lattice's rhombic \
         dodecahedron) that face its missing neighbours: exactly the force those neighbours' \
         contacts carry in the lattice under isotropic p0, so the perfect block between its walls is \
         in equilibrium and its inner part is at p0 on every axis but for round-off (positions of \
         order d resolve the overlap δ ≈ 6e-5 d to about 1e-12 of itself). {} allows that; shares \
         that miss a facet, such as the face's own square cells, leave the block at 0.90 p0 \
         (measured).",
        tol(v)
    )
}
pub fn basis_plateau(v: f64) -> String {
    format!(
        "Once every inter-layer contact slides, the ratio is fixed by μ and the contact angle alone; \
         what it deviates by measures the engine's tangential history under deformation (a code whose \
         springs miss the cell's deformation stays at the frictionless 2). The tolerance is {}, plus \
         the friction's turn into a new sliding direction measured on the exact reference over the \
         same samples (rms).",
        tol(v)
    )
}

/// Largest lattice dimensions: k² L stays far inside usize, and the memory bound refuses long
/// before these are reached.
pub const MAX_PER_LAYER: usize = 2000;
pub const MAX_LAYERS: usize = 20_000;
/// Entries of a sample-size study.
pub const MAX_SIZES: usize = 20;
/// Overlap of the isotropic state over the diameter: Hertz's small-strain law above, and below the
/// resolution of a position of order d in double precision (the contact force would be round-off).
pub const OVERLAP: Bound = Bound::closed(1e-9, 0.02, "of the diameter");
/// Plane strain and true triaxial: the rigid ratio 2(√3 + √2μ)/(√3 − 2√2μ) diverges at
/// μ = √3/(2√2) ≈ 0.612, and its sensitivity to the overlap's tilt of the contact normals grows as
/// 1/(√3 − 2√2μ): at 0.45 the ratio is 10.3 and the sensitivity 3.8 times that at μ = 0, at 0.6 it is
/// 147 and 49 times. Beyond 0.45 no tolerance on the rigid value serves.
pub const MAX_FRICTION_PLANE: f64 = 0.45;
/// Relative tolerances: the peak ratio changes by 2/(1 − μ²) ≥ 2 % per 0.01 of μ.
pub const CEILING: f64 = 0.02;
const WHY_CEILING: &str = "the peak changes by at least 2 % for 0.01 of μ (d ln R/dμ = 2/(1 − μ²)), and a looser tolerance cannot tell μ to its second decimal";

/// What each field of an FCC case file allows, for type errors and missing keys.
pub fn allowed(field: &str) -> Option<String> {
    let bound = |b: Bound| Some(b.describe());
    let size = format!("an integer, per_layer in [3, {MAX_PER_LAYER}], layers even in [4, {MAX_LAYERS}]");
    match field {
        "id" => Some("1–80 characters of a–z, 0–9, '-' or '_'".into()),
        "title" | "reference" => Some("a non-empty string".into()),
        "particle" => Some("a table with diameter and density".into()),
        "particle.diameter" => bound(crate::cases::common::DIAMETER),
        "particle.density" => bound(crate::cases::common::DENSITY),
        "contact" | "contact.model" => Some(
            "model = \"hertz-mindlin\" with youngs_modulus or shear_modulus, poisson_ratio and an optional restitution".into(),
        ),
        "contact.youngs_modulus" | "contact.shear_modulus" => bound(crate::cases::common::MODULUS),
        "contact.poisson_ratio" => bound(crate::cases::common::POISSON),
        "contact.restitution" => bound(crate::cases::common::RESTITUTION),
        "sample" => Some("a table with per_layer, layers and boundary".into()),
        "sample.boundary" => Some("\"periodic\", \"walls-z\" or \"bounded\"".into()),
        f if f.starts_with("sample.sizes") || f.starts_with("sample.reduced_sizes") => Some(format!(
            "a list of 1 to {MAX_SIZES} [per_layer, layers] pairs of different sphere counts, each {size}"
        )),
        f if f.starts_with("sample.") => Some(size),
        "loading" => Some("a table with confining_stress, strain_rate, axial_strain and modes".into()),
        "loading.confining_stress" => Some("a number > 0 Pa whose isotropic overlap is 1e-9 to 0.02 of the diameter".into()),
        "loading.strain_rate" | "loading.reduced_strain_rate" => Some("a finite number > 0 1/s".into()),
        "loading.axial_strain" => Some("a number in (0, 0.2]".into()),
        f if f.starts_with("loading.modes") => Some(
            "a list of \"axisymmetric\", \"plane_strain\", \"true_triaxial\"".into(),
        ),
        f if f.starts_with("loading.b") => Some(format!("a list of up to {} numbers in [0, 1]", crate::cases::common::MAX_LIST)),
        "sweep" => Some("a table with friction".into()),
        f if f.starts_with("sweep.friction") => Some(format!(
            "a list of 1 to {} coefficients in [0, 0.6] ([0, {MAX_FRICTION_PLANE}] with plane_strain or true_triaxial)",
            crate::cases::common::MAX_LIST
        )),
        "numerics" => Some("a table with rayleigh_fraction or timestep".into()),
        "numerics.rayleigh_fraction" => Some("a number in (0, 10], the step at most the lattice's critical one".into()),
        "numerics.timestep" => Some("a number > 0 s, at most the lattice's critical step".into()),
        "numerics.local_damping" => Some("a number in [0, 1)".into()),
        "numerics.output_points" => Some("an integer in [10, 100000], at most the steps of a run".into()),
        f if f.starts_with("numerics.timestep_study") => Some(format!(
            "a list of up to {} fractions of the critical step in (0, 4]",
            crate::cases::common::MAX_LIST
        )),
        f if f.starts_with("numerics.confining_study") => Some(format!(
            "a list of up to {} stresses in (0, 1e8] Pa",
            crate::cases::common::MAX_LIST
        )),
        f if f.starts_with("tolerances") => crate::cases::common::tolerance_hint(f, &format!("(0, {CEILING}]")),
        f if f.starts_with("notes") => Some("a table of strings".into()),
        _ => None,
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFccSpec {
    id: String,
    kind: String,
    title: String,
    reference: String,
    particle: RawParticle,
    contact: crate::cases::common::RawContact,
    sample: RawSample,
    loading: RawLoading,
    sweep: RawSweep,
    numerics: RawNumerics,
    #[serde(default)]
    tolerances: std::collections::BTreeMap<String, GivenTolerance>,
    #[serde(default)]
    notes: std::collections::BTreeMap<String, String>,
}

#[derive(Clone, Debug)]
pub struct FccSpec {
    pub common: Common,
    pub diameter: f64,
    pub density: f64,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub restitution: f64,
    /// Full size from the study, and the reduced default.
    pub per_layer: usize,
    pub layers: usize,
    pub reduced: (usize, usize),
    pub boundary: Boundary,
    /// Sample sizes (per_layer, layers) run at full size and by default.
    pub sizes_full: Vec<(usize, usize)>,
    pub sizes_reduced: Vec<(usize, usize)>,
    pub confining_stress: f64,
    pub strain_rate: f64,
    pub reduced_strain_rate: Option<f64>,
    pub axial_strain: f64,
    pub modes: Vec<Mode>,
    pub b: Vec<f64>,
    pub friction: Vec<f64>,
    pub rayleigh_fraction: Option<f64>,
    pub timestep: f64,
    pub local_damping: f64,
    pub output_points: usize,
    pub timestep_study: Vec<f64>,
    pub confining_study: Vec<f64>,
    pub tolerances: FccTolerances,
    pub notes: std::collections::BTreeMap<String, String>,
    /// Run the study's full sample rather than the reduced one.
    pub full: bool,
    /// The tangential spring the exact reference integrates: the case's (total), or the one a
    /// graded code declares.
    pub tangential_spring: crate::analytic::affine::TangentialSpring,
}

impl FccSpec {
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    pub fn mass(&self) -> f64 {
        crate::cases::common::sphere_mass(self.radius(), self.density)
    }

    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    pub fn rayleigh_step(&self) -> f64 {
        hertz::rayleigh_timestep(
            self.radius(),
            self.density,
            self.shear_modulus(),
            self.poisson_ratio,
        )
    }

    pub fn law(&self, mu: f64) -> HertzMindlin {
        crate::cases::common::hertz_mindlin(self.youngs_modulus, self.poisson_ratio, self.restitution, mu)
    }

    /// Sample sizes in use: (spheres per row, layers).
    /// Spheres of a sample of `size`: k² L, or k² L / 2 for a bounded block (k sites a side,
    /// every other one occupied).
    pub fn spheres(&self, size: (usize, usize)) -> usize {
        match self.boundary {
            Boundary::Bounded => bounded::Block::count(size.0, size.1),
            _ => size.0 * size.0 * size.1,
        }
    }

    pub fn sizes(&self) -> &[(usize, usize)] {
        if self.full {
            &self.sizes_full
        } else {
            &self.sizes_reduced
        }
    }

    /// Contact force and overlap of the isotropic state: σ = 2√2 f / l² with l = d − δ.
    pub fn isotropic_contact(&self) -> (f64, f64) {
        let law = self.law(0.0);
        let r_star = self.diameter / 4.0;
        let mut delta = 0.0;
        for _ in 0..100 {
            let l = self.diameter - delta;
            let f = self.confining_stress * l * l / (2.0 * 2f64.sqrt());
            delta = hertz::static_overlap(f, law.e_star, r_star);
        }
        let l = self.diameter - delta;
        (self.confining_stress * l * l / (2.0 * 2f64.sqrt()), delta)
    }

    /// Overlap of a sphere on a wall (of the same material) that carries the z components of four
    /// isotropic inter-layer contacts, 2√2 f.
    pub fn wall_overlap(&self) -> f64 {
        let (f, _) = self.isotropic_contact();
        hertz::static_overlap(2.0 * 2f64.sqrt() * f, self.law(0.0).e_star, self.radius())
    }

    /// Critical step of the lattice with rotations blocked: 2/ω_max, ω_max² = 8(k_n + k_t)/m (plain
    /// velocity Verlet, no damping), with the stiffnesses at three times the isotropic contact force
    /// (the axial contacts load up in shear). The time-step study's fractions, the peers' decks
    /// (which leave local damping out) and the walls' ramp use it; what this engine's runs may
    /// take is `engine_critical_step`.
    pub fn critical_step(&self) -> f64 {
        self.textbook_step_at(3.0)
    }

    /// The same with all twelve contacts at f0, where every run starts. A step above it is
    /// unstable from the first step, whatever the size (Hertz: ω ∝ f^(1/6), so it is
    /// 3^(1/6) = 1.20 times `critical_step`); between the two, whether a run goes unstable depends
    /// on how far its shear stiffens the contacts of the fastest mode.
    pub fn isotropic_critical_step(&self) -> f64 {
        self.textbook_step_at(1.0)
    }

    fn textbook_step_at(&self, force_factor: f64) -> f64 {
        let c = crate::engine::ContactLaw::coefficients(
            &self.law(0.0),
            self.overlap_at(force_factor),
            self.diameter / 4.0,
            self.mass() / 2.0,
        );
        2.0 / (8.0 * (c.normal_stiffness + c.tangential_stiffness) / self.mass()).sqrt()
    }

    fn overlap_at(&self, force_factor: f64) -> f64 {
        let (f, _) = self.isotropic_contact();
        hertz::static_overlap(force_factor * f, self.law(0.0).e_star, self.diameter / 4.0)
    }

    /// The critical step of this engine's integrator on the lattice, stiffnesses at 3 f0: see
    /// `LatticeLimit`. The case's own time step must be below it.
    pub fn engine_critical_step(&self) -> f64 {
        self.lattice_limit().at(self.overlap_at(3.0))
    }

    /// The same at f0: above it this engine's run is unstable from its first step.
    pub fn engine_isotropic_critical_step(&self) -> f64 {
        self.lattice_limit().at(self.overlap_at(1.0))
    }

    /// This engine's critical step as a function of the contacts' overlap: Hertz–Mindlin's
    /// k_t/k_n and c_t/c_n do not depend on it, so the zone is searched once.
    pub fn lattice_limit(&self) -> LatticeLimit {
        let law = self.law(0.0);
        let probe = crate::engine::ContactLaw::coefficients(
            &law,
            1e-3 * self.diameter,
            self.diameter / 4.0,
            self.mass() / 2.0,
        );
        let viscous = crate::engine::ContactLaw::viscous(&law);
        let counted = if viscous || self.local_damping > 0.0 {
            2.0
        } else {
            1.0
        };
        LatticeLimit {
            law,
            radius: self.diameter / 4.0,
            mass: self.mass(),
            stiffness: thornton::fcc_max_stiffness(
                1.0,
                counted * probe.tangential_stiffness / probe.normal_stiffness,
            ),
            damping: if viscous {
                thornton::fcc_max_stiffness(1.0, probe.tangential_damping / probe.normal_damping)
            } else {
                0.0
            },
            amplified: 1.0 + self.local_damping,
        }
    }

    /// The case at another confining stress. The strain to the peak scales with the overlap,
    /// δ ∝ p0^(2/3): a higher p0 runs to a larger axial strain, a lower one at a lower rate, so
    /// that the strain per step stays the same fraction of the strain to the peak (the servo's
    /// error at the onset of sliding is proportional to it).
    pub fn at_stress(&self, p0: f64) -> FccSpec {
        let mut s = self.clone();
        let scale = (p0 / self.confining_stress).powf(2.0 / 3.0);
        s.axial_strain *= scale.max(1.0);
        s.strain_rate *= scale.min(1.0);
        s.reduced_strain_rate = s.reduced_strain_rate.map(|r| r * scale.min(1.0));
        s.confining_stress = p0;
        s
    }

    /// Axial strain rate of the runs (1/s): the study's, or the reduced sample's.
    pub fn rate(&self) -> f64 {
        match self.reduced_strain_rate {
            Some(r) if !self.full => r,
            _ => self.strain_rate,
        }
    }

    pub fn steps(&self) -> u64 {
        (self.axial_strain / (self.rate() * self.timestep)).ceil() as u64
    }

    /// The runs: every size, mode and friction (true triaxial once per b).
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut out = Vec::new();
        for &size in self.sizes() {
            for &mode in &self.modes {
                for &mu in &self.friction {
                    let bs: Vec<Option<f64>> = match mode {
                        Mode::TrueTriaxial => self.b.iter().map(|&b| Some(b)).collect(),
                        _ => vec![None],
                    };
                    out.extend(bs.into_iter().map(|b| RunSpec {
                        mu,
                        mode,
                        b,
                        size,
                        timestep_fraction: None,
                        confining_stress: None,
                    }));
                }
            }
        }
        for &f in &self.timestep_study {
            out.push(RunSpec {
                mu: self.friction[0],
                mode: self.modes[0],
                b: self
                    .b
                    .first()
                    .copied()
                    .filter(|_| self.modes[0] == Mode::TrueTriaxial),
                size: self.sizes()[0],
                timestep_fraction: Some(f),
                confining_stress: None,
            });
        }
        let most = self.friction.iter().copied().fold(0.0, f64::max);
        for &p in &self.confining_study {
            out.push(RunSpec {
                mu: most,
                mode: self.modes[0],
                b: None,
                size: self.sizes()[0],
                timestep_fraction: None,
                confining_stress: Some(p),
            });
        }
        out
    }
}

/// Steps of an isotropic consolidation, for the plan: 50 to 600 in the shipped cases; it is
/// abandoned past 20,000.
pub(super) const CONSOLIDATION_ESTIMATE: u64 = 600;

impl FccSpec {
    /// Work and memory of every run; memory for one run per thread alive at once, the largest first.
    pub fn work(&self, threads: usize) -> Plan {
        let runs = self.runs();
        let mut total = 0.0;
        let mut largest = 0.0f64;
        let mut largest_shares = 1;
        let mut samples = 0.0;
        let mut sizes: Vec<f64> = Vec::new();
        for run in &runs {
            let spec = run.spec(self);
            let n = self.spheres(run.size) as f64;
            let steps = (spec.steps() + CONSOLIDATION_ESTIMATE) as f64;
            total += n * steps;
            if n * steps > largest {
                largest = n * steps;
                let spheres = self.spheres(run.size);
                largest_shares = spheres.div_ceil(crate::engine::neighbors::block_size(spheres));
            }
            samples += (spec.output_points as f64).min(steps) * columns(spec.boundary).len() as f64;
            sizes.push(n);
        }
        sizes.sort_by(|a, b| b.total_cmp(a));
        let alive: f64 = sizes.iter().take(threads.max(1)).sum();
        let biggest = sizes.first().copied().unwrap_or(1.0);
        Plan {
            particle_steps: total,
            largest_run: largest,
            largest_shares,
            runs: runs.len(),
            samples,
            peak_bytes: plan::BASE_BYTES + alive * plan::BYTES_PER_PARTICLE + samples * plan::BYTES_PER_SAMPLE,
            rate: plan::fcc_rate(biggest),
            work_fields: "sample.per_layer/layers (or sample.reduced_*, sample.sizes), loading.axial_strain / (loading.strain_rate × numerics.timestep), and the runs of sweep.friction, loading.modes, loading.b and the numerics studies",
            memory_fields: "sample.per_layer × per_layer × layers (or their reduced_ and sizes forms) and --threads",
        }
    }
}

/// One test of a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpec {
    pub mu: f64,
    pub mode: Mode,
    pub b: Option<f64>,
    /// (spheres per row, layers).
    pub size: (usize, usize),
    /// Time step as a fraction of the critical step, for the time-step study.
    pub timestep_fraction: Option<f64>,
    /// A confining-stress study run at this p0 (Pa).
    pub confining_stress: Option<f64>,
}

impl RunSpec {
    pub fn timestep(&self, spec: &FccSpec) -> f64 {
        self.timestep_fraction
            .map(|f| f * spec.critical_step())
            .unwrap_or(spec.timestep)
    }

    /// The case as this run sees it (a confining-stress study run at its own p0).
    pub fn spec(&self, spec: &FccSpec) -> FccSpec {
        self.confining_stress
            .map_or_else(|| spec.clone(), |p| spec.at_stress(p))
    }

    /// The axial strain rate (1/s). The time-step study keeps the strain per step (what the servo
    /// sees) and changes only Δt: the lattice's response does not depend on the rate.
    pub fn strain_rate(&self, spec: &FccSpec) -> f64 {
        spec.rate() * spec.timestep / self.timestep(spec)
    }

    /// Steps over which the axial rate rises from zero. A wall-driven column is quasi-static only
    /// after many wave transits: its walls' speed ramps up over 50 of them (a transit takes about
    /// one critical step per layer).
    pub fn ramp_steps(&self, spec: &FccSpec) -> u64 {
        let dt = self.timestep(spec);
        if spec.boundary == Boundary::WallsZ {
            RAMP_STEPS.max((50.0 * self.size.1 as f64 * spec.critical_step() / dt) as u64)
        } else if spec.boundary == Boundary::Bounded {
            // The faces widen the block through waves too: the longer of its height and width.
            let transit = self.size.1.max(self.size.0) as f64;
            RAMP_STEPS.max((50.0 * transit * spec.critical_step() / dt) as u64)
        } else {
            RAMP_STEPS
        }
    }

    /// An axial strain between the strain at the end of the ramp and one step later: the samples
    /// beyond it are those after the ramp. The ramp's strain is 1 − Π(1 − ε̇ Δt (s + 1)/R), as
    /// the walls close.
    pub fn after_ramp_strain(&self, spec: &FccSpec) -> f64 {
        let (rate, dt, ramp) = (self.strain_rate(spec), self.timestep(spec), self.ramp_steps(spec));
        let remaining = (0..ramp).fold(1.0, |gap: f64, s| {
            gap * (1.0 - rate * dt * ((s + 1) as f64 / ramp as f64).min(1.0))
        });
        1.0 - remaining * (1.0 - 0.5 * rate * dt)
    }
}

/// Steps over which the axial strain rate rises from zero to its value (periodic cells).
pub(crate) const RAMP_STEPS: u64 = 100;

impl FccSpec {
    /// The run a recorded run is (matched by its label, the name of its CSV file).
    pub fn run_of(&self, label: &str) -> Option<RunSpec> {
        self.runs()
            .into_iter()
            .find(|r| simulate::identity(self, r).0 == label)
    }
}

impl FccSpec {
    /// Largest sample of the run list.
    pub fn largest(&self) -> (usize, usize) {
        self.sizes()
            .iter()
            .copied()
            .max_by_key(|&size| self.spheres(size))
            .unwrap_or(self.reduced)
    }
}

/// The step at which this engine's velocity Verlet gains a lattice mode that flips sign every
/// step: the largest Δt with (1 + α) (Δt²/4 λ_K + Δt λ_C) ≤ m, λ_K and λ_C the lattice's largest
/// stiffness and damping eigenvalues over the Brillouin zone (`thornton::fcc_max_stiffness`). A
/// world with local damping or a viscous law predicts the velocity its contacts see and its
/// tangential springs advance by it, which counts k_t twice (`engine::stability::spring_limit`);
/// Cundall's damping adds α of the force in that mode. Undamped and without local damping it is
/// `FccSpec::critical_step`'s 2/ω_max; with local damping 0.2 and ν = 0.2, 0.70 of it. With
/// dashpots λ_C is taken in its own fastest mode (a lower bound). Tests bracket it on the
/// engine's lattice (tests/fcc.rs).
#[derive(Clone, Copy, Debug)]
pub struct LatticeLimit {
    law: HertzMindlin,
    radius: f64,
    mass: f64,
    stiffness: f64,
    damping: f64,
    amplified: f64,
}

impl LatticeLimit {
    /// The critical step with every contact at `overlap`.
    pub fn at(&self, overlap: f64) -> f64 {
        let c = crate::engine::ContactLaw::coefficients(&self.law, overlap, self.radius, self.mass / 2.0);
        crate::engine::stability::oscillator_limit(
            self.amplified * self.stiffness * c.normal_stiffness,
            self.mass,
            self.amplified * self.damping * c.normal_damping,
        )
    }
}
