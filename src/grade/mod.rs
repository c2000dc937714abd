//! Grading another code's results: its `submission.toml` (who computed what, and how its files
//! map onto a case's series) and one file per run, read into the same `Outcome` our engine
//! produces, then judged by the case's own `judge`.

pub mod contacts;
pub mod read;
pub mod units;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::analytic::affine::TangentialSpring;
use crate::cases::Case;
use crate::check::Check;
use crate::outcome::{Column, Outcome, Params, Run, Scalar, Series};
use read::{Format, Table};

/// The file a results folder describes itself in.
pub const SUBMISSION: &str = "submission.toml";

/// Who computed the results and with what: shown on the report's front page and on every case.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CodeInfo {
    pub name: String,
    pub version: String,
    /// Everything else the submission states (contact model, integrator, Δt, damping, units...).
    #[serde(flatten)]
    pub settings: BTreeMap<String, toml::Value>,
    /// The law the submission declares (its `[law]` table), carried to what is written of it.
    #[serde(skip)]
    pub law: Option<LawInfo>,
}

impl CodeInfo {
    pub fn label(&self) -> String {
        format!("{} {}", self.name, self.version)
    }

    /// The settings as the report states them: key in words, value as written (a number in
    /// significant digits, not tera's fixed-point `0.0000001`).
    pub fn settings_text(&self) -> Vec<(String, String)> {
        let mut out: Vec<(String, String)> = self
            .settings
            .iter()
            .map(|(k, v)| (k.replace('_', " "), setting_text(v)))
            .collect();
        if let Some(law) = self.law {
            out.push((
                "tangential spring".into(),
                format!(
                    "{} (declared; the references integrate it)",
                    law.tangential_spring.formula()
                ),
            ));
        }
        out
    }

    /// The Numerics table of a graded case: the code's own, as its submission states them,
    /// since demverify's numerics for the case (time step, damping, servo) are not what ran.
    pub fn numerics_table(&self) -> crate::report::Table {
        let mut rows = vec![vec!["Code".to_string(), self.label(), String::new()]];
        rows.extend(
            self.settings_text()
                .into_iter()
                .map(|(k, v)| vec![k, v, SUBMISSION.to_string()]),
        );
        crate::report::Table {
            caption: format!(
                "Numerics of {}, as its {SUBMISSION} states them (the case file's numerics are demverify's own and did not run here)",
                self.name
            ),
            header: vec!["Setting".into(), "Value".into(), "Source".into()],
            rows,
            math_columns: vec![],
        }
    }
}

fn setting_text(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => crate::report::format::sig(*f, 6),
        toml::Value::Array(items) => items.iter().map(setting_text).collect::<Vec<_>>().join(", "),
        other => other.to_string(),
    }
}

/// How one column of the case's series is found in a file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    /// The file's name of the column (default: the series' name).
    pub source: Option<String>,
    /// The unit the file writes it in (default: the one its header gives; one of them is needed).
    pub unit: Option<String>,
    /// A factor applied before the unit conversion (default 1).
    #[serde(default = "one")]
    pub scale: f64,
    /// +1 or −1: the code's sign convention against the series' (default +1).
    #[serde(default = "one")]
    pub sign: f64,
}

