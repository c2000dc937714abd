//! Verification cases. A case kind is one folder here and one row of `Registry::builtin`: it reads
//! its files (`CaseKind`), and a case it read states its work, runs on our engine, is judged from
//! its series and presents itself to the report (`Case`). Nothing outside the folder, the
//! registry row and the kind's narrative template names a kind.

pub mod common;
pub mod fcc;
pub mod impact;
pub mod incline;

use std::any::Any;
use std::path::{Path, PathBuf};

use indicatif::ProgressBar;
use sha2::{Digest, Sha256};

use crate::check::Check;
use crate::outcome::{Column, Outcome, Params, Run, Scalar, Series};
use crate::plan::Plan;
use crate::report::Presentation;
use crate::spec::{clip, Common, SpecError};

pub use common::RunError;

/// The case files shipped in `cases/`, by id: a package whose case carries one of these ids must
/// carry its text.
pub const SHIPPED: [(&str, &str); 8] = [
    (
        "incline-sphere-artigaut2019",
        include_str!("../../cases/incline-sphere-artigaut2019.toml"),
    ),
    (
        "incline-disk-kebray1995",
        include_str!("../../cases/incline-disk-kebray1995.toml"),
    ),
    (
        "fcc-triaxial-knight2014",
        include_str!("../../cases/fcc-triaxial-knight2014.toml"),
    ),
    (
        "fcc-triaxial-huang2014",
        include_str!("../../cases/fcc-triaxial-huang2014.toml"),
    ),
    (
        "fcc-truetriaxial-barreto2009",
        include_str!("../../cases/fcc-truetriaxial-barreto2009.toml"),
    ),
    (
        "fcc-walls-otsubo2016",
        include_str!("../../cases/fcc-walls-otsubo2016.toml"),
    ),
    (
        "impact-chung-ooi2011",
        include_str!("../../cases/impact-chung-ooi2011.toml"),
    ),
    (
        "fcc-walls-odonovan2013",
        include_str!("../../cases/fcc-walls-odonovan2013.toml"),
    ),
];

/// What the command line asks of every kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// The studies' full sample sizes rather than the reduced default (kinds without reduced
    /// samples ignore it).
    pub full: bool,
}

/// A case kind: its `kind = "..."` name and how its files are read.
pub trait CaseKind: Send + Sync {
    fn name(&self) -> &'static str;
    /// Reads and validates the text of a case file of this kind (`path` names it in errors).
    fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError>;
    /// What a dotted field of this kind allows, for errors found before `parse` (a file that is
    /// not valid TOML, such as a number too large for its type).
    fn allowed(&self, _field: &str) -> Option<String> {
        None
    }
}

/// What every case type has without writing it: a boxed copy and its concrete type.
pub trait CaseBase {
    fn clone_box(&self) -> Box<dyn Case>;
    /// The concrete spec, for code that knows its kind (benchmarks, tests).
    fn as_any(&self) -> &dyn Any;
}

