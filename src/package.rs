//! The round-robin package: one zip of a report folder, its case files, the participant's
//! metadata and a manifest of every file's size and SHA-256; and its verification, which re-checks
//! the checksums and the metadata and re-judges the packaged series from the packaged case files.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::cases::Registry;

pub const SCHEMA: &str = "demverify.package/1";
pub const MANIFEST: &str = "manifest.json";
/// Where the metadata sits in the package.
pub const METADATA: &str = "metadata.toml";

/// The metadata a round robin asks of every participant, by table: (table, fields), and the kinds
/// of case that make a table required (none: always).
/// At most this many bytes in one entry, and in all, when a package is read back.
const MAX_ENTRY: u64 = 1 << 30;
const MAX_TOTAL: u64 = 4 << 30;

const REQUIRED: [(&str, &[&str], Option<&str>); 8] = [
    ("participant", &["name", "affiliation", "email"], None),
    ("code", &["name", "version", "source_modified", "parallel"], None),
    ("contact", &["model", "values"], None),
    ("damping", &["kind", "value", "restitution_mapping"], None),
    (
        "integration",
        &["integrator", "timestep_s", "timestep_over_critical", "criterion"],
        None,
    ),
    (
        "incline",
        &["gravity_or_wall", "initial_overlap"],
        Some("incline"),
    ),
    (
        "fcc",
        &[
            "boundary",
            "particles",
            "rotations_fixed",
            "stress_measure",
            "servo",
            "strain_rate",
        ],
        Some("fcc-triaxial"),
    ),
    ("hardware", &["cpu", "wall_time_s", "peak_memory_mb"], None),
];