/// What each field of `submission.toml` takes.
fn allowed(field: &str) -> Option<String> {
    Some(match field {
        "code" => "a table with name, version and the code's settings".into(),
        "code.name" | "code.version" => "a string".into(),
        "files.format" => format!("one of {}", Format::ALLOWED),
        "files.timestep_s" => "a time step > 0 (s)".into(),
        f if f.starts_with("files.runs") => "a table of run label = \"file name\"".into(),
        "files.contacts" => {
            "a table: overlap, normal_force, tangential_force (the dump's column names) and runs".into()
        }
        "files.contacts.overlap" => "the dump's column of the overlap (m), a string".into(),
        "files.contacts.normal_force" | "files.contacts.tangential_force" => {
            "an array of 1 column name (the magnitude or a signed value) or 3 (x, y, z components), in N"
                .into()
        }
        f if f.starts_with("files.contacts.runs") => "a table of run label = \"dump local file name\"".into(),
        "law" => "a table: tangential_spring".into(),
        "law.tangential_spring" => {
            "\"total\" (F = −kt(δ) ξ, the case's) or \"incremental\" (ΔF = −kt(δ) Δu, as YADE's Mindlin law)"
                .into()
        }
        f if f.starts_with("columns") => "a table per series column: source, unit, scale, sign".into(),
        f if f.starts_with("scalars") => "an array of tables with quantity, value, uncertainty".into(),
        _ => return None,
    })
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Files {
    #[serde(default)]
    pub format: Format,
    /// The code's time step (s): turns a `TimeStep` column (LAMMPS `fix ave/time`) into time.
    pub timestep_s: Option<f64>,
    /// Run label → file (relative to the folder); default `<label>.csv`.
    #[serde(default)]
    pub runs: BTreeMap<String, String>,
    /// Each run's contacts at every sample (`dump local`), for what the code could not sum
    /// contact by contact.
    pub contacts: Option<contacts::ContactsMap>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarEntry {
    pub quantity: String,
    pub value: f64,
    pub uncertainty: Option<f64>,
}

/// The code's contact law where it may depart from the case's: the references that integrate
/// it then integrate the code's.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LawInfo {
    #[serde(default)]
    pub tangential_spring: TangentialSpring,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Submission {
    pub code: CodeInfo,
    /// Absent: the case's law.
    pub law: Option<LawInfo>,
    #[serde(default)]
    pub files: Files,
    #[serde(default)]
    pub columns: BTreeMap<String, ColumnMap>,
    /// Numbers the code found beyond its series (a transition search, say).
    #[serde(default)]
    pub scalars: Vec<ScalarEntry>,
}

/// Why a results folder cannot be graded: the file, and where in it.
#[derive(Clone, Debug, PartialEq)]
pub struct GradeError {
    pub file: PathBuf,
    pub message: String,
}

impl std::fmt::Display for GradeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.file.display(), self.message)
    }
}

fn error(file: &Path, message: impl Into<String>) -> GradeError {
    GradeError {
        file: file.to_path_buf(),
        message: message.into(),
    }
}

impl Submission {
    pub fn load(dir: &Path) -> Result<Submission, GradeError> {
        let path = dir.join(SUBMISSION);
        let text = std::fs::read_to_string(&path).map_err(|e| error(&path, e.to_string()))?;
        let mut sub: Submission = crate::spec::typed(&path, &text, allowed).map_err(|e| GradeError {
            file: path.clone(),
            message: e
                .to_string()
                .trim_start_matches(&format!("{}: ", path.display()))
                .to_string(),
        })?;
        if let Some(dt) = sub.files.timestep_s {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(error(
                    &path,
                    format!("field `files.timestep_s`: {dt} is not a positive time step (s)"),
                ));
            }
        }
        for (name, map) in &sub.columns {
            if map.sign != 1.0 && map.sign != -1.0 {
                return Err(error(
                    &path,
                    format!("field `columns.{name}.sign`: {} (allowed: 1 or -1)", map.sign),
                ));
            }
            if !(map.scale.is_finite() && map.scale != 0.0) {
                return Err(error(
                    &path,
                    format!(
                        "field `columns.{name}.scale`: {} (allowed: a finite non-zero factor)",
                        map.scale
                    ),
                ));
            }
        }
        let contact_files = sub.files.contacts.iter().flat_map(|c| {
            c.runs
                .iter()
                .map(|(l, f)| (format!("files.contacts.runs.{l}"), f))
        });
        for (field, file) in sub
            .files
            .runs
            .iter()
            .map(|(l, f)| (format!("files.runs.{l}"), f))
            .chain(contact_files)
        {
            let plain = Path::new(file)
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_)));
            if !plain || file.is_empty() {
                return Err(error(
                    &path,
                    format!("field `{field}`: `{file}` is not a file name inside the folder"),
                ));
            }
        }
        if let Some(c) = &sub.files.contacts {
            c.check().map_err(|m| error(&path, m))?;
        }
        for (i, s) in sub.scalars.iter().enumerate() {
            if !s.value.is_finite() {
                return Err(error(
                    &path,
                    format!("field `scalars[{i}].value`: {} is not a finite number", s.value),
                ));
            }
            if s.uncertainty.is_some_and(|u| !(u.is_finite() && u >= 0.0)) {
                return Err(error(
                    &path,
                    format!("field `scalars[{i}].uncertainty`: must be a finite number ≥ 0"),
                ));
            }
            if sub.scalars[..i].iter().any(|o| o.quantity == s.quantity) {
                return Err(error(
                    &path,
                    format!("field `scalars[{i}]`: `{}` is given twice", s.quantity),
                ));
            }
        }
        sub.code.law = sub.law;
        if sub.code.name.trim().is_empty() || sub.code.version.trim().is_empty() {
            return Err(error(
                &path,
                "fields `code.name` and `code.version`: must not be empty",
            ));
        }
        Ok(sub)
    }

    /// The tangential spring the code declares, or the case's.
    pub fn spring(&self) -> TangentialSpring {
        self.law.map(|l| l.tangential_spring).unwrap_or_default()
    }

    fn file_of(&self, dir: &Path, label: &str) -> PathBuf {
        dir.join(
            self.files
                .runs
                .get(label)
                .cloned()
                .unwrap_or_else(|| format!("{label}.csv")),
        )
    }
}