impl<T: Case + Clone + 'static> CaseBase for T {
    fn clone_box(&self) -> Box<dyn Case> {
        Box::new(self.clone())
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// A validated case of some kind.
pub trait Case: CaseBase + Send + Sync + std::fmt::Debug {
    fn common(&self) -> &Common;
    /// Applies the run options (`--full`).
    fn apply(&mut self, _options: &RunOptions) {}
    /// Work and memory before it runs, with one run per thread at a time.
    fn plan(&self, threads: usize) -> Plan;
    /// Runs the case on our engine.
    fn run(&self, progress: &ProgressBar) -> Result<Outcome, RunError>;
    /// Judges series and scalars against the analytic solution: from the outcome alone, whichever
    /// code produced it.
    fn judge(&self, outcome: &Outcome) -> Result<Vec<Check>, String>;
    /// What the report shows of the case.
    fn present(&self, outcome: &Outcome, checks: &[Check]) -> Presentation;
    /// The parameters and numerics the report states.
    fn parameters(&self) -> Params;
    /// The runs a result of the case holds: each one's label (its file's stem) and parameters.
    fn expected_runs(&self) -> Vec<(String, Params)>;
    /// The columns a series may have (our runs write them; another code's are mapped onto them).
    fn series_columns(&self) -> Vec<Column>;
    /// Completes another code's series of run `label`: derives what it need not write from what
    /// it did and returns what was derived, or says what is missing.
    fn complete(&self, label: &str, series: &mut Series) -> Result<Vec<String>, String>;
    /// The columns another code's run `label` could not sum contact by contact, from its contacts
    /// at each sample (`[files.contacts]`): each column, its values (one per snapshot) and how it
    /// was derived.
    fn contact_columns(
        &self,
        _label: &str,
        _contacts: &[crate::grade::contacts::ContactSet],
    ) -> Result<Vec<(Column, Vec<f64>, String)>, String> {
        Err(format!(
            "case kind `{}` derives nothing from per-contact files: remove [files.contacts]",
            self.common().kind
        ))
    }
    /// What a run's summary states that another code's series shows too (the incline's regime,
    /// classified from the series' end as for our runs).
    fn summarize(&self, _label: &str, _series: &Series) -> Params {
        Params::new()
    }
    /// Takes the tangential spring a graded code declares (`[law]` in its `submission.toml`), so
    /// that the references integrating the spring through a changing overlap integrate the
    /// code's. A kind whose references assume the total spring refuses the incremental one.
    fn declare_spring(&mut self, spring: crate::analytic::affine::TangentialSpring) -> Result<(), String> {
        match spring {
            crate::analytic::affine::TangentialSpring::Total => Ok(()),
            other => Err(format!(
                "case kind `{}` is judged with the total tangential spring only (its references assume F = −kt(δ) ξ), not the {}",
                self.common().kind,
                other.formula()
            )),
        }
    }
    /// Scalars a run finds beyond its series, from another code's runs where it reported none.
    fn derived_scalars(&self, _runs: &[Run]) -> Vec<Scalar> {
        Vec::new()
    }
    /// The figures that set several codes' results of the case side by side (`demverify
    /// compare`), each code in its own colour against the analytic curve.
    fn compare_figures(&self, _codes: &[(String, Outcome)]) -> Vec<crate::report::figure::Figure> {
        Vec::new()
    }
}

impl Clone for Box<dyn Case> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The case kinds a run knows.
pub struct Registry {
    kinds: Vec<Box<dyn CaseKind>>,
}

impl Registry {
    /// The kinds of this crate: one row each.
    pub fn builtin() -> Registry {
        Registry {
            kinds: vec![
                Box::new(incline::Kind),
                Box::new(fcc::Kind),
                Box::new(impact::Kind),
            ],
        }
    }

    /// The registry with one more kind.
    pub fn with(mut self, kind: Box<dyn CaseKind>) -> Registry {
        self.kinds.push(kind);
        self
    }

    pub fn find(&self, name: &str) -> Option<&dyn CaseKind> {
        self.kinds.iter().find(|k| k.name() == name).map(|k| k.as_ref())
    }

    pub fn kinds(&self) -> impl Iterator<Item = &dyn CaseKind> {
        self.kinds.iter().map(|k| k.as_ref())
    }

    fn allowed(&self) -> String {
        let names: Vec<String> = self.kinds.iter().map(|k| format!("\"{}\"", k.name())).collect();
        format!("allowed: {}", names.join(", "))
    }

    /// Parses a case file's text: its `kind` picks the kind that reads the rest.
    pub fn parse(&self, path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
        let value: toml::Table = toml::from_str(text).map_err(|e| {
            let field = crate::spec::syntax_field(text, &e);
            let allowed = crate::spec::kind_line(text)
                .and_then(|name| self.find(&name))
                .and_then(|kind| kind.allowed(&field));
            crate::spec::toml_error(path, text, &e, &field, allowed)
        })?;
        let kind = match value.get("kind") {
            Some(toml::Value::String(k)) => k.clone(),
            Some(other) => {
                return Err(SpecError::new(
                    path,
                    "kind",
                    format!("is a {}, not a string ({})", other.type_str(), self.allowed()),
                ))
            }
            None => {
                return Err(SpecError::new(
                    path,
                    "kind",
                    format!("missing ({})", self.allowed()),
                ))
            }
        };
        match self.find(&kind) {
            Some(k) => k.parse(path, text),
            None => Err(SpecError::new(
                path,
                "kind",
                format!("`{}` is not a case kind ({})", clip(&kind), self.allowed()),
            )),
        }
    }

    /// Reads and validates one file.
    pub fn load(&self, path: &Path) -> Result<CaseFile, SpecError> {
        let bytes = std::fs::read(path).map_err(|e| SpecError::new(path, "file", e.to_string()))?;
        let text = std::str::from_utf8(&bytes).map_err(|_| SpecError::new(path, "file", "not UTF-8 text"))?;
        let spec = self.parse(path, text)?;
        Ok(CaseFile {
            path: path.to_path_buf(),
            sha256: format!("{:x}", Sha256::digest(&bytes)),
            spec,
        })
    }

    /// Reads and validates every file of `paths` (folders expanded); ids must be unique.
    pub fn load_all(&self, paths: &[PathBuf]) -> Result<Vec<CaseFile>, SpecError> {
        let mut cases: Vec<CaseFile> = Vec::new();
        for file in discover(paths)? {
            let case = self.load(&file)?;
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
}

/// One case file as read from disk.
#[derive(Clone, Debug)]
pub struct CaseFile {
    pub path: PathBuf,
    pub sha256: String,
    pub spec: Box<dyn Case>,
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

/// `Registry::builtin().load(path)`.
pub fn load(path: &Path) -> Result<CaseFile, SpecError> {
    Registry::builtin().load(path)
}

/// `Registry::builtin().load_all(paths)`.
pub fn load_all(paths: &[PathBuf]) -> Result<Vec<CaseFile>, SpecError> {
    Registry::builtin().load_all(paths)
}

/// `Registry::builtin().parse(path, text)`.
pub fn parse(path: &Path, text: &str) -> Result<Box<dyn Case>, SpecError> {
    Registry::builtin().parse(path, text)
}
