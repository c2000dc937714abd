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
    let value: toml::Table = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    let kind = match value.get("kind") {
        Some(toml::Value::String(k)) => k.clone(),
        Some(_) => return Err(SpecError::new(path, "kind", "must be a string")),
        None => {
            return Err(SpecError::new(
                path,
                "kind",
                "missing (allowed: \"incline\", \"fcc-triaxial\")",
            ))
        }
    };
    match kind.as_str() {
        "incline" => {
            let raw = toml::from_str::<RawInclineSpec>(text).map_err(|e| toml_error(path, text, &e))?;
            Ok(CaseSpec::Incline(InclineSpec::from_raw(path, raw)?))
        }
        "fcc-triaxial" => {
            let raw = toml::from_str::<RawFccSpec>(text).map_err(|e| toml_error(path, text, &e))?;
            Ok(CaseSpec::Fcc(FccSpec::from_raw(path, raw)?))
        }
        other => Err(SpecError::new(
            path,
            "kind",
            format!("`{other}` is not a case kind (allowed: \"incline\", \"fcc-triaxial\")"),
        )),
    }
}

/// serde/toml errors carry the key; keep it, with the file and line in front.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> SpecError {
    let message = e.message().trim().to_string();
    let field = field_in_message(&message).unwrap_or_else(|| "toml".into());
    let place = match e.span() {
        Some(span) => format!(
            "line {}: ",
            text[..span.start.min(text.len())].matches('\n').count() + 1
        ),
        None => String::new(),
    };
    SpecError::new(path, field, format!("{place}{message}"))
}

fn field_in_message(message: &str) -> Option<String> {
    let start = message.find('`')? + 1;
    let end = start + message[start..].find('`')?;
    Some(message[start..end].to_string())
}

/// Checks used by every kind's validation.
pub struct Validator<'a> {
    pub file: &'a Path,
}

impl Validator<'_> {
    pub fn err(&self, field: &str, message: impl Into<String>) -> SpecError {
        SpecError::new(self.file, field, message)
    }

    pub fn positive(&self, field: &str, value: f64, unit: &str) -> Result<f64, SpecError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.err(field, format!("must be a finite number > 0 {unit} (got {value})")))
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
        let above = if lo.1 { value >= lo.0 } else { value > lo.0 };
        let below = if hi.1 { value <= hi.0 } else { value < hi.0 };
        if value.is_finite() && above && below {
            Ok(value)
        } else {
            let range = format!(
                "{}{}, {}{}",
                if lo.1 { "[" } else { "(" },
                lo.0,
                hi.0,
                if hi.1 { "]" } else { ")" }
            );
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Err(self.err(field, format!("must lie in {range}{unit} (got {value})")))
        }
    }

    /// Poisson's ratio of an elastic solid: −1 < ν < 0.5 (0.5 is incompressible, outside Hertz–Mindlin).
    pub fn poisson_ratio(&self, field: &str, value: f64) -> Result<f64, SpecError> {
        self.within(field, value, (-1.0, false), (0.5, false), "")
    }

    pub fn identifier(&self, field: &str, value: &str) -> Result<(), SpecError> {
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
                format!("`{value}` must be 1–80 characters of a–z, 0–9, '-' or '_' (it names a folder)"),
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
                v.positive("contact.youngs_modulus", youngs_modulus, "Pa")?;
                v.poisson_ratio("contact.poisson_ratio", poisson_ratio)?;
                v.within("contact.restitution", restitution, (0.0, false), (1.0, true), "")?;
            }
            ContactSpec::Linear {
                normal_stiffness,
                shear_stiffness,
                damping_ratio,
            } => {
                v.positive("contact.normal_stiffness", normal_stiffness, "N/m")?;
                v.within(
                    "contact.shear_stiffness",
                    shear_stiffness,
                    (0.0, true),
                    (f64::INFINITY, false),
                    "N/m",
                )?;
                v.within(
                    "contact.damping_ratio",
                    damping_ratio,
                    (0.0, true),
                    (1.0, true),
                    "",
                )?;
            }
        }
        Ok(())
    }
}