/// Judges a graded outcome with the case's checks, its references integrating the law the code
/// declared.
pub fn judge(case: &dyn Case, sub: &Submission, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let mut judged = case.clone_box();
    judged
        .declare_spring(sub.spring())
        .map_err(|m| format!("{SUBMISSION}: field `law.tangential_spring`: {m}"))?;
    judged.judge(outcome)
}

/// Reads a results folder for `case` (`case_file` names the case in errors): every run the case
/// asks for, each file's columns mapped and converted onto the case's series, what the code did
/// not write derived where the case can (and named), and the scalars it reported.
pub fn outcome(case: &dyn Case, case_file: &Path, dir: &Path) -> Result<(Submission, Outcome), GradeError> {
    let sub = Submission::load(dir)?;
    let sub_path = dir.join(SUBMISSION);
    case.clone_box()
        .declare_spring(sub.spring())
        .map_err(|m| error(&sub_path, format!("field `law.tangential_spring`: {m}")))?;
    let expected = case.expected_runs();
    let targets = case.series_columns();
    for name in sub.columns.keys() {
        if !targets.iter().any(|c| &c.name == name) {
            let allowed: Vec<&str> = targets.iter().map(|c| c.name.as_str()).collect();
            return Err(error(
                &sub_path,
                format!(
                    "field `columns.{name}`: not a column of this case's series (allowed: {})",
                    allowed.join(", ")
                ),
            ));
        }
    }
    let contact_labels = sub
        .files
        .contacts
        .iter()
        .flat_map(|c| c.runs.keys())
        .map(|l| ("files.contacts.runs", l));
    for (field, label) in sub
        .files
        .runs
        .keys()
        .map(|l| ("files.runs", l))
        .chain(contact_labels)
    {
        if !expected.iter().any(|(l, _)| l == label) {
            return Err(error(
                &sub_path,
                format!(
                    "field `{field}.{label}`: case {} has no such run (its runs: {})",
                    case_file.display(),
                    labels(&expected)
                ),
            ));
        }
    }
    refuse_strays(dir, &sub, &expected, case_file)?;
    let mut runs = Vec::new();
    for (label, params) in &expected {
        let path = sub.file_of(dir, label);
        if !path.is_file() {
            return Err(error(
                &path,
                format!("missing: case {} asks for run `{label}`", case_file.display()),
            ));
        }
        let table = read::read(&path, sub.files.format).map_err(|m| GradeError {
            file: path.clone(),
            message: m.trim_start_matches(&format!("{}: ", path.display())).to_string(),
        })?;
        let (mut series, mut derived) = map_table(&table, &targets, &sub, &path)?;
        finite(&series, &table, &path)?;
        // A run that stopped (a header without rows) has no samples to match, and its code may
        // have stopped before the dump began.
        let contacts = sub.files.contacts.as_ref().and_then(|c| c.runs.get(label));
        if let Some(file) = contacts.filter(|_| !series.rows.is_empty()) {
            derived.extend(derive_from_contacts(case, label, dir, file, &sub, &mut series)?);
        }
        let abscissa = &targets[0].name;
        derived.extend(case.complete(label, &mut series).map_err(|m| error(&path, m))?);
        // `complete` only appends columns: the rows are still the file's.
        increasing(&series, abscissa, &table, &path)?;
        let mut summary = case.summarize(label, &series);
        summary.insert(
            "source_file".into(),
            path.file_name().map(|f| f.to_string_lossy().into_owned()).into(),
        );
        if !derived.is_empty() {
            summary.insert("derived".into(), derived.into());
        }
        runs.push(Run {
            label: label.clone(),
            params: params.clone(),
            series,
            summary,
        });
    }
    let mut scalars: Vec<Scalar> = sub
        .scalars
        .iter()
        .map(|s| Scalar {
            quantity: s.quantity.clone(),
            unit: String::new(),
            params: Params::new(),
            value: s.value,
            uncertainty: s.uncertainty,
            detail: serde_json::json!({"source": "reported by the code in submission.toml"}),
        })
        .collect();
    for s in case.derived_scalars(&runs) {
        if !scalars.iter().any(|r| r.quantity == s.quantity) {
            scalars.push(s);
        }
    }
    let outcome = Outcome {
        parameters: case.parameters(),
        runs,
        scalars,
    };
    Ok((sub, outcome))
}

