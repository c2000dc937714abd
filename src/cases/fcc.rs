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
use crate::check::{Check, Tolerance};
use crate::engine::{Cell, Dimension, HertzMindlin, Wall, World};
use crate::outcome::{Column, Outcome, Params, Run, Series};
use crate::plan::{self, Plan};
use crate::spec::{Bound, Common, SpecError, Validator};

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

/// Pass/fail tolerances, set to grade any correct code (see the BASIS texts).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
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
        }
    }
}

pub const BASIS_RIGID: &str = "Thornton's value is for rigid spheres; compliant contacts tilt the \
inter-layer normals away from 45° by an angle of order δ/d, which moves the peak by about \
2δ/d relative (1e-4 to 2e-3 for these samples and stresses). 2e-3 admits that and nothing else.";
pub const BASIS_CORRECTED: &str = "Against the same failure mechanism evaluated for the deformed \
cell at the peak (inter-layer normals from the actual spacings, sliding directions from the \
actual strain rates, in-layer x contacts open), only the discretisation of the loading and the \
servo remain: 2e-4 leaves room for a servo error of 5e-4 in the lateral stresses. Where the \
sliding direction differs from the elastic one (plane strain, true triaxial) the friction force \
turns into it over a slip of about μ f / k_t after sliding starts and the peak falls inside that \
turn, about 1e-3 below the aligned value: such cases state a looser tolerance.";
pub const BASIS_INTERMEDIATE: &str = "In plane strain the in-layer y contacts neither open nor \
slide: they keep the force of their fixed overlap (the isotropic one), which adds about p0/2 to \
σyy beyond the rigid-sphere value √3/(√3 − 2√2μ) of the PFC manual. Compared with the inter-layer \
part at the cell's geometry plus that contact force; 2e-3 as for the peak.";
pub const BASIS_INSTABILITY: &str = "Velocity Verlet is unstable above 2/ω_max: the lattice's \
round-off grows by a factor above 2 per step and must be caught (overlap beyond 5 % of the \
radius, or a non-finite state) and reported, never judged as a result.";
pub const BASIS_STOPPED: &str = "A run below the critical step that stops before its end (an \
instability caught, a consolidation that does not settle, a cell the servo loses) has no peak to \
judge: it is one failed check, its reason in the run's summary, and the case's other runs are \
judged as usual.";
pub const BASIS_SERVO: &str = "The seed asks for σxx held at p0; 5e-4 is the tolerance the peak \
checks can afford, since a σxx error enters σzz/σxx directly.";
pub const BASIS_WALLS: &str = "In a quasi-static column the force on each wall per area is the \
interior's σzz. Waves of the loading make the two differ; the run's kinetic energy is held under \
1e-6 of the elastic energy, which bounds wave stresses at about 1e-3 relative: 2e-3 allows that and \
the difference between an instantaneous wall force and a volume average.";
pub const BASIS_PLATEAU: &str = "Once every inter-layer contact slides, the ratio is fixed by \
μ and the contact angle alone; what it deviates by measures the engine's tangential history \
under deformation (a code whose springs miss the cell's deformation stays at the frictionless 2).";

/// Largest lattice dimensions: k² L stays far inside usize, and the memory bound refuses long
/// before these are reached.
pub const MAX_PER_LAYER: usize = 2000;
pub const MAX_LAYERS: usize = 20_000;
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
        "kind" => Some("\"incline\" or \"fcc-triaxial\"".into()),
        "title" | "reference" => Some("a non-empty string".into()),
        "particle" => Some("a table with diameter and density".into()),
        "particle.diameter" => bound(crate::spec::DIAMETER),
        "particle.density" => bound(crate::spec::DENSITY),
        "contact" | "contact.model" => Some(
            "model = \"hertz-mindlin\" with youngs_modulus or shear_modulus, poisson_ratio and an optional restitution".into(),
        ),
        "contact.youngs_modulus" | "contact.shear_modulus" => bound(crate::spec::MODULUS),
        "contact.poisson_ratio" => bound(crate::spec::POISSON),
        "contact.restitution" => bound(crate::spec::RESTITUTION),
        "sample" => Some("a table with per_layer, layers and boundary".into()),
        "sample.boundary" => Some("\"periodic\" or \"walls-z\"".into()),
        f if f.starts_with("sample.sizes") || f.starts_with("sample.reduced_sizes") => Some(format!(
            "a list of 1 to 20 [per_layer, layers] pairs, each {size}"
        )),
        f if f.starts_with("sample.") => Some(size),
        "loading" => Some("a table with confining_stress, strain_rate, axial_strain and modes".into()),
        "loading.confining_stress" => Some("a number > 0 Pa whose isotropic overlap is 1e-9 to 0.02 of the diameter".into()),
        "loading.strain_rate" | "loading.reduced_strain_rate" => Some("a finite number > 0 1/s".into()),
        "loading.axial_strain" => Some("a number in (0, 0.2]".into()),
        f if f.starts_with("loading.modes") => Some(
            "a list of \"axisymmetric\", \"plane_strain\", \"true_triaxial\"".into(),
        ),
        f if f.starts_with("loading.b") => Some(format!("a list of up to {} numbers in [0, 1]", crate::spec::MAX_LIST)),
        "sweep" => Some("a table with friction".into()),
        f if f.starts_with("sweep.friction") => Some(format!(
            "a list of 1 to {} coefficients in [0, 0.6] ([0, {MAX_FRICTION_PLANE}] with plane_strain or true_triaxial)",
            crate::spec::MAX_LIST
        )),
        "numerics" => Some("a table with rayleigh_fraction or timestep".into()),
        "numerics.rayleigh_fraction" => Some("a number > 0, the step at most the lattice's critical one".into()),
        "numerics.timestep" => Some("a number > 0 s, at most the lattice's critical step".into()),
        "numerics.local_damping" => Some("a number in [0, 1)".into()),
        "numerics.output_points" => Some("an integer in [10, 100000], at most the steps of a run".into()),
        f if f.starts_with("numerics.timestep_study") => Some(format!(
            "a list of up to {} fractions of the critical step in (0, 4]",
            crate::spec::MAX_LIST
        )),
        f if f.starts_with("numerics.confining_study") => Some(format!(
            "a list of up to {} stresses in (0, 1e8] Pa",
            crate::spec::MAX_LIST
        )),
        f if f.starts_with("tolerances") => Some(format!("a number in (0, {CEILING}]")),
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
    contact: crate::spec::RawContact,
    sample: RawSample,
    loading: RawLoading,
    sweep: RawSweep,
    numerics: RawNumerics,
    #[serde(default)]
    tolerances: FccTolerances,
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
}

