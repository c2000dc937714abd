//! What the case kinds share: the allowed ranges of materials and particles, the contact table of
//! a case file and the law it gives, the choice between a time step and a Rayleigh fraction, the
//! checks of a time step and of a tolerance, and the one error a run stops with.

use serde::Deserialize;

use crate::analytic::hertz;
use crate::engine::{HertzMindlin, Instability};
use crate::spec::{clip, short, Bound, SpecError, Validator};

/// Allowed ranges shared by the kinds. Wide enough for any material and for scaled units (density
/// scaling by 1e6 included), narrow enough that no derived value (mass, stiffness, time step)
/// under- or overflows.
pub const DIAMETER: Bound = Bound::closed(1e-9, 1e4, "m");
pub const DENSITY: Bound = Bound::closed(1e-3, 1e12, "kg/m³");
pub const MODULUS: Bound = Bound::closed(1.0, 1e13, "Pa");
pub const POISSON: Bound = Bound::open(-1.0, 0.5, "");
pub const RESTITUTION: Bound = Bound::above(0.0, 1.0, "");
/// Entries of a sweep or study list.
pub const MAX_LIST: usize = 100;
/// Steps of one run beyond which no `--allow-long` helps: weeks of computing, and counts that no
/// longer fit the progress and sampling arithmetic.
pub const MAX_STEPS: f64 = 1e13;
/// A time step this far below the stability limit only multiplies the work.
pub const MIN_STEP_FRACTION: f64 = 1e-6;

/// A time step not absurdly far below its stability limit (each kind states the limit itself when
/// the step is above it).
pub fn check_timestep(v: &Validator, field: &str, dt: f64, limit: f64, what: &str) -> Result<(), SpecError> {
    if dt < MIN_STEP_FRACTION * limit {
        return Err(v.err(
            field,
            format!(
                "time step {} s is below {} of the {what} {} s: the run would take a million times the steps it needs (allowed [{}, {}] s)",
                short(dt),
                short(MIN_STEP_FRACTION),
                short(limit),
                short(MIN_STEP_FRACTION * limit),
                short(limit)
            ),
        ));
    }
    Ok(())
}

/// A tolerance: finite, positive and under its ceiling (`why` says where the ceiling comes from).
pub fn check_tolerance(
    v: &Validator,
    field: &str,
    value: f64,
    ceiling: f64,
    why: &str,
) -> Result<(), SpecError> {
    if value.is_finite() && value > 0.0 && value <= ceiling {
        Ok(())
    } else {
        Err(v.err(
            field,
            format!(
                "{} is not allowed: a tolerance must be a number in (0, {}]; {why}",
                short(value),
                short(ceiling)
            ),
        ))
    }
}

/// `[contact]` as written: one flat table for every model, so that a type error names its key
/// (a table tagged by its `model` is read whole, and its errors lose the key).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RawContact {
    pub model: String,
    pub youngs_modulus: Option<f64>,
    pub shear_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub restitution: Option<f64>,
    pub normal_stiffness: Option<f64>,
    pub shear_stiffness: Option<f64>,
    pub damping_ratio: Option<f64>,
}