fn labels(expected: &[(String, Params)]) -> String {
    expected
        .iter()
        .map(|(l, _)| l.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A data file in the folder that no run of the case reads is a run the case does not ask for.
fn refuse_strays(
    dir: &Path,
    sub: &Submission,
    expected: &[(String, Params)],
    case_file: &Path,
) -> Result<(), GradeError> {
    let contact_files = sub.files.contacts.iter().flat_map(|c| c.runs.values());
    let wanted: Vec<PathBuf> = expected
        .iter()
        .map(|(l, _)| sub.file_of(dir, l))
        .chain(contact_files.map(|f| dir.join(f)))
        .collect();
    let entries = std::fs::read_dir(dir).map_err(|e| error(dir, e.to_string()))?;
    for entry in entries.flatten() {
        let path = entry.path();
        let data = path.extension().is_some_and(|x| {
            ["csv", "txt", "dat", "gz"]
                .iter()
                .any(|e| x.eq_ignore_ascii_case(e))
        });
        if data && path.is_file() && !wanted.iter().any(|w| w == &path) {
            return Err(error(
                &path,
                format!(
                    "not a run of case {} (its runs: {}); map it in [files.runs] or remove it",
                    case_file.display(),
                    labels(expected)
                ),
            ));
        }
    }
    Ok(())
}

/// The columns the case derives from run `label`'s contacts file, appended where the series lacks
/// them; returns what was derived. Snapshot k must be row k.
fn derive_from_contacts(
    case: &dyn Case,
    label: &str,
    dir: &Path,
    file: &str,
    sub: &Submission,
    series: &mut Series,
) -> Result<Vec<String>, GradeError> {
    let path = dir.join(file);
    if !path.is_file() {
        return Err(error(
            &path,
            format!("missing: [files.contacts.runs] names it for run `{label}`"),
        ));
    }
    let strip = |m: String| m.trim_start_matches(&format!("{}: ", path.display())).to_string();
    let snapshots = contacts::read(&path).map_err(|m| error(&path, strip(m)))?;
    if snapshots.len() != series.rows.len() {
        return Err(error(
            &path,
            format!(
                "{} snapshots, but the series of run `{label}` has {} rows: snapshot k must be row k (dump at the series' samples, the first included)",
                snapshots.len(),
                series.rows.len()
            ),
        ));
    }
    let map = sub.files.contacts.as_ref().expect("a contacts file has its map");
    let sets = contacts::contact_sets(&snapshots, map).map_err(|m| error(&path, m))?;
    let mut derived = Vec::new();
    for (column, values, why) in case.contact_columns(label, &sets).map_err(|m| error(&path, m))? {
        if series.index(&column.name).is_some() {
            continue;
        }
        derived.push(format!("{} ({why}, from {file})", column.name));
        series.columns.push(column);
        for (row, v) in series.rows.iter_mut().zip(values) {
            row.push(v);
        }
    }
    Ok(derived)
}

/// The case's columns found in `table`, converted to the series' units; returns the names it
/// derived (time from a step column).
fn map_table(
    table: &Table,
    targets: &[Column],
    sub: &Submission,
    path: &Path,
) -> Result<(Series, Vec<String>), GradeError> {
    let mut series = Series::new(Vec::new());
    let mut derived = Vec::new();
    let mut values: Vec<Vec<f64>> = Vec::new();
    let has: Vec<&str> = table.names.iter().map(String::as_str).collect();
    for target in targets {
        let map = sub.columns.get(&target.name);
        let source = map
            .and_then(|m| m.source.clone())
            .unwrap_or_else(|| target.name.clone());
        let Some(index) = table.index(&source) else {
            if map.is_some() {
                return Err(error(
                    path,
                    format!(
                        "no column `{source}` (mapped to `{}`; the file has: {})",
                        target.name,
                        has.join(", ")
                    ),
                ));
            }
            if target.name == "time" {
                if let (Some(step), Some(dt)) = (table.index("TimeStep"), sub.files.timestep_s) {
                    series.columns.push(target.clone());
                    values.push(table.rows.iter().map(|r| r[step] * dt).collect());
                    derived.push("time (TimeStep × files.timestep_s)".to_string());
                }
            }
            continue;
        };
        let unit = match (map.and_then(|m| m.unit.clone()), &table.units[index]) {
            (Some(u), Some(h)) if units::factor(&u, h).ok() != Some(1.0) => {
                return Err(error(
                    path,
                    format!("column `{source}`: its header says `{h}`, [columns.{}] says `{u}`: which is it?", target.name),
                ))
            }
            (Some(u), _) => u,
            (None, Some(u)) => u.clone(),
            (None, None) => {
                return Err(error(
                    path,
                    format!(
                        "column `{source}` has no unit: declare it as [columns.{}] unit = \"...\" in {SUBMISSION} (the series needs {})",
                        target.name, target.unit
                    ),
                ))
            }
        };
        let factor = units::factor(&unit, &target.unit).map_err(|m| {
            let what = if source == target.name {
                format!("column `{source}`")
            } else {
                format!("column `{source}` (mapped to `{}`)", target.name)
            };
            error(path, format!("{what}: {m}"))
        })?;
        let (scale, sign) = map.map_or((1.0, 1.0), |m| (m.scale, m.sign));
        let k = scale * sign * factor;
        series.columns.push(target.clone());
        // Exactly the file's numbers when nothing converts them.
        values.push(
            table
                .rows
                .iter()
                .map(|r| if k == 1.0 { r[index] } else { r[index] * k })
                .collect(),
        );
    }
    series.rows = (0..table.rows.len())
        .map(|i| values.iter().map(|c| c[i]).collect())
        .collect();
    Ok((series, derived))
}

/// Every value read must be finite.
fn finite(series: &Series, table: &Table, path: &Path) -> Result<(), GradeError> {
    for (r, row) in series.rows.iter().enumerate() {
        if let Some(c) = row.iter().position(|v| !v.is_finite()) {
            return Err(error(
                path,
                format!(
                    "line {}: `{}` is not a finite number",
                    table.lines[r], series.columns[c].name
                ),
            ));
        }
    }
    Ok(())
}

/// The series' abscissa (time, or axial strain) must increase from row to row.
fn increasing(series: &Series, abscissa: &str, table: &Table, path: &Path) -> Result<(), GradeError> {
    let Some(x) = series.column(abscissa) else {
        return Ok(());
    };
    for r in 1..x.len() {
        if x[r] <= x[r - 1] {
            return Err(error(
                path,
                format!(
                    "line {}: `{abscissa}` does not increase ({:e} after {:e} on line {})",
                    table.lines[r],
                    x[r],
                    x[r - 1],
                    table.lines[r - 1]
                ),
            ));
        }
    }
    Ok(())
}

/// The columns of `needed` that `series` lacks, as an error that says what the kind needs.
pub fn require(series: &Series, needed: &[&str], needs: &str) -> Result<(), String> {
    let missing: Vec<&str> = needed
        .iter()
        .copied()
        .filter(|n| series.index(n).is_none())
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!("no {} column ({needs})", missing.join(", ")))
    }
}