impl FccSpec {
    pub fn from_raw(file: &Path, raw: RawFccSpec) -> Result<Self, SpecError> {
        let v = Validator { file };
        v.identifier("id", &raw.id)?;
        v.text("title", &raw.title)?;
        v.text("reference", &raw.reference)?;
        v.bounded("particle.diameter", raw.particle.diameter, crate::spec::DIAMETER)?;
        v.bounded("particle.density", raw.particle.density, crate::spec::DENSITY)?;
        let c = &raw.contact;
        if c.model != "hertz-mindlin" {
            return Err(v.err(
                "contact.model",
                format!(
                    "`{}` is not a contact model of this kind (allowed: \"hertz-mindlin\")",
                    crate::spec::clip(&c.model)
                ),
            ));
        }
        c.only(
            &v,
            &["youngs_modulus", "shear_modulus", "poisson_ratio", "restitution"],
        )?;
        let (youngs_modulus, shear_modulus, restitution) = (c.youngs_modulus, c.shear_modulus, c.restitution);
        let poisson_ratio = c.need(&v, "poisson_ratio", c.poisson_ratio, crate::spec::POISSON)?;
        let e = match (youngs_modulus, shear_modulus) {
            (Some(e), None) => v.bounded("contact.youngs_modulus", e, crate::spec::MODULUS)?,
            (None, Some(g)) => {
                2.0 * v.bounded("contact.shear_modulus", g, crate::spec::MODULUS)? * (1.0 + poisson_ratio)
            }
            _ => {
                return Err(v.err(
                    "contact.youngs_modulus",
                    "give exactly one of youngs_modulus and shear_modulus",
                ))
            }
        };
        let restitution = match restitution {
            Some(r) => v.bounded("contact.restitution", r, crate::spec::RESTITUTION)?,
            None => 1.0,
        };
        let s = &raw.sample;
        let boundary = match s.boundary.as_str() {
            "periodic" => Boundary::Periodic,
            "walls-z" => Boundary::WallsZ,
            other => {
                return Err(v.err(
                    "sample.boundary",
                    format!(
                        "`{}`: allowed \"periodic\" or \"walls-z\"",
                        crate::spec::clip(other)
                    ),
                ))
            }
        };
        let check_size = |field: &str, k: usize, layers: usize| -> Result<(), SpecError> {
            if !(3..=MAX_PER_LAYER).contains(&k) {
                return Err(v.err(
                    field,
                    format!("per_layer = {k}: allowed 3 to {MAX_PER_LAYER} spheres per row"),
                ));
            }
            if !(4..=MAX_LAYERS).contains(&layers) || !layers.is_multiple_of(2) {
                return Err(v.err(
                    field,
                    format!(
                        "layers = {layers}: allowed an even number in [4, {MAX_LAYERS}] (the stacking repeats every 2 layers)"
                    ),
                ));
            }
            Ok(())
        };
        check_size("sample.per_layer", s.per_layer, s.layers)?;
        let reduced = (
            s.reduced_per_layer.unwrap_or(s.per_layer),
            s.reduced_layers.unwrap_or(s.layers),
        );
        check_size("sample.reduced_per_layer", reduced.0, reduced.1)?;
        let size_list = |field: &str, list: &Option<Vec<[usize; 2]>>, default: (usize, usize)| match list {
            None => Ok(vec![default]),
            Some(l) if l.is_empty() || l.len() > 20 => Err(v.err(
                field,
                format!(
                    "has {} entries: allowed 1 to 20 [per_layer, layers] pairs",
                    l.len()
                ),
            )),
            Some(l) => l
                .iter()
                .map(|&[k, layers]| check_size(field, k, layers).map(|_| (k, layers)))
                .collect(),
        };
        let sizes_full = size_list("sample.sizes", &s.sizes, (s.per_layer, s.layers))?;
        let sizes_reduced = size_list("sample.reduced_sizes", &s.reduced_sizes, reduced)?;
        let l = &raw.loading;
        v.positive("loading.confining_stress", l.confining_stress, "Pa")?;
        v.positive("loading.strain_rate", l.strain_rate, "1/s")?;
        if let Some(r) = l.reduced_strain_rate {
            v.positive("loading.reduced_strain_rate", r, "1/s")?;
        }
        v.within(
            "loading.axial_strain",
            l.axial_strain,
            (0.0, false),
            (0.2, true),
            "",
        )?;
        v.list_len("loading.modes", l.modes.len(), 3)?;
        if boundary == Boundary::WallsZ && l.modes.iter().any(|m| *m != Mode::Axisymmetric) {
            return Err(v.err(
                "loading.modes",
                "a walls-z column runs \"axisymmetric\" only (its interior measure is derived for it)",
            ));
        }
        if l.modes.contains(&Mode::TrueTriaxial) && l.b.is_empty() {
            return Err(v.err("loading.b", "true_triaxial needs at least one b"));
        }
        if l.b.len() > crate::spec::MAX_LIST {
            return Err(v.err(
                "loading.b",
                format!(
                    "has {} values: allowed up to {}",
                    l.b.len(),
                    crate::spec::MAX_LIST
                ),
            ));
        }
        for (k, &b) in l.b.iter().enumerate() {
            v.within(&format!("loading.b[{k}]"), b, (0.0, true), (1.0, true), "")?;
        }
        v.list_len("sweep.friction", raw.sweep.friction.len(), crate::spec::MAX_LIST)?;
        let plane = l.modes.iter().any(|m| *m != Mode::Axisymmetric);
        for (k, &mu) in raw.sweep.friction.iter().enumerate() {
            let field = format!("sweep.friction[{k}]");
            v.within(&field, mu, (0.0, true), (0.6, true), "")?;
            if plane && mu > MAX_FRICTION_PLANE {
                return Err(v.err(
                    &field,
                    format!(
                        "{mu} is not allowed with plane_strain or true_triaxial: their rigid peak 2(√3 + √2μ)/(√3 − 2√2μ) diverges at μ = 0.612 ({:.0} at this μ), and its sensitivity to the overlap's tilt of the contact normals is {:.0} times that at μ = 0, beyond what any tolerance on it can serve; allowed [0, {MAX_FRICTION_PLANE}] for these modes (axisymmetric runs allow up to 0.6)",
                        thornton::plane_strain_ratios(mu).0,
                        3f64.sqrt() / (3f64.sqrt() - 2.0 * 2f64.sqrt() * mu)
                    ),
                ));
            }
        }
        let n = &raw.numerics;
        v.within(
            "numerics.local_damping",
            n.local_damping,
            (0.0, true),
            (1.0, false),
            "",
        )?;
        let radius = 0.5 * raw.particle.diameter;
        let g = e / (2.0 * (1.0 + poisson_ratio));
        let rayleigh = v.derived(
            "particle.diameter, particle.density, contact",
            "the Rayleigh time step",
            hertz::rayleigh_timestep(radius, raw.particle.density, g, poisson_ratio),
        )?;
        let timestep = match (n.timestep, n.rayleigh_fraction) {
            (Some(dt), None) => v.positive("numerics.timestep", dt, "s")?,
            (None, Some(f)) => v.positive("numerics.rayleigh_fraction", f, "")? * rayleigh,
            _ => {
                return Err(v.err(
                    "numerics.rayleigh_fraction",
                    "give exactly one of rayleigh_fraction and timestep",
                ))
            }
        };
        for (field, len) in [
            ("numerics.confining_study", n.confining_study.len()),
            ("numerics.timestep_study", n.timestep_study.len()),
        ] {
            if len > crate::spec::MAX_LIST {
                return Err(v.err(
                    field,
                    format!("has {len} values: allowed up to {}", crate::spec::MAX_LIST),
                ));
            }
        }
        for (k, &p) in n.confining_study.iter().enumerate() {
            v.within(
                &format!("numerics.confining_study[{k}]"),
                p,
                (0.0, false),
                (1e8, true),
                "Pa",
            )?;
        }
        for (k, &f) in n.timestep_study.iter().enumerate() {
            v.within(
                &format!("numerics.timestep_study[{k}]"),
                f,
                (0.0, false),
                (4.0, true),
                "of the critical step",
            )?;
        }
        let output_points = n.output_points.unwrap_or(200);
        if !(10..=100_000).contains(&output_points) {
            return Err(v.err(
                "numerics.output_points",
                format!("{output_points}: allowed 10 to 100000"),
            ));
        }
        let spec = FccSpec {
            common: Common {
                id: raw.id,
                kind: raw.kind,
                title: raw.title,
                reference: raw.reference,
            },
            diameter: raw.particle.diameter,
            density: raw.particle.density,
            youngs_modulus: e,
            poisson_ratio,
            restitution,
            per_layer: s.per_layer,
            layers: s.layers,
            reduced,
            boundary,
            sizes_full,
            sizes_reduced,
            confining_stress: l.confining_stress,
            strain_rate: l.strain_rate,
            reduced_strain_rate: l.reduced_strain_rate,
            axial_strain: l.axial_strain,
            modes: l.modes.clone(),
            b: l.b.clone(),
            friction: raw.sweep.friction,
            rayleigh_fraction: n.rayleigh_fraction,
            timestep,
            local_damping: n.local_damping,
            output_points,
            timestep_study: n.timestep_study.clone(),
            confining_study: n.confining_study.clone(),
            tolerances: raw.tolerances,
            notes: raw.notes,
            full: false,
        };
        for (field, p0) in std::iter::once(("loading.confining_stress".to_string(), spec.confining_stress))
            .chain(
                spec.confining_study
                    .iter()
                    .enumerate()
                    .map(|(k, &p)| (format!("numerics.confining_study[{k}]"), p)),
            )
        {
            let (_, delta) = spec.at_stress(p0).isotropic_contact();
            if !OVERLAP.contains(delta / spec.diameter) {
                return Err(v.err(
                    &field,
                    format!(
                        "{} Pa gives an isotropic overlap of {} of the diameter with this material; allowed {}: above, Hertz's small-strain law does not hold; below, the contact force is lost in the round-off of the positions",
                        crate::spec::short(p0),
                        crate::spec::short(delta / spec.diameter),
                        OVERLAP.describe()
                    ),
                ));
            }
        }
        let dt_field = if n.timestep.is_some() {
            "numerics.timestep"
        } else {
            "numerics.rayleigh_fraction"
        };
        let limit = v.derived(
            "particle.diameter, particle.density, contact, loading.confining_stress",
            "the lattice's critical time step",
            spec.critical_step(),
        )?;
        if spec.timestep > limit {
            return Err(v.err(
                dt_field,
                format!(
                    "time step {:.4e} s is above the critical step {:.4e} s of the lattice (2/ω_max, ω_max² = 8(k_n + k_t)/m with rotations blocked, stiffness at 3× the isotropic contact force)",
                    spec.timestep, limit
                ),
            ));
        }
        crate::spec::check_timestep(&v, dt_field, spec.timestep, limit, "lattice's critical step")?;
        let steps = spec.axial_strain / (spec.rate().min(spec.strain_rate) * spec.timestep);
        if steps.is_nan() || steps > crate::spec::MAX_STEPS {
            return Err(v.err(
                "loading.strain_rate",
                format!(
                    "{} 1/s at a time step of {} s reaches the axial strain in {} steps: allowed up to {}",
                    crate::spec::short(spec.strain_rate.min(spec.rate())),
                    crate::spec::short(spec.timestep),
                    crate::spec::short(steps),
                    crate::spec::short(crate::spec::MAX_STEPS)
                ),
            ));
        }
        if spec.steps() < 10 {
            return Err(v.err(
                "loading.strain_rate",
                format!(
                    "{} 1/s at a time step of {} s reaches the axial strain in {} steps: a run needs at least 10",
                    crate::spec::short(spec.rate()),
                    crate::spec::short(spec.timestep),
                    spec.steps()
                ),
            ));
        }
        if (spec.output_points as u64) > spec.steps() {
            return Err(v.err(
                "numerics.output_points",
                format!(
                    "{} samples is more than the {} steps of a run; allowed 10 to {}",
                    spec.output_points,
                    spec.steps(),
                    spec.steps().min(100_000)
                ),
            ));
        }
        let t = &spec.tolerances;
        for (field, value) in [
            ("peak_rigid", t.peak_rigid),
            ("peak_corrected", t.peak_corrected),
            ("intermediate", t.intermediate),
            ("servo", t.servo),
            ("walls", t.walls),
            ("plateau", t.plateau),
        ] {
            crate::spec::check_tolerance(&v, &format!("tolerances.{field}"), value, CEILING, WHY_CEILING)?;
        }
        for (k, &mu) in spec.friction.iter().enumerate() {
            let mut rigid = vec![
                thornton::axisymmetric_ratio(mu),
                thornton::plane_strain_ratios(mu).0,
            ];
            rigid.extend(spec.b.iter().map(|&b| thornton::true_triaxial_ratio(mu, b)));
            if rigid.iter().any(|r| !(r.is_finite() && *r > 0.0)) {
                return Err(v.err(
                    &format!("sweep.friction[{k}]"),
                    "Thornton's peak ratio is not finite for this μ",
                ));
            }
        }
        Ok(spec)
    }

    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    pub fn mass(&self) -> f64 {
        self.density * 4.0 / 3.0 * std::f64::consts::PI * self.radius().powi(3)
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
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        HertzMindlin::new(
            hertz::effective_modulus(e, nu, e, nu),
            hertz::effective_shear_modulus(e, nu, e, nu),
            hertz::restitution_beta(self.restitution),
            mu,
        )
    }

