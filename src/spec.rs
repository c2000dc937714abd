//! Case files: discovery, parsing and validation. Every error names the file and the field.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use sha2::{Digest, Sha256};

use crate::cases::fcc::{FccSpec, RawFccSpec};
use crate::cases::incline::{InclineSpec, RawInclineSpec};

/// A bad case file or path: which file, which field, what is allowed.
#[derive(Debug, thiserror::Error)]
#[error("{}: {field}: {message}", file.display())]
pub struct SpecError {
    pub file: PathBuf,
    pub field: String,
    pub message: String,
}

impl SpecError {
    pub fn new(file: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError {
            file: file.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// A parsed, validated case of any kind.
#[derive(Clone, Debug)]
pub enum CaseSpec {
    Incline(InclineSpec),
    Fcc(FccSpec),
}

impl CaseSpec {
    pub fn common(&self) -> &Common {
        match self {
            CaseSpec::Incline(s) => &s.common,
            CaseSpec::Fcc(s) => &s.common,
        }
    }
}

/// Keys every case file has.
#[derive(Clone, Debug)]
pub struct Common {
    pub id: String,
    pub kind: String,
    pub title: String,
    pub reference: String,
}

/// One case file as read from disk.
#[derive(Clone, Debug)]
pub struct CaseFile {
    pub path: PathBuf,
    pub sha256: String,
    pub spec: CaseSpec,
}

/// Expands folders into the `*.toml` files they hold (sorted), keeps files as given.
pub fn discover(paths: &[PathBuf]) -> Result<Vec<PathBuf>, SpecError> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let entries = std::fs::read_dir(path).map_err(|e| SpecError::new(path, "path", e.to_string()))?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
                .collect();
            if found.is_empty() {
                return Err(SpecError::new(path, "path", "folder holds no .toml case file"));
            }
            found.sort();
            files.extend(found);
        } else if path.is_file() {
            files.push(path.clone());
        } else {
            return Err(SpecError::new(path, "path", "no such file or folder"));
        }
    }
    Ok(files)
}

/// Reads and validates every file; ids must be unique.
pub fn load_all(paths: &[PathBuf]) -> Result<Vec<CaseFile>, SpecError> {
    let files = discover(paths)?;
    let mut cases: Vec<CaseFile> = Vec::new();
    for file in files {
        let case = load(&file)?;
        if let Some(other) = cases.iter().find(|c| c.spec.common().id == case.spec.common().id) {
            return Err(SpecError::new(
                &file,
                "id",
                format!(
                    "`{}` is already used by {}",
                    case.spec.common().id,
                    other.path.display()
                ),
            ));
        }
        cases.push(case);
    }
    Ok(cases)
}

pub fn load(path: &Path) -> Result<CaseFile, SpecError> {
    let bytes = std::fs::read(path).map_err(|e| SpecError::new(path, "file", e.to_string()))?;
    let text =
        String::from_utf8(bytes.clone()).map_err(|_| SpecError::new(path, "file", "not UTF-8 text"))?;
    let spec = parse(path, &text)?;
    Ok(CaseFile {
        path: path.to_path_buf(),
        sha256: format!("{:x}", Sha256::digest(&bytes)),
        spec,
    })
}

/// Parses a case file's text; `path` is only used to name the file in errors.
pub fn parse(path: &Path, text: &str) -> Result<CaseSpec, SpecError> {
    let value: toml::Table = toml::from_str(text).map_err(|e| toml_error(path, text, &e, "toml", None))?;
    const KINDS: &str = "allowed: \"incline\", \"fcc-triaxial\"";
    let kind = match value.get("kind") {
        Some(toml::Value::String(k)) => k.clone(),
        Some(other) => {
            return Err(SpecError::new(
                path,
                "kind",
                format!("is a {}, not a string ({KINDS})", other.type_str()),
            ))
        }
        None => return Err(SpecError::new(path, "kind", format!("missing ({KINDS})"))),
    };
    match kind.as_str() {
        "incline" => {
            let raw: RawInclineSpec = typed(path, text, crate::cases::incline::allowed)?;
            Ok(CaseSpec::Incline(InclineSpec::from_raw(path, raw)?))
        }
        "fcc-triaxial" => {
            let raw: RawFccSpec = typed(path, text, crate::cases::fcc::allowed)?;
            Ok(CaseSpec::Fcc(FccSpec::from_raw(path, raw)?))
        }
        other => Err(SpecError::new(
            path,
            "kind",
            format!("`{}` is not a case kind ({KINDS})", clip(other)),
        )),
    }
}