/// Integrates `rate` over `time` by the trapezoid rule, from zero.
pub fn trapezoid(time: &[f64], rate: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(time.len());
    let mut acc = 0.0;
    for i in 0..time.len() {
        if i > 0 {
            acc += 0.5 * (rate[i] + rate[i - 1]) * (time[i] - time[i - 1]);
        }
        out.push(acc);
    }
    out
}

/// Our own engine, as a submission names it.
pub fn own_code(settings: BTreeMap<String, toml::Value>) -> CodeInfo {
    CodeInfo {
        name: "demverify".into(),
        version: format!("{} ({})", env!("CARGO_PKG_VERSION"), env!("DEMVERIFY_COMMIT")),
        settings,
        law: None,
    }
}

/// The `submission.toml` written beside a report's series (ours, or another code's after
/// mapping): the series are then in our layout, so grading `data/<case>/` gives the verdicts
/// again.
pub fn submission_text(code: &CodeInfo, scalars: &[Scalar]) -> String {
    #[derive(Serialize)]
    struct Written<'a> {
        code: &'a CodeInfo,
        #[serde(skip_serializing_if = "Option::is_none")]
        law: Option<LawInfo>,
        scalars: Vec<WrittenScalar<'a>>,
    }
    #[derive(Serialize)]
    struct WrittenScalar<'a> {
        quantity: &'a str,
        value: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        uncertainty: Option<f64>,
    }
    let written = Written {
        code,
        law: code.law,
        scalars: scalars
            .iter()
            .map(|s| WrittenScalar {
                quantity: &s.quantity,
                value: s.value,
                uncertainty: s.uncertainty,
            })
            .collect(),
    };
    toml::to_string(&written).unwrap_or_default()
}

/// Ours, with no settings (tests).
pub fn own_submission(scalars: &[Scalar], settings: BTreeMap<String, toml::Value>) -> String {
    submission_text(&own_code(settings), scalars)
}