    /// Sample sizes in use: (spheres per row, layers).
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

    /// Critical step of the lattice with rotations blocked: 2/ω_max, ω_max² = 8(k_n + k_t)/m, with
    /// the stiffnesses at three times the isotropic contact force (the axial contacts load up in shear).
    pub fn critical_step(&self) -> f64 {
        let (f, _) = self.isotropic_contact();
        let law = self.law(0.0);
        let delta = hertz::static_overlap(3.0 * f, law.e_star, self.diameter / 4.0);
        let c = crate::engine::ContactLaw::coefficients(&law, delta, self.diameter / 4.0, self.mass() / 2.0);
        2.0 / (8.0 * (c.normal_stiffness + c.tangential_stiffness) / self.mass()).sqrt()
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
const CONSOLIDATION_ESTIMATE: u64 = 600;

impl FccSpec {
    /// Work and memory of every run; memory for one run per thread alive at once, the largest first.
    pub fn plan(&self, threads: usize) -> Plan {
        let runs = self.runs();
        let mut total = 0.0;
        let mut largest = 0.0f64;
        let mut samples = 0.0;
        let mut sizes: Vec<f64> = Vec::new();
        for run in &runs {
            let spec = run
                .confining_stress
                .map_or_else(|| self.clone(), |p| self.at_stress(p));
            let (k, layers) = run.size;
            let n = (k * k * layers) as f64;
            let steps = (spec.steps() + CONSOLIDATION_ESTIMATE) as f64;
            total += n * steps;
            largest = largest.max(n * steps);
            samples += (spec.output_points as f64).min(steps) * columns().len() as f64;
            sizes.push(n);
        }
        sizes.sort_by(|a, b| b.total_cmp(a));
        let alive: f64 = sizes.iter().take(threads.max(1)).sum();
        let biggest = sizes.first().copied().unwrap_or(1.0);
        Plan {
            particle_steps: total,
            largest_run: largest,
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
}

impl FccSpec {
    /// Largest sample of the run list.
    pub fn largest(&self) -> (usize, usize) {
        self.sizes()
            .iter()
            .copied()
            .max_by_key(|(k, l)| k * k * l)
            .unwrap_or(self.reduced)
    }
}

/// Builds the lattice at the isotropic overlap: positions, and the periodic cell.
pub fn lattice(spec: &FccSpec, mu: f64, size: (usize, usize), dt: f64) -> World<HertzMindlin> {
    let (k, layers) = size;
    let (_, delta) = spec.isotropic_contact();
    let a = spec.diameter - delta;
    let h = a / 2f64.sqrt();
    let mut world = World::new(Dimension::Three, spec.law(mu), dt);
    world.rotations_blocked = true;
    world.local_damping = spec.local_damping;
    let (m, r) = (spec.mass(), spec.radius());
    // Between walls the first layer sits at the wall overlap that carries its four upward
    // contacts (2√2 f along z), so the column starts in equilibrium.
    let (height, z0) = match spec.boundary {
        Boundary::Periodic => (layers as f64 * h, 0.5 * h),
        Boundary::WallsZ => {
            let gap = r - spec.wall_overlap();
            (2.0 * gap + (layers - 1) as f64 * h, gap)
        }
    };
    let mut cell = Cell::periodic(Vector3::new(k as f64 * a, k as f64 * a, height));
    if spec.boundary == Boundary::WallsZ {
        cell.periodic[2] = false;
        world.walls = vec![
            Wall {
                point: Vector3::zeros(),
                normal: Vector3::z(),
                velocity: Vector3::zeros(),
            },
            Wall {
                point: Vector3::new(0.0, 0.0, height),
                normal: -Vector3::z(),
                velocity: Vector3::zeros(),
            },
        ];
        world.wall_friction = Some(0.0);
    }
    world.cell = Some(cell);
    for layer in 0..layers {
        let shift = if layer % 2 == 1 { 0.5 * a } else { 0.0 };
        for iy in 0..k {
            for ix in 0..k {
                let x = Vector3::new(
                    (ix as f64 + 0.25) * a + shift,
                    (iy as f64 + 0.25) * a + shift,
                    match spec.boundary {
                        Boundary::Periodic => (layer as f64 + 0.5) * h,
                        Boundary::WallsZ => z0 + layer as f64 * h,
                    },
                );
                world.particles.push(x, r, m, 0.4 * m * r * r);
            }
        }
    }
    world.neighbors.skin = 0.1 * spec.diameter;
    world
}

/// The stress servo: a Newton step on the cell's strain. With C the cell's affine tangent
/// stiffness (from the contacts, sliding ones without their tangential spring), the strain
/// increments Δε of the controlled axes solve C_cc Δε_c = g_p e_c + g_i Σ e_c − C_cf Δε_f, where e is
/// the stress error (σ − target, compression positive) and Δε_f the prescribed increments of the
/// other axes (the axial loading, a fixed plane-strain axis). The lattice's stress follows the cell
/// within the step, so the feed-forward term removes the lag of a steady loading and g_p = 0.9
/// removes most of what error is left each step; the integral (0.3) takes out what the tangent
/// misses. C is the sticking stiffness even for sliding contacts, an upper bound of the true
/// tangent, so the step never overshoots; the price is a transient error when the contacts start
/// to slide, proportional to the strain increment per step.
#[derive(Clone, Debug, Default)]
struct Servo {
    integral: Vector3<f64>,
}

const SERVO_PROPORTIONAL: f64 = 0.9;
const SERVO_INTEGRAL: f64 = 0.3;
/// Steps between checks for a run gone unstable (non-finite state, absurd overlap).
const HEALTH_EVERY: u64 = 10;
/// Steps between refreshes of the servo's stiffness during shear.
const STIFFNESS_EVERY: u64 = 8;
/// Steps over which the axial strain rate rises from zero to its value.
/// Consecutive steps within 1e-9 of p0 that end the isotropic consolidation.
const SETTLED_STEPS: u32 = 50;
const RAMP_STEPS: u64 = 100;

impl Servo {
    /// Strain rates of the three axes: `target[k]` Some for a stress-controlled axis, None for an
    /// axis whose rate `fixed[k]` is prescribed.
    /// With `tie_xy` the two lateral axes move together (axisymmetric loading: by the lattice's
    /// symmetry one rate serves both, and the antisymmetric mode, which sliding contacts make
    /// ill-conditioned, is never excited).
    fn rates(
        &mut self,
        sigma: &nalgebra::Matrix3<f64>,
        stiffness: &nalgebra::Matrix3<f64>,
        target: [Option<f64>; 3],
        fixed: Vector3<f64>,
        tie_xy: bool,
        dt: f64,
    ) -> Vector3<f64> {
        let mut a = nalgebra::Matrix3::<f64>::zeros();
        let mut rhs = Vector3::zeros();
        for i in 0..3 {
            match target[i] {
                Some(t) => {
                    let e = sigma[(i, i)] - t;
                    self.integral[i] += SERVO_INTEGRAL * e;
                    for j in 0..3 {
                        a[(i, j)] = stiffness[(i, j)];
                    }
                    rhs[i] = SERVO_PROPORTIONAL * e + self.integral[i];
                }
                None => {
                    a[(i, i)] = 1.0;
                    rhs[i] = fixed[i] * dt;
                }
            }
        }
        if tie_xy {
            for j in 0..3 {
                a[(0, j)] = 0.5 * (a[(0, j)] + a[(1, j)]);
                a[(1, j)] = 0.0;
            }
            a[(0, 0)] += a[(0, 1)];
            a[(0, 1)] = 0.0;
            a[(1, 0)] = -1.0;
            a[(1, 1)] = 1.0;
            rhs[0] = 0.5 * (rhs[0] + rhs[1]);
            rhs[1] = 0.0;
        }
        match a.lu().solve(&rhs) {
            Some(step) if step.iter().all(|v| v.is_finite()) => step / dt,
            _ => fixed,
        }
    }
}

/// Columns of an FCC series.
pub fn columns() -> Vec<Column> {
    [
        ("axial_strain", "1"),
        ("stress_ratio", "1"),
        ("intermediate_ratio", "1"),
        ("b", "1"),
        ("sxx", "Pa"),
        ("syy", "Pa"),
        ("szz", "Pa"),
        ("servo_error", "1"),
        ("servo_error_max", "1"),
        ("contacts_per_sphere", "1"),
        ("sliding_fraction", "1"),
        ("contact_angle", "deg"),
        ("corrected_ratio", "1"),
        ("corrected_intermediate", "1"),
        ("kinetic_energy", "J"),
        ("elastic_energy", "J"),
    ]
    .iter()
    .map(|(n, u)| Column::new(n, u))
    .collect()
}

#[derive(Debug, thiserror::Error)]
#[error("case {case}, μ = {mu}, {mode}: {reason}")]
pub struct FccError {
    pub case: String,
    pub mu: f64,
    pub mode: &'static str,
    pub reason: String,
}

/// The cell's lengths if one has moved by more than half from `reference`: no servo step does
/// that to a lattice still in hand.
fn cell_lost(world: &World<HertzMindlin>, reference: &Vector3<f64>) -> Option<[f64; 3]> {
    let lengths = world.cell.as_ref().expect("periodic").lengths;
    let lost = lengths
        .iter()
        .zip(reference.iter())
        .any(|(l, l0)| !(l / l0 - 1.0).abs().le(&0.5));
    lost.then(|| [lengths.x, lengths.y, lengths.z])
}

/// What a wall-bounded column says about its interior, the lattice between the centres of its
/// first and last layers.
struct Interior {
    /// Love–Weber stress of that volume, A (L − 1) h̄: the inter-layer contacts in full, the in-layer
    /// ones at (L − 1)/L (the two end layers lie on its faces and count half).
    stress: nalgebra::Matrix3<f64>,
    /// Mean layer spacing h̄ (m).
    spacing: f64,
    /// Its axial strain rate from the walls' speeds (1/s).
    axial_rate: f64,
    /// σzz from the wall forces over the cross-section (Pa).
    wall_stress: f64,
    /// Kinetic energy about the walls' linear velocity field (J).
    fluctuation_energy: f64,
}

fn interior(world: &World<HertzMindlin>, k: usize, layers: usize) -> Interior {
    let cell = world.cell.as_ref().expect("periodic laterally");
    let p = &world.particles;
    let per_layer = k * k;
    let mean_z = |layer: usize| {
        p.position[layer * per_layer..(layer + 1) * per_layer]
            .iter()
            .map(|x| x.z)
            .sum::<f64>()
            / per_layer as f64
    };
    let spacing = (mean_z(layers - 1) - mean_z(0)) / (layers - 1) as f64;
    let area = cell.lengths.x * cell.lengths.y;
    let mut virial = nalgebra::Matrix3::zeros();
    let in_layer = (layers - 1) as f64 / layers as f64;
    for ([i, j], o) in world.touching_pairs() {
        let (i, j) = (i as usize, j as usize);
        let branch = cell.branch(&p.position[i], &p.position[j]);
        let weight = if i / per_layer == j / per_layer {
            in_layer
        } else {
            1.0
        };
        virial += weight * o.force * branch.transpose();
    }
    let stress = virial / (area * (layers - 1) as f64 * spacing);
    let walls = &world.walls;
    // Both walls carry the column's axial force: their mean.
    let wall_force: f64 = world
        .wall_contacts
        .iter()
        .filter(|w| w.active)
        .map(|w| w.force.normal)
        .sum();
    let (bottom, top) = (&walls[0], &walls[1]);
    let gap = top.point.z - bottom.point.z;
    let slope = (top.velocity.z - bottom.velocity.z) / gap;
    let fluctuation_energy = p
        .position
        .iter()
        .zip(&p.velocity)
        .zip(&p.mass)
        .map(|((x, v), m)| {
            let field = bottom.velocity.z + slope * (x.z - bottom.point.z);
            0.5 * m * (v.x * v.x + v.y * v.y + (v.z - field).powi(2))
        })
        .sum();
    Interior {
        stress,
        spacing,
        axial_rate: slope,
        wall_stress: 0.5 * wall_force / area,
        fluctuation_energy,
    }
}

/// One test: isotropic consolidation to p0, then shear to the axial strain.
pub fn simulate(spec: &FccSpec, run: &RunSpec, progress: &ProgressBar) -> Result<Run, FccError> {
    simulate_timed(spec, run, progress).map(|(r, _)| r)
}

/// `simulate`, and the wall-clock time of its shear phase (what `bench fcc` reports).
pub fn simulate_timed(
    spec: &FccSpec,
    run: &RunSpec,
    progress: &ProgressBar,
) -> Result<(Run, std::time::Duration), FccError> {
    let RunSpec {
        mu, mode, b, size, ..
    } = *run;
    let fail = |reason: String| FccError {
        case: spec.common.id.clone(),
        mu,
        mode: mode.name(),
        reason,
    };
    let dt = run.timestep(spec);
    let mut world = lattice(spec, mu, size, dt);
    let p0 = spec.confining_stress;
    world.prepare();
    let (k, layers) = size;
    let n = world.particles.len() as f64;
    let volume = |w: &World<HertzMindlin>| w.cell.as_ref().map(Cell::volume).unwrap_or(1.0);
    let mut servo = Servo::default();
    let walls = spec.boundary == Boundary::WallsZ;
    // Between walls the column starts in equilibrium at the isotropic overlaps; the walls stay put
    // and the servo sets the lateral stress.
    let controlled = if walls { 2 } else { 3 };
    let consolidation_target = [Some(p0), Some(p0), if walls { None } else { Some(p0) }];

    // (i) Isotropic: servo on all (lateral) axes until their stresses are within 1e-9 of p0 for
    // SETTLED_STEPS steps.
    let mut settled = 0;
    let mut consolidation_steps = 0u64;
    let start_lengths = world.cell.as_ref().expect("periodic").lengths;
    while settled < SETTLED_STEPS {
        let sigma = world.stress(volume(&world));
        let stiffness = world.affine_stiffness / volume(&world);
        let worst = (0..controlled)
            .map(|a| (sigma[(a, a)] / p0 - 1.0).abs())
            .fold(0.0, f64::max);
        settled = if worst < 1e-9 { settled + 1 } else { 0 };
        let rates = servo.rates(
            &sigma,
            &stiffness,
            consolidation_target,
            Vector3::zeros(),
            false,
            dt,
        );
        world.cell.as_mut().expect("periodic").strain_rate = rates;
        // The shear's first sample reads the contacts of the last consolidation step only.
        world.want_diagnostics = settled >= SETTLED_STEPS;
        world.step();
        consolidation_steps += 1;
        if consolidation_steps.is_multiple_of(HEALTH_EVERY) {
            world.check_health().map_err(|e| {
                fail(format!(
                    "unstable during consolidation (step {consolidation_steps}): {e}"
                ))
            })?;
        }
        if let Some(lengths) = cell_lost(&world, &start_lengths) {
            return Err(fail(format!(
                "the servo lost control of the cell during consolidation (step {consolidation_steps}, lengths {lengths:?} m)"
            )));
        }
        if consolidation_steps > 20_000 {
            return Err(fail(format!(
                "isotropic consolidation did not settle (worst |σ/p0 − 1| = {worst:.2e})"
            )));
        }
    }
    let initial_lengths = world.cell.as_ref().expect("periodic").lengths;
    let lz0 = initial_lengths.z;

    // (ii) Shear.
    // The time-step study keeps the strain per step (what the servo sees) and changes only Δt: the
    // lattice's response does not depend on the rate.
    let strain_rate = spec.rate() * spec.timestep / dt;
    let steps = (spec.axial_strain / (strain_rate * dt)).ceil() as u64;
    let every = (steps / spec.output_points as u64).max(1);
    let mut series = Series::new(columns());
    let mut servo = Servo::default();
    let mut max_servo_error = 0.0f64;
    let mut interval_servo_error = 0.0f64;
    let mut max_dt_ratio = 0.0f64;
    // A wall-driven column is quasi-static only after many wave transits: the walls' speed ramps
    // up over 50 of them (a transit takes about one critical step per layer).
    let ramp_steps = if walls {
        RAMP_STEPS.max((50.0 * layers as f64 * spec.critical_step() / dt) as u64)
    } else {
        RAMP_STEPS
    };
    let mut max_wall_mismatch = 0.0f64;
    let shear_clock = std::time::Instant::now();
    for step in 0..=steps {
        let v = volume(&world);
        let sigma = world.stress(v);
        let stiffness = world.affine_stiffness / v;
        let (mut sxx, mut syy, mut szz) = (sigma[(0, 0)], sigma[(1, 1)], sigma[(2, 2)]);
        if !(sxx.is_finite() && szz.is_finite()) || sxx <= 0.0 {
            return Err(fail(format!(
                "the cell lost its lateral stress at step {step} (σxx = {sxx:.3e} Pa)"
            )));
        }
        let servo_error = sxx / p0 - 1.0;
        if step > 0 {
            max_servo_error = max_servo_error.max(servo_error.abs());
            interval_servo_error = interval_servo_error.max(servo_error.abs());
        }
        if step % every == 0 || step == steps {
            let cell = world.cell.as_ref().expect("periodic");
            let strain = 1.0 - cell.lengths.z / lz0;
            let mut rate = cell.strain_rate;
            let (ax, ay, mut h) = (
                cell.lengths.x / k as f64,
                cell.lengths.y / k as f64,
                cell.lengths.z / layers as f64,
            );
            let mut kinetic = world.kinetic_energy();
            if walls {
                let inner = interior(&world, k, layers);
                (sxx, syy, szz) = (inner.stress[(0, 0)], inner.stress[(1, 1)], inner.stress[(2, 2)]);
                h = inner.spacing;
                rate.z = inner.axial_rate;
                kinetic = inner.fluctuation_energy;
                if step > ramp_steps {
                    max_wall_mismatch = max_wall_mismatch.max((inner.wall_stress / szz - 1.0).abs());
                }
            }
            let theta = thornton::interlayer_angle(ax, ay, h);
            let (corrected, inter_layer_yy) =
                thornton::sliding_ratios(mu, [ax, ay, h], [rate.x, rate.y, rate.z]);
            // The in-layer y contacts add their own force to σyy (plane strain keeps them loaded).
            let y_overlap = spec.diameter - ay;
            let y_force = if y_overlap > 0.0 {
                crate::engine::ContactLaw::coefficients(
                    &world.law,
                    y_overlap,
                    spec.diameter / 4.0,
                    spec.mass() / 2.0,
                )
                .normal_force
            } else {
                0.0
            };
            let corrected_intermediate = inter_layer_yy + y_force / (ax * h * sxx);
            let (touching, sliding) = world.touching_pairs().fold((0usize, 0usize), |acc, (_, o)| {
                (acc.0 + 1, acc.1 + usize::from(o.sliding))
            });
            series.rows.push(vec![
                strain,
                szz / sxx,
                syy / sxx,
                if szz != sxx {
                    (syy - sxx) / (szz - sxx)
                } else {
                    0.0
                },
                sxx,
                syy,
                szz,
                servo_error,
                std::mem::take(&mut interval_servo_error),
                2.0 * touching as f64 / n,
                if touching > 0 {
                    sliding as f64 / touching as f64
                } else {
                    0.0
                },
                theta.to_degrees(),
                corrected,
                corrected_intermediate,
                kinetic,
                world
                    .touching_pairs()
                    .map(|(_, o)| 0.4 * o.normal_force * o.overlap)
                    .sum::<f64>(),
            ]);
            world
                .check_health()
                .map_err(|e| fail(format!("unstable at axial strain {strain:.3e}: {e}")))?;
            progress.inc(every);
        }
        if step == steps {
            break;
        }
        // The axial rate ramps up over the first steps so the servo can follow it from rest.
        let axial = -strain_rate * ((step + 1) as f64 / ramp_steps as f64).min(1.0);
        let lateral = match mode {
            Mode::Axisymmetric => Some(p0),
            Mode::PlaneStrain => None,
            Mode::TrueTriaxial => Some(p0 + b.unwrap_or(0.0) * (szz - p0)),
        };
        let tie = mode == Mode::Axisymmetric;
        let rates = servo.rates(
            &sigma,
            &stiffness,
            [Some(p0), lateral, None],
            Vector3::new(0.0, 0.0, axial),
            tie,
            dt,
        );
        world.cell.as_mut().expect("periodic").strain_rate = rates;
        if walls {
            // The walls close at the axial rate, symmetrically; they move with the drift.
            let gap = world.walls[1].point.z - world.walls[0].point.z;
            let speed = -0.5 * axial * gap;
            world.walls[0].velocity.z = speed;
            world.walls[1].velocity.z = -speed;
            for wall in world.walls.iter_mut() {
                wall.point += wall.velocity * dt;
            }
            let gap = world.walls[1].point.z - world.walls[0].point.z;
            world.cell.as_mut().expect("periodic").lengths.z = gap;
        }
        // The servo's stiffness changes slowly: refresh it every few steps (and at every sample).
        let sample_next = (step + 1) % every == 0 || step + 1 == steps;
        world.want_stiffness = step % STIFFNESS_EVERY == 0 || sample_next;
        world.want_diagnostics = sample_next || step % every == 0;
        world.step();
        if step.is_multiple_of(HEALTH_EVERY) {
            world
                .check_health()
                .map_err(|e| fail(format!("unstable at step {step} of the shear: {e}")))?;
        }
        if let Some(lengths) = cell_lost(&world, &initial_lengths) {
            return Err(fail(format!(
                "the servo lost control of the cell at step {step} (lengths {lengths:?} m)"
            )));
        }
        // Largest contact stiffness seen against the lattice's limit.
        if step % every == 0 {
            let kn = world
                .touching_pairs()
                .map(|(_, o)| o.overlap)
                .fold(0.0f64, f64::max);
            let c = crate::engine::ContactLaw::coefficients(
                &world.law,
                kn,
                spec.diameter / 4.0,
                spec.mass() / 2.0,
            );
            let omega = (8.0 * (c.normal_stiffness + c.tangential_stiffness) / spec.mass()).sqrt();
            max_dt_ratio = max_dt_ratio.max(dt * omega / 2.0);
        }
    }
    let shear_time = shear_clock.elapsed();
    let (label, params) = identity(spec, run);
    let mut summary = Params::new();
    summary.insert("particles".into(), json!(world.particles.len()));
    summary.insert("consolidation_steps".into(), json!(consolidation_steps));
    summary.insert("shear_steps".into(), json!(steps));
    summary.insert("max_servo_error".into(), json!(max_servo_error));
    summary.insert("max_timestep_over_critical".into(), json!(max_dt_ratio));
    summary.insert("neighbor_builds".into(), json!(world.neighbors.builds));
    summary.insert(
        "kinetic_limit".into(),
        json!(if walls { QUASI_STATIC } else { HOMOGENEOUS }),
    );
    summary.insert("ramp_steps".into(), json!(ramp_steps));
    if walls {
        summary.insert("max_wall_stress_mismatch".into(), json!(max_wall_mismatch));
    }
    Ok((
        Run {
            label,
            params,
            series,
            summary,
        },
        shear_time,
    ))
}

pub fn run(spec: &FccSpec, progress: &ProgressBar) -> Result<Outcome, FccError> {
    let runs: Vec<Run> = spec
        .runs()
        .par_iter()
        .map(|run| {
            match simulate(
                &run.confining_stress
                    .map_or_else(|| spec.clone(), |p| spec.at_stress(p)),
                run,
                progress,
            ) {
                // A study run that stops is that run's result (above the critical step it is meant
                // to): recorded and judged, while the case's other runs stand.
                Err(e) if run.timestep_fraction.is_some() || run.confining_stress.is_some() => {
                    Ok(stopped_run(spec, run, &e))
                }
                other => other,
            }
        })
        .collect::<Result<_, _>>()?;
    Ok(Outcome {
        parameters: parameters(spec),
        runs,
        scalars: Vec::new(),
    })
}

/// A run's label (its CSV file's name) and parameters: what tells it from the other runs.
fn identity(spec: &FccSpec, run: &RunSpec) -> (String, Params) {
    let RunSpec {
        mu, mode, b, size, ..
    } = *run;
    let particles = size.0 * size.0 * size.1;
    let mut params = Params::new();
    params.insert("mu".into(), json!(mu));
    params.insert("mode".into(), json!(mode.name()));
    if let Some(b) = b {
        params.insert("b".into(), json!(b));
    }
    if spec.sizes().len() > 1 {
        params.insert("particles".into(), json!(particles));
    }
    if let Some(f) = run.timestep_fraction {
        params.insert("dt_over_crit".into(), json!(f));
    }
    if let Some(p) = run.confining_stress {
        params.insert("p0".into(), json!(p));
    }
    let mut label = match b {
        Some(b) => format!("{}_mu{}_b{}", mode.name(), mu, b),
        None => format!("{}_mu{}", mode.name(), mu),
    }
    .replace('.', "p");
    if spec.sizes().len() > 1 {
        label.push_str(&format!("_n{particles}"));
    }
    if let Some(f) = run.timestep_fraction {
        label.push_str(&format!("_dt{f}").replace('.', "p"));
    }
    if let Some(p) = run.confining_stress {
        label.push_str(&format!("_p{p:e}").replace('.', "p"));
    }
    (label, params)
}

/// A study run that stopped (unstable, or its consolidation or servo failed): no series, the
/// reason in its summary. It is that run's failure, judged as such; the case's other runs stand.
fn stopped_run(spec: &FccSpec, run: &RunSpec, error: &FccError) -> Run {
    let (label, params) = identity(spec, run);
    let mut summary = Params::new();
    summary.insert("unstable".into(), json!(true));
    summary.insert("reason".into(), json!(error.reason));
    summary.insert("timestep_s".into(), json!(run.timestep(spec)));
    Run {
        label,
        params,
        series: Series::new(columns()),
        summary,
    }
}

pub fn parameters(spec: &FccSpec) -> Params {
    let (k, layers) = spec.largest();
    let (f0, delta0) = spec.isotropic_contact();
    let mut p = Params::new();
    let mut put = |key: &str, v: Value| {
        p.insert(key.into(), v);
    };
    put("diameter_m", json!(spec.diameter));
    put("density_kg_m3", json!(spec.density));
    put("youngs_modulus_pa", json!(spec.youngs_modulus));
    put("shear_modulus_pa", json!(spec.shear_modulus()));
    put("poisson_ratio", json!(spec.poisson_ratio));
    put("restitution", json!(spec.restitution));
    put("per_layer", json!(k));
    put("layers", json!(layers));
    put("particles", json!(k * k * layers));
    put(
        "sizes",
        json!(spec
            .sizes()
            .iter()
            .map(|(k, l)| json!({"per_layer": k, "layers": l, "particles": k * k * l}))
            .collect::<Vec<_>>()),
    );
    put("full_size", json!(spec.full));
    put(
        "study_size",
        json!([
            spec.per_layer,
            spec.layers,
            spec.per_layer * spec.per_layer * spec.layers
        ]),
    );
    put("confining_stress_pa", json!(spec.confining_stress));
    put("isotropic_contact_force_n", json!(f0));
    put("isotropic_overlap_m", json!(delta0));
    put("strain_rate_per_s", json!(spec.rate()));
    put(
        "inertial_number",
        json!(spec.rate() * spec.diameter * (spec.density / spec.confining_stress).sqrt()),
    );
    put("axial_strain", json!(spec.axial_strain));
    put("timestep_s", json!(spec.timestep));
    put("rayleigh_step_s", json!(spec.rayleigh_step()));
    put(
        "timestep_over_rayleigh",
        json!(spec.timestep / spec.rayleigh_step()),
    );
    put("critical_step_s", json!(spec.critical_step()));
    put(
        "timestep_over_critical",
        json!(spec.timestep / spec.critical_step()),
    );
    put("local_damping", json!(spec.local_damping));
    put("shear_steps", json!(spec.steps()));
    put(
        "servo",
        json!({"proportional": SERVO_PROPORTIONAL, "integral": SERVO_INTEGRAL}),
    );
    put("notes", json!(spec.notes));
    p
}

/// A perfect lattice under homogeneous strain has no fluctuating motion; once its kinetic energy
/// exceeds this fraction of the elastic energy stored in its contacts, the homogeneous solution has
/// been left (plane strain and high-b true triaxial tests bifurcate after the peak).
pub const HOMOGENEOUS: f64 = 1e-9;

/// A column driven by walls carries the waves of its loading. Kinetic energy (about the walls'
/// linear velocity field) a fraction q of the elastic energy goes with stress fluctuations of
/// about √q relative: 1e-6 keeps them at the 1e-3 the wall cases grade.
pub const QUASI_STATIC: f64 = 1e-6;

/// Number of leading samples of a run during which the lattice stays homogeneous (its kinetic
/// energy under the run's `kinetic_limit` times the elastic energy).
pub fn homogeneous_until(run: &Run) -> usize {
    let limit = run
        .summary
        .get("kinetic_limit")
        .and_then(Value::as_f64)
        .unwrap_or(HOMOGENEOUS);
    let kinetic = run.series.column("kinetic_energy").unwrap_or_default();
    let elastic = run.series.column("elastic_energy").unwrap_or_default();
    kinetic
        .iter()
        .zip(&elastic)
        .position(|(k, e)| *k > limit * e)
        .unwrap_or(kinetic.len())
}

/// Judges the runs against Thornton.
pub fn judge(spec: &FccSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let tol = &spec.tolerances;
    let mut checks = Vec::new();
    for run in &outcome.runs {
        let mu = run
            .params
            .get("mu")
            .and_then(Value::as_f64)
            .ok_or("run without mu")?;
        let mode = run
            .params
            .get("mode")
            .and_then(Value::as_str)
            .ok_or("run without mode")?;
        let b = run.params.get("b").and_then(Value::as_f64);
        if run
            .params
            .get("dt_over_crit")
            .and_then(Value::as_f64)
            .is_some_and(|f| f >= 1.0)
        {
            // Above the critical step velocity Verlet diverges: the run must be caught, not judged.
            let caught = run
                .summary
                .get("unstable")
                .and_then(Value::as_bool)
                .unwrap_or(false);
            checks.push(Check::compare(
                "instability_detected",
                "1",
                run.params.clone(),
                if caught { 1.0 } else { 0.0 },
                1.0,
                Tolerance::absolute(0.5),
                BASIS_INSTABILITY,
            ));
            continue;
        }
        if run
            .summary
            .get("unstable")
            .and_then(Value::as_bool)
            .unwrap_or(false)
        {
            // Below the critical step a study run must finish: one that stopped fails here.
            checks.push(Check::compare(
                "run_completed",
                "1",
                run.params.clone(),
                0.0,
                1.0,
                Tolerance::absolute(0.5),
                BASIS_STOPPED,
            ));
            continue;
        }
        let col = |name: &str| {
            run.series
                .column(name)
                .ok_or_else(|| format!("run `{}` has no `{name}`", run.label))
        };
        // The energies decide how far the run is homogeneous; a series without them is refused.
        col("kinetic_energy")?;
        col("elastic_energy")?;
        let (ratio, inter, servo, sliding, corrected, corrected_inter, b_col) = (
            col("stress_ratio")?,
            col("intermediate_ratio")?,
            col("servo_error_max")?,
            col("sliding_fraction")?,
            col("corrected_ratio")?,
            col("corrected_intermediate")?,
            col("b")?,
        );
        let peak = (0..homogeneous_until(run).max(1))
            .max_by(|&a, &b| ratio[a].total_cmp(&ratio[b]))
            .ok_or_else(|| format!("run `{}` has no samples", run.label))?;
        let params = run.params.clone();
        let rel = Tolerance::relative;
        let rigid = match mode {
            "axisymmetric" => thornton::axisymmetric_ratio(mu),
            "plane_strain" => thornton::plane_strain_ratios(mu).0,
            _ => thornton::true_triaxial_ratio(mu, b.unwrap_or(0.0)),
        };
        // Beyond b_max no rigid failure mode exists: the plane-strain value there is a reading the
        // report tests, not a value to grade against.
        if b.is_none_or(|b| b < thornton::b_max(mu)) {
            // The geometry correction grows with δ/d ∝ p0^(2/3): so does what the rigid value admits.
            let stress = run
                .params
                .get("p0")
                .and_then(Value::as_f64)
                .unwrap_or(spec.confining_stress);
            let scale = (stress / spec.confining_stress).powf(2.0 / 3.0).max(1.0);
            checks.push(Check::compare(
                "peak_stress_ratio",
                "1",
                params.clone(),
                ratio[peak],
                rigid,
                rel(tol.peak_rigid * scale),
                BASIS_RIGID,
            ));
        }
        checks.push(Check::compare(
            "peak_stress_ratio_corrected",
            "1",
            params.clone(),
            ratio[peak],
            corrected[peak],
            rel(tol.peak_corrected),
            BASIS_CORRECTED,
        ));
        // The sliding plateau: the samples after the peak with every inter-layer contact sliding,
        // while the lattice is still homogeneous (one that has bifurcated carries kinetic energy).
        let homogeneous = homogeneous_until(run);
        let most = sliding[..homogeneous].iter().copied().fold(0.0, f64::max);
        let plateau: Vec<f64> = (peak..homogeneous)
            .filter(|&i| most > 0.0 && sliding[i] >= most - 1e-12)
            .map(|i| ratio[i] / corrected[i] - 1.0)
            .collect();
        if !plateau.is_empty() {
            let rms = (plateau.iter().map(|d| d * d).sum::<f64>() / plateau.len() as f64).sqrt();
            checks.push(Check::compare(
                "plateau_deviation",
                "1",
                params.clone(),
                rms,
                0.0,
                Tolerance::absolute(tol.plateau),
                BASIS_PLATEAU,
            ));
        }
        if mode == "plane_strain" {
            checks.push(Check::compare(
                "intermediate_stress_ratio",
                "1",
                params.clone(),
                inter[peak],
                corrected_inter[peak],
                rel(tol.intermediate),
                BASIS_INTERMEDIATE,
            ));
        }
        if let Some(target) = b {
            checks.push(Check::compare(
                "b_at_peak",
                "1",
                params.clone(),
                b_col[peak],
                target,
                Tolerance::absolute(tol.servo * 2.0),
                BASIS_SERVO,
            ));
        }
        let worst = servo.iter().map(|e| e.abs()).fold(0.0, f64::max);
        checks.push(Check::compare(
            "servo_stress_error",
            "1",
            params.clone(),
            worst,
            0.0,
            Tolerance::absolute(tol.servo),
            BASIS_SERVO,
        ));
        if let Some(mismatch) = run
            .summary
            .get("max_wall_stress_mismatch")
            .and_then(Value::as_f64)
        {
            checks.push(Check::compare(
                "wall_stress_mismatch",
                "1",
                params,
                mismatch,
                0.0,
                Tolerance::absolute(tol.walls),
                BASIS_WALLS,
            ));
        }
    }
    Ok(checks)
}