impl RawContact {
    fn given(&self) -> [(&'static str, Option<f64>); 7] {
        [
            ("youngs_modulus", self.youngs_modulus),
            ("shear_modulus", self.shear_modulus),
            ("poisson_ratio", self.poisson_ratio),
            ("restitution", self.restitution),
            ("normal_stiffness", self.normal_stiffness),
            ("shear_stiffness", self.shear_stiffness),
            ("damping_ratio", self.damping_ratio),
        ]
    }

    /// Refuses a key that `model` does not take.
    pub fn only(&self, v: &Validator, keys: &[&str]) -> Result<(), SpecError> {
        for (key, value) in self.given() {
            if value.is_some() && !keys.contains(&key) {
                return Err(v.err(
                    &format!("contact.{key}"),
                    format!(
                        "is not a parameter of model = \"{}\" (its keys: {})",
                        clip(&self.model),
                        keys.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A key the model needs.
    pub fn need(&self, v: &Validator, key: &str, value: Option<f64>, bound: Bound) -> Result<f64, SpecError> {
        match value {
            Some(x) => v.bounded(&format!("contact.{key}"), x, bound),
            None => Err(v.err(
                &format!("contact.{key}"),
                format!(
                    "missing: model = \"{}\" needs it (allowed: {})",
                    clip(&self.model),
                    bound.describe()
                ),
            )),
        }
    }
}

/// A validated `[contact]` of an incline case.
#[derive(Clone, Debug, PartialEq)]
pub enum ContactSpec {
    HertzMindlin {
        youngs_modulus: f64,
        poisson_ratio: f64,
        restitution: f64,
    },
    Linear {
        normal_stiffness: f64,
        shear_stiffness: f64,
        damping_ratio: f64,
    },
}

impl ContactSpec {
    pub fn from_raw(v: &Validator, raw: &RawContact) -> Result<ContactSpec, SpecError> {
        match raw.model.as_str() {
            "hertz-mindlin" => {
                raw.only(v, &["youngs_modulus", "poisson_ratio", "restitution"])?;
                Ok(ContactSpec::HertzMindlin {
                    youngs_modulus: raw.need(v, "youngs_modulus", raw.youngs_modulus, MODULUS)?,
                    poisson_ratio: raw.need(v, "poisson_ratio", raw.poisson_ratio, POISSON)?,
                    restitution: raw.need(v, "restitution", raw.restitution, RESTITUTION)?,
                })
            }
            "linear" => {
                raw.only(v, &["normal_stiffness", "shear_stiffness", "damping_ratio"])?;
                if raw.shear_stiffness == Some(0.0) {
                    return Err(v.err(
                        "contact.shear_stiffness",
                        format!("0 is not allowed: without a tangential spring there is no friction force and the body slides frictionless at every φ, which is not the problem this case judges; must be {}", SHEAR_STIFFNESS.describe()),
                    ));
                }
                Ok(ContactSpec::Linear {
                    normal_stiffness: raw.need(v, "normal_stiffness", raw.normal_stiffness, STIFFNESS)?,
                    shear_stiffness: raw.need(v, "shear_stiffness", raw.shear_stiffness, SHEAR_STIFFNESS)?,
                    damping_ratio: raw.need(
                        v,
                        "damping_ratio",
                        Some(raw.damping_ratio.unwrap_or(0.0)),
                        DAMPING_RATIO,
                    )?,
                })
            }
            other => Err(v.err(
                "contact.model",
                format!(
                    "`{}` is not a contact model here (allowed: \"hertz-mindlin\", \"linear\")",
                    clip(other)
                ),
            )),
        }
    }
}

pub const STIFFNESS: Bound = Bound::closed(1e-6, 1e16, "N/m");
pub const SHEAR_STIFFNESS: Bound = Bound::above(0.0, 1e16, "N/m");
pub const DAMPING_RATIO: Bound = Bound::closed(0.0, 1.0, "");

/// Hertz–Mindlin between two bodies of one material (or a body and a wall of its material, as
/// with one atom type in LIGGGHTS): E* = E / (2(1-ν²)), G* = E / (4(2-ν)(1+ν)).
pub fn hertz_mindlin(
    youngs_modulus: f64,
    poisson_ratio: f64,
    restitution: f64,
    friction: f64,
) -> HertzMindlin {
    let (e, nu) = (youngs_modulus, poisson_ratio);
    HertzMindlin::new(
        hertz::effective_modulus(e, nu, e, nu),
        hertz::effective_shear_modulus(e, nu, e, nu),
        hertz::restitution_beta(restitution),
        friction,
    )
}

/// The time step of `[numerics]`: `timestep` or `rayleigh_fraction` of the Rayleigh step (where the
/// law has one), exactly one of the two. Returns the step and the field it was given as.
pub fn choose_timestep(
    v: &Validator,
    timestep: Option<f64>,
    rayleigh_fraction: Option<f64>,
    rayleigh_step: Option<f64>,
) -> Result<(f64, &'static str), SpecError> {
    match (timestep, rayleigh_fraction) {
        (Some(dt), None) => Ok((v.positive("numerics.timestep", dt, "s")?, "timestep")),
        (None, Some(f)) => {
            let f = v.bounded("numerics.rayleigh_fraction", f, Bound::above(0.0, 10.0, ""))?;
            let rayleigh = rayleigh_step.ok_or_else(|| {
                v.err(
                    "numerics.rayleigh_fraction",
                    "needs a shear modulus: use contact.model = \"hertz-mindlin\" or give numerics.timestep",
                )
            })?;
            Ok((f * rayleigh, "rayleigh_fraction"))
        }
        (Some(_), Some(_)) => Err(v.err("numerics", "give either timestep or rayleigh_fraction, not both")),
        (None, None) => Err(v.err(
            "numerics.timestep",
            "missing (or give numerics.rayleigh_fraction)",
        )),
    }
}

/// Mass of a sphere (kg).
pub fn sphere_mass(radius: f64, density: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// Why a run stopped: what it was doing, and the instability the engine caught (with its numbers)
/// where that is the reason.
#[derive(Debug, Clone, thiserror::Error)]
#[error("case {case}, {run}: {}", self.reason())]
pub struct RunError {
    pub case: String,
    /// Which run: "friction 30°", "μ = 0.3, axisymmetric".
    pub run: String,
    /// What went wrong, or when the instability was caught.
    pub context: String,
    pub instability: Option<Instability>,
}

impl RunError {
    /// The reason without the case and run in front.
    pub fn reason(&self) -> String {
        match &self.instability {
            Some(i) => format!("{}: {i}", self.context),
            None => self.context.clone(),
        }
    }
}

/// One entry of a case file's `[tolerances]`: the value and why the case sets it. Written
/// `field = { value = 5e-3, reason = "…" }`; a bare number is read so that its error can say what
/// is missing.
#[derive(Clone, Debug, PartialEq)]
pub struct GivenTolerance {
    pub value: f64,
    pub reason: Option<String>,
}

impl<'de> Deserialize<'de> for GivenTolerance {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Form;
        impl<'de> serde::de::Visitor<'de> for Form {
            type Value = GivenTolerance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table { value = <number>, reason = \"why the case sets it\" }")
            }
            fn visit_f64<E: serde::de::Error>(self, value: f64) -> Result<GivenTolerance, E> {
                Ok(GivenTolerance { value, reason: None })
            }
            fn visit_i64<E: serde::de::Error>(self, value: i64) -> Result<GivenTolerance, E> {
                self.visit_f64(value as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, value: u64) -> Result<GivenTolerance, E> {
                self.visit_f64(value as f64)
            }
            fn visit_map<M: serde::de::MapAccess<'de>>(self, mut map: M) -> Result<GivenTolerance, M::Error> {
                use serde::de::Error;
                let (mut value, mut reason) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "value" => value = Some(map.next_value::<f64>()?),
                        "reason" => reason = Some(map.next_value::<String>()?),
                        other => return Err(M::Error::unknown_field(other, &["value", "reason"])),
                    }
                }
                Ok(GivenTolerance {
                    value: value.ok_or_else(|| M::Error::missing_field("value"))?,
                    reason: Some(reason.ok_or_else(|| M::Error::missing_field("reason"))?),
                })
            }
        }
        d.deserialize_any(Form)
    }
}

/// The tolerances a case applies: each field's value and, for those the case file sets, its reason.
pub trait Tolerances: Default {
    /// Every field by name, with its value.
    fn fields_mut(&mut self) -> Vec<(&'static str, &mut f64)>;
    fn reasons_mut(&mut self) -> &mut std::collections::BTreeMap<String, String>;
    fn reasons(&self) -> &std::collections::BTreeMap<String, String>;

    /// The defaults with the case file's entries applied; an entry must name a field and give its
    /// reason, a non-empty one.
    fn from_file(
        v: &Validator,
        given: &std::collections::BTreeMap<String, GivenTolerance>,
    ) -> Result<Self, SpecError> {
        let mut t = Self::default();
        let names: Vec<&str> = t.fields_mut().iter().map(|(n, _)| *n).collect();
        for (name, entry) in given {
            let field = format!("tolerances.{name}");
            let Some(reason) = entry.reason.as_deref().map(str::trim) else {
                return Err(v.err(
                    &field,
                    format!(
                        "a tolerance the case file sets needs its reason, which the report shows beside it: write {name} = {{ value = {}, reason = \"why this case needs it\" }}",
                        short(entry.value)
                    ),
                ));
            };
            if reason.is_empty() {
                return Err(v.err(
                    &format!("{field}.reason"),
                    "is empty: say why the case sets this tolerance",
                ));
            }
            let mut fields = t.fields_mut();
            let Some((_, slot)) = fields.iter_mut().find(|(n, _)| n == name) else {
                return Err(v.err(
                    &field,
                    format!("is not a tolerance of this kind (allowed: {})", names.join(", ")),
                ));
            };
            **slot = entry.value;
            t.reasons_mut().insert(name.clone(), reason.to_string());
        }
        Ok(t)
    }

    /// Why `field` has `value`: the rule of the default, stated with the value, or, where the case
    /// file set it, its reason and then the default's rule with the default's value.
    fn stated(&self, field: &str, value: f64, rule: impl Fn(f64) -> String) -> String {
        debug_assert!(
            Self::default().fields_mut().iter().any(|(n, _)| *n == field),
            "`{field}` is no tolerance field"
        );
        match self.reasons().get(field) {
            None => rule(value),
            Some(reason) => {
                let mut default = Self::default();
                let d = default
                    .fields_mut()
                    .into_iter()
                    .find(|(n, _)| *n == field)
                    .map_or(f64::NAN, |(_, v)| *v);
                format!(
                    "The case file sets {} (the default is {}): {} The default's reason: {}",
                    crate::report::format::tol(value),
                    crate::report::format::tol(d),
                    end_sentence(reason),
                    rule(d)
                )
            }
        }
    }
}

/// Adds to the report's reasons those the case file gave for tolerances no check states (one that
/// only classifies, as the incline's regime threshold, or one the case's checks do not use), so
/// that every reason given is shown.
pub fn unlisted_reasons<T: Tolerances + Clone>(tolerances: &T, bases: &mut Vec<serde_json::Value>) {
    let (mut applied, mut defaults) = (tolerances.clone(), T::default());
    let values: Vec<(&str, f64)> = applied.fields_mut().into_iter().map(|(n, v)| (n, *v)).collect();
    let default_values: Vec<f64> = defaults.fields_mut().into_iter().map(|(_, v)| *v).collect();
    for ((name, value), default) in values.into_iter().zip(default_values) {
        let Some(reason) = tolerances.reasons().get(name) else {
            continue;
        };
        let listed = bases.iter().any(|b| {
            b["basis"]
                .as_str()
                .is_some_and(|text| text.contains(reason.as_str()))
        });
        if !listed {
            bases.push(serde_json::json!({
                "quantity": format!("tolerances.{name}"),
                "basis": format!(
                    "The case file sets {} (the default is {}): {} No check of this case states it as its tolerance.",
                    crate::report::format::tol(value),
                    crate::report::format::tol(default),
                    end_sentence(reason)
                ),
            }));
        }
    }
}

/// What a `[tolerances]` field allows, for type errors: the entry, its value or its reason.
pub fn tolerance_hint(field: &str, range: &str) -> Option<String> {
    Some(if field.ends_with(".reason") {
        "a non-empty string saying why the case sets the tolerance".into()
    } else if field.ends_with(".value") {
        format!("a number in {range}")
    } else {
        format!("a table {{ value = <a number in {range}>, reason = \"why the case sets it\" }}")
    })
}

/// A sentence with its full stop.
fn end_sentence(s: &str) -> String {
    if s.ends_with(['.', '!', '?']) {
        s.to_string()
    } else {
        format!("{s}.")
    }
}