/// Deserializes a kind's raw spec, naming the field of a type error, a missing or an unknown key,
/// with what that field allows (`allowed` maps a dotted field to its description).
fn typed<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
    allowed: fn(&str) -> Option<String>,
) -> Result<T, SpecError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let at = e.path().to_string();
        let at = if at == "." { String::new() } else { at };
        let inner = e.into_inner();
        let message = inner.message().trim().to_string();
        let key = ["missing field `", "unknown field `"]
            .iter()
            .find_map(|p| message.strip_prefix(p))
            .and_then(|rest| rest.split('`').next());
        let field = match (key, at.is_empty()) {
            (Some(k), true) => k.to_string(),
            (Some(k), false) if !at.ends_with(k) => format!("{at}.{k}"),
            _ if at.is_empty() => "toml".to_string(),
            _ => at,
        };
        toml_error(path, text, &inner, &field, allowed(&field))
    })
}

/// A toml or serde error with the file, the field, the line and what the field allows.
fn toml_error(
    path: &Path,
    text: &str,
    e: &toml::de::Error,
    field: &str,
    allowed: Option<String>,
) -> SpecError {
    let message = shorten_numbers(e.message().trim());
    let place = match e.span() {
        Some(span) => format!(
            "line {}: ",
            text[..span.start.min(text.len())].matches('\n').count() + 1
        ),
        None => String::new(),
    };
    let allowed = allowed.map(|a| format!(" (allowed: {a})")).unwrap_or_default();
    SpecError::new(path, field, format!("{place}{message}{allowed}"))
}

/// Long runs of digits in a message (a float printed in full) in short exponent form.
fn shorten_numbers(message: &str) -> String {
    let mut out = String::new();
    let mut rest = message;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let tail = &rest[start..];
        let end = tail
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || c == '-' || c == '+'))
            .unwrap_or(tail.len());
        let token = &tail[..end];
        match token.parse::<f64>() {
            Ok(v) if token.len() > 12 => out.push_str(&short(v)),
            _ => out.push_str(token),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// A string from a case file, cut to a length that fits in a message.
pub fn clip(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(40).collect::<String>())
    }
}

/// A number in a few characters: 0.25, 1e-308, 1.2345e12, NaN, inf.
pub fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let plain = format!("{v}");
    if (1e-3..1e6).contains(&v.abs()) && plain.len() <= 10 {
        plain
    } else {
        let e = format!("{v:e}");
        // Up to six significant digits: enough to recognise the number, short enough to read.
        match e.split_once('e') {
            Some((mantissa, exp)) if mantissa.len() > 8 => {
                format!("{:.5}e{exp}", mantissa.parse::<f64>().unwrap_or(v))
            }
            _ => e,
        }
    }
}

/// An allowed range of a number: each end open or closed; `hi` may be infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    pub lo: f64,
    pub lo_closed: bool,
    pub hi: f64,
    pub hi_closed: bool,
    pub unit: &'static str,
}

impl Bound {
    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: true,
            hi,
            hi_closed: true,
            unit,
        }
    }

    /// (lo, hi].
    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: false,
            hi,
            hi_closed: true,
            unit,
        }
    }

    /// [lo, hi).
    pub const fn below(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: true,
            hi,
            hi_closed: false,
            unit,
        }
    }

    /// (lo, hi).
    pub const fn open(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: false,
            hi,
            hi_closed: false,
            unit,
        }
    }

    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed { v >= self.lo } else { v > self.lo };
        let below = if self.hi_closed { v <= self.hi } else { v < self.hi };
        v.is_finite() && above && below
    }

    /// "a number in (0, 1]", "a number > 0 m".
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        if self.hi.is_infinite() {
            let op = if self.lo_closed { "≥" } else { ">" };
            return format!("a finite number {op} {}{unit}", short(self.lo));
        }
        format!(
            "a number in {}{}, {}{}{unit}",
            if self.lo_closed { "[" } else { "(" },
            short(self.lo),
            short(self.hi),
            if self.hi_closed { "]" } else { ")" }
        )
    }
}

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

/// The time step against its stability limit: below it, and not absurdly far below.
pub fn check_timestep(v: &Validator, field: &str, dt: f64, limit: f64, what: &str) -> Result<(), SpecError> {
    if dt.is_nan() || limit.is_nan() || dt > limit {
        return Err(v.err(
            field,
            format!("time step {} s is above the {what} {} s", short(dt), short(limit)),
        ));
    }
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

/// Checks used by every kind's validation.
pub struct Validator<'a> {
    pub file: &'a Path,
}