/// Each missing metadata field, named `table.field`; `kinds` are the kinds of the packaged cases.
pub fn missing_metadata(meta: &toml::Table, kinds: &[String]) -> Vec<String> {
    let mut missing = Vec::new();
    for (table, fields, kind) in REQUIRED {
        if kind.is_some_and(|k| !kinds.iter().any(|c| c == k)) {
            continue;
        }
        let section = meta.get(table).and_then(toml::Value::as_table);
        for field in fields {
            // A statement: text, a number ≥ 0, a flag or a date; not an empty or a nested value.
            let present = section.and_then(|s| s.get(*field)).is_some_and(|v| match v {
                toml::Value::String(s) => !s.trim().is_empty() && !s.chars().any(char::is_control),
                toml::Value::Integer(i) => *i >= 0,
                toml::Value::Float(f) => f.is_finite() && *f >= 0.0,
                toml::Value::Boolean(_) | toml::Value::Datetime(_) => true,
                toml::Value::Array(_) | toml::Value::Table(_) => false,
            });
            if !present {
                missing.push(format!("{table}.{field}"));
            }
        }
    }
    missing
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Entry {
    pub path: String,
    pub size: u64,
    pub sha256: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub schema: String,
    /// SHA-256 of the sorted list of `path sha256` lines: the same files give the same id.
    pub package_id: String,
    pub tool: Value,
    pub results_schema: String,
    pub files: Vec<Entry>,
    pub metadata: Value,
}

/// The kinds of the cases a results.json holds.
fn case_kinds(results: &Value) -> Vec<String> {
    results["cases"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter_map(|c| c["kind"].as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

fn sha256(bytes: &[u8]) -> String {
    format!("{:x}", Sha256::digest(bytes))
}

/// A path inside the archive: relative, forward slashes, no `..`, nothing absolute.
fn safe(path: &str) -> bool {
    !path.is_empty()
        && !path.starts_with('/')
        && !path.contains('\\')
        && Path::new(path)
            .components()
            .all(|c| matches!(c, Component::Normal(_)))
}

fn files_below(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            files_below(root, &path, out)?;
        } else if path.is_file() {
            let rel = path.strip_prefix(root).unwrap_or(&path);
            let name = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            out.push((name, path));
        }
    }
    Ok(())
}

/// Builds the package of `report` (a folder `run` or `grade` wrote) with the metadata file
/// `meta`; `inputs` adds a folder of the code's own inputs and outputs under `submitted/`.
/// Byte-reproducible: sorted entries, fixed dates and permissions.
pub fn build(report: &Path, meta: &Path, inputs: Option<&Path>) -> Result<Vec<u8>, String> {
    let at = |p: &Path, e: String| format!("{}: {e}", p.display());
    let results_path = report.join("results.json");
    let results_bytes = std::fs::read(&results_path).map_err(|e| at(&results_path, e.to_string()))?;
    let results: Value =
        serde_json::from_slice(&results_bytes).map_err(|e| at(&results_path, e.to_string()))?;
    let results_schema = results["schema"].as_str().unwrap_or_default().to_string();
    if results_schema != crate::results::SCHEMA {
        return Err(at(
            &results_path,
            format!("schema `{results_schema}`, not `{}`", crate::results::SCHEMA),
        ));
    }
    let meta_text = std::fs::read_to_string(meta).map_err(|e| at(meta, e.to_string()))?;
    let meta_table: toml::Table = toml::from_str(&meta_text).map_err(|e| at(meta, e.to_string()))?;
    let kinds = case_kinds(&results);
    let missing = missing_metadata(&meta_table, &kinds);
    if !missing.is_empty() {
        return Err(at(meta, format!("missing metadata: {}", missing.join(", "))));
    }
    let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    // Exactly the files the report's own manifest lists: nothing a user put beside them, and no
    // symbolic link.
    let listed = report.join(crate::output::MANIFEST);
    let listing = std::fs::read_to_string(&listed).map_err(|e| {
        at(
            &listed,
            format!("{e}: not a report folder written by this demverify"),
        )
    })?;
    let mut lines = listing.lines();
    if lines.next() != Some(crate::output::MANIFEST_HEADER) {
        return Err(at(&listed, "not a demverify report manifest".into()));
    }
    for name in lines.filter(|l| !l.is_empty()) {
        let path = report.join(name);
        let meta = std::fs::symlink_metadata(&path).map_err(|e| at(&path, e.to_string()))?;
        if !meta.file_type().is_file() {
            return Err(at(&path, "not a regular file (a link?): refused".into()));
        }
        files.insert(
            name.to_string(),
            std::fs::read(&path).map_err(|e| at(&path, e.to_string()))?,
        );
    }
    for case in results["cases"].as_array().into_iter().flatten() {
        let file = PathBuf::from(case["file"].as_str().unwrap_or_default());
        let id = case["id"].as_str().unwrap_or_default();
        let bytes = std::fs::read(&file).map_err(|e| {
            at(
                &file,
                format!("the case file of `{id}`: {e} (paths in results.json are as given to run or grade: package from the folder they ran in)"),
            )
        })?;
        if sha256(&bytes) != case["sha256"].as_str().unwrap_or_default() {
            return Err(at(
                &file,
                "changed since the report was written (its SHA-256 differs from results.json)".into(),
            ));
        }
        files.insert(
            format!("cases/{}.toml", case["id"].as_str().unwrap_or_default()),
            bytes,
        );
    }
    if let Some(dir) = inputs {
        let mut found = Vec::new();
        files_below(dir, dir, &mut found).map_err(|e| at(dir, e.to_string()))?;
        for (name, path) in found {
            files.insert(
                format!("submitted/{name}"),
                std::fs::read(&path).map_err(|e| at(&path, e.to_string()))?,
            );
        }
    }
    files.insert(METADATA.into(), meta_text.into_bytes());
    for name in files.keys() {
        if !safe(name) {
            return Err(format!("`{name}` cannot be packaged: not a plain relative path"));
        }
    }
    let entries: Vec<Entry> = files
        .iter()
        .map(|(path, bytes)| Entry {
            path: path.clone(),
            size: bytes.len() as u64,
            sha256: sha256(bytes),
        })
        .collect();
    let listing: String = entries
        .iter()
        .map(|e| format!("{} {}\n", e.path, e.sha256))
        .collect();
    let manifest = Manifest {
        schema: SCHEMA.into(),
        package_id: sha256(listing.as_bytes()),
        tool: results["tool"].clone(),
        results_schema,
        files: entries,
        metadata: serde_json::to_value(&meta_table).map_err(|e| e.to_string())?,
    };
    let manifest = serde_json::to_vec_pretty(&manifest).map_err(|e| e.to_string())?;
    files.insert(MANIFEST.into(), manifest);

    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .compression_level(Some(6))
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    for (name, bytes) in &files {
        zip.start_file(name.as_str(), options)
            .map_err(|e| e.to_string())?;
        zip.write_all(bytes).map_err(|e| e.to_string())?;
    }
    Ok(zip.finish().map_err(|e| e.to_string())?.into_inner())
}

/// The number of records the end of a zip's central directory states (None if not found).
fn central_directory_records(path: &Path) -> Option<usize> {
    use std::io::{Seek, SeekFrom};
    let mut file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    // The end record is 22 bytes plus a comment of at most 65,535.
    let tail = len.min(22 + 65_535);
    file.seek(SeekFrom::Start(len - tail)).ok()?;
    let mut bytes = Vec::new();
    file.read_to_end(&mut bytes).ok()?;
    let at = (0..bytes.len().saturating_sub(21))
        .rev()
        .find(|&i| bytes[i..i + 4] == [0x50, 0x4b, 0x05, 0x06])?;
    let records = u16::from_le_bytes([bytes[at + 10], bytes[at + 11]]);
    // 0xFFFF: the count is in the zip64 record; the reader's count is then taken as it is.
    (records != u16::MAX).then_some(records as usize)
}

/// What `verify` found: every problem, each naming its file.
pub fn verify(registry: &Registry, package: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    let file = match std::fs::File::open(package) {
        Ok(f) => f,
        Err(e) => return vec![format!("{}: {e}", package.display())],
    };
    let mut archive = match zip::ZipArchive::new(file) {
        Ok(a) => a,
        Err(e) => return vec![format!("{}: not a zip archive: {e}", package.display())],
    };
    // The reader indexes entries by name, so a doubled name hides one copy: count the central
    // directory's records against the entries the reader keeps.
    if let Some(records) = central_directory_records(package) {
        if records != archive.len() {
            problems.push(format!(
                "the archive's directory has {records} records for {} names: an entry is stored twice (readers disagree on which copy counts): refused",
                archive.len()
            ));
            return problems;
        }
    }
    let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    let mut total = 0u64;
    for i in 0..archive.len() {
        let mut entry = match archive.by_index(i) {
            Ok(e) => e,
            Err(e) => {
                problems.push(format!("entry {i}: {e}"));
                continue;
            }
        };
        let name = entry.name().map(|n| n.into_owned()).unwrap_or_default();
        if !safe(&name) || entry.enclosed_name().is_none() {
            problems.push(format!(
                "`{name}`: escapes the archive (absolute or `..`): refused"
            ));
            continue;
        }
        if files.contains_key(&name) {
            problems.push(format!(
                "{name}: stored twice in the archive (readers disagree on which copy counts): refused"
            ));
            continue;
        }
        let mut bytes = Vec::new();
        let read = (&mut entry).take(MAX_ENTRY + 1).read_to_end(&mut bytes);
        if let Err(e) = read {
            problems.push(format!("{name}: cannot be read: {e}"));
            continue;
        }
        total += bytes.len() as u64;
        if bytes.len() as u64 > MAX_ENTRY || total > MAX_TOTAL {
            problems.push(format!(
                "{name}: larger than a package holds (1 GiB an entry, 4 GiB in all): refused"
            ));
            return problems;
        }
        files.insert(name, bytes);
    }
    let Some(manifest_bytes) = files.get(MANIFEST) else {
        problems.push(format!("{MANIFEST}: missing"));
        return problems;
    };
    let manifest: Manifest = match serde_json::from_slice(manifest_bytes) {
        Ok(m) => m,
        Err(e) => {
            problems.push(format!("{MANIFEST}: {e}"));
            return problems;
        }
    };
    if manifest.schema != SCHEMA {
        problems.push(format!(
            "{MANIFEST}: schema `{}`, not `{SCHEMA}`",
            manifest.schema
        ));
    }
    for entry in &manifest.files {
        match files.get(&entry.path) {
            None => problems.push(format!(
                "{}: listed in the manifest, missing from the archive",
                entry.path
            )),
            Some(bytes) => {
                if bytes.len() as u64 != entry.size || sha256(bytes) != entry.sha256 {
                    problems.push(format!(
                        "{}: changed (SHA-256 {} against the manifest's {})",
                        entry.path,
                        sha256(bytes),
                        entry.sha256
                    ));
                }
            }
        }
    }
    for name in files.keys() {
        if name != MANIFEST && !manifest.files.iter().any(|e| &e.path == name) {
            problems.push(format!("{name}: in the archive but not in the manifest"));
        }
    }
    let listing: String = manifest
        .files
        .iter()
        .map(|e| format!("{} {}\n", e.path, e.sha256))
        .collect();
    if sha256(listing.as_bytes()) != manifest.package_id {
        problems.push(format!("{MANIFEST}: package_id does not match its file list"));
    }
    let results: Value = match files.get("results.json").map(|b| serde_json::from_slice(b)) {
        Some(Ok(v)) => v,
        Some(Err(e)) => {
            problems.push(format!("results.json: {e}"));
            return problems;
        }
        None => {
            problems.push("results.json: missing".into());
            return problems;
        }
    };
    if results["schema"] != json!(crate::results::SCHEMA) {
        problems.push(format!(
            "results.json: schema {}, not `{}`",
            results["schema"],
            crate::results::SCHEMA
        ));
    }
    let kinds = case_kinds(&results);
    match files
        .get(METADATA)
        .map(|b| toml::from_str::<toml::Table>(&String::from_utf8_lossy(b)))
    {
        Some(Ok(meta)) => {
            let missing = missing_metadata(&meta, &kinds);
            if !missing.is_empty() {
                problems.push(format!("{METADATA}: missing metadata: {}", missing.join(", ")));
            }
        }
        Some(Err(e)) => problems.push(format!("{METADATA}: {e}")),
        None => problems.push(format!("{METADATA}: missing")),
    }
    problems.extend(rejudge(registry, &files, &results));
    problems
}

/// Re-judges every case's packaged series from its packaged case file and compares the checks
/// with those recorded in results.json.
fn rejudge(registry: &Registry, files: &BTreeMap<String, Vec<u8>>, results: &Value) -> Vec<String> {
    let mut problems = Vec::new();
    let Ok(dir) = tempfile::tempdir() else {
        return vec!["cannot create a temporary folder to re-judge in".into()];
    };
    for (name, bytes) in files {
        let path = dir.path().join(name);
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|_| std::fs::write(&path, bytes));
        if let Err(e) = written {
            return vec![format!("{name}: cannot be unpacked to re-judge: {e}")];
        }
    }
    for case in results["cases"].as_array().into_iter().flatten() {
        let id = case["id"].as_str().unwrap_or_default();
        let case_name = format!("cases/{id}.toml");
        let Some(case_bytes) = files.get(&case_name) else {
            problems.push(format!("{case_name}: missing (case `{id}`)"));
            continue;
        };
        if sha256(case_bytes) != case["sha256"].as_str().unwrap_or_default() {
            problems.push(format!(
                "{case_name}: its SHA-256 differs from the one results.json records"
            ));
        }
        if let Some((_, shipped)) = crate::cases::SHIPPED.iter().find(|(i, _)| *i == id) {
            if shipped.as_bytes() != case_bytes.as_slice() {
                problems.push(format!(
                    "{case_name}: carries the id of a shipped case but not its text (changed parameters or tolerances?); a case of one's own needs an id of its own"
                ));
            }
        }
        if case["status"] == json!("error") {
            continue;
        }
        let spec = match registry.parse(Path::new(&case_name), &String::from_utf8_lossy(case_bytes)) {
            Ok(s) => s,
            Err(e) => {
                problems.push(e.to_string());
                continue;
            }
        };
        let data = dir.path().join("data").join(id);
        let (submission, outcome) = match crate::grade::outcome(spec.as_ref(), Path::new(&case_name), &data) {
            Ok(x) => x,
            Err(e) => {
                let shown = e.to_string().replace(&format!("{}/", dir.path().display()), "");
                problems.push(shown);
                continue;
            }
        };
        let checks = match crate::grade::judge(spec.as_ref(), &submission, &outcome) {
            Ok(c) => c,
            Err(e) => {
                problems.push(format!("data/{id}: {e}"));
                continue;
            }
        };
        let rejudged = serde_json::to_value(&checks).unwrap_or(Value::Null);
        let recorded = &case["checks"];
        if &rejudged != recorded {
            let n = recorded.as_array().map_or(0, Vec::len);
            let first = (0..n.max(checks.len())).find(|&i| rejudged.get(i) != recorded.get(i));
            let what = first
                .map(|i| {
                    let q = recorded[i]["quantity"]
                        .as_str()
                        .or(rejudged[i]["quantity"].as_str())
                        .unwrap_or("?");
                    format!("check {} ({q}) differs", i + 1)
                })
                .unwrap_or_default();
            problems.push(format!(
                "results.json: case `{id}`: the checks recorded are not those its series and case file give ({what})"
            ));
        }
        let pass = checks.iter().all(|c| c.passed);
        if (case["status"] == json!("pass")) != pass {
            problems.push(format!(
                "results.json: case `{id}`: status {} but the checks say otherwise",
                case["status"]
            ));
        }
    }
    problems
}