impl Validator<'_> {
    pub fn err(&self, field: &str, message: impl Into<String>) -> SpecError {
        SpecError::new(self.file, field, message)
    }

    /// `value` if it lies in `bound`; else a refusal naming the field, the value and the range.
    pub fn bounded(&self, field: &str, value: f64, bound: Bound) -> Result<f64, SpecError> {
        if bound.contains(value) {
            Ok(value)
        } else {
            Err(self.err(
                field,
                format!("{} is not allowed: must be {}", short(value), bound.describe()),
            ))
        }
    }

    pub fn positive(&self, field: &str, value: f64, unit: &str) -> Result<f64, SpecError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Err(self.err(
                field,
                format!(
                    "{} is not allowed: must be a finite number > 0{unit}",
                    short(value)
                ),
            ))
        }
    }

    /// lo ≤ value < hi, or lo < value ≤ hi, as the flags say.
    pub fn within(
        &self,
        field: &str,
        value: f64,
        lo: (f64, bool),
        hi: (f64, bool),
        unit: &str,
    ) -> Result<f64, SpecError> {
        let bound = Bound {
            lo: lo.0,
            lo_closed: lo.1,
            hi: hi.0,
            hi_closed: hi.1,
            unit: "",
        };
        if bound.contains(value) {
            Ok(value)
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            let range = format!(
                "{}{}, {}{}",
                if lo.1 { "[" } else { "(" },
                short(lo.0),
                short(hi.0),
                if hi.1 { "]" } else { ")" }
            );
            Err(self.err(
                field,
                format!("{} is not allowed: must lie in {range}{unit}", short(value)),
            ))
        }
    }

    /// A list of at most `max` entries, at least one.
    pub fn list_len(&self, field: &str, len: usize, max: usize) -> Result<(), SpecError> {
        if len == 0 {
            Err(self.err(field, format!("is empty: give 1 to {max} values")))
        } else if len > max {
            Err(self.err(field, format!("has {len} values: allowed 1 to {max}")))
        } else {
            Ok(())
        }
    }

    /// A derived quantity that must come out finite and positive, named with the fields it comes from.
    pub fn derived(&self, fields: &str, what: &str, value: f64) -> Result<f64, SpecError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.err(
                fields,
                format!(
                    "{what} computes to {} from these values: they are outside what the engine can represent",
                    short(value)
                ),
            ))
        }
    }

    /// Poisson's ratio of an elastic solid: −1 < ν < 0.5 (0.5 is incompressible, outside Hertz–Mindlin).
    pub fn poisson_ratio(&self, field: &str, value: f64) -> Result<f64, SpecError> {
        self.within(field, value, (-1.0, false), (0.5, false), "")
    }

    pub fn identifier(&self, field: &str, value: &str) -> Result<(), SpecError> {
        let shown = clip(value);
        let ok = !value.is_empty()
            && value.len() <= 80
            && value
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
        if ok {
            Ok(())
        } else {
            Err(self.err(
                field,
                format!("`{shown}` must be 1–80 characters of a–z, 0–9, '-' or '_' (it names a folder)"),
            ))
        }
    }

    pub fn text(&self, field: &str, value: &str) -> Result<(), SpecError> {
        if value.trim().is_empty() {
            Err(self.err(field, "must not be empty"))
        } else {
            Ok(())
        }
    }
}

/// `[contact]` of a case file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "model", deny_unknown_fields)]
pub enum ContactSpec {
    #[serde(rename = "hertz-mindlin")]
    HertzMindlin {
        youngs_modulus: f64,
        poisson_ratio: f64,
        restitution: f64,
    },
    #[serde(rename = "linear")]
    Linear {
        normal_stiffness: f64,
        shear_stiffness: f64,
        #[serde(default)]
        damping_ratio: f64,
    },
}

impl ContactSpec {
    pub fn validate(&self, v: &Validator) -> Result<(), SpecError> {
        match *self {
            ContactSpec::HertzMindlin {
                youngs_modulus,
                poisson_ratio,
                restitution,
            } => {
                v.bounded("contact.youngs_modulus", youngs_modulus, MODULUS)?;
                v.bounded("contact.poisson_ratio", poisson_ratio, POISSON)?;
                v.bounded("contact.restitution", restitution, RESTITUTION)?;
            }
            ContactSpec::Linear {
                normal_stiffness,
                shear_stiffness,
                damping_ratio,
            } => {
                v.bounded("contact.normal_stiffness", normal_stiffness, STIFFNESS)?;
                if shear_stiffness == 0.0 {
                    return Err(v.err(
                        "contact.shear_stiffness",
                        format!("0 is not allowed: without a tangential spring there is no friction force and the body slides frictionless at every φ, which is not the problem this case judges; must be {}", SHEAR_STIFFNESS.describe()),
                    ));
                }
                v.bounded("contact.shear_stiffness", shear_stiffness, SHEAR_STIFFNESS)?;
                v.bounded("contact.damping_ratio", damping_ratio, DAMPING_RATIO)?;
            }
        }
        Ok(())
    }
}

pub const STIFFNESS: Bound = Bound::closed(1e-6, 1e16, "N/m");
pub const SHEAR_STIFFNESS: Bound = Bound::above(0.0, 1e16, "N/m");
pub const DAMPING_RATIO: Bound = Bound::closed(0.0, 1.0, "");
