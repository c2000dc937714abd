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
            let present = section.and_then(|s| s.get(*field)).is_some_and(|v| match v {
                toml::Value::String(s) => !s.trim().is_empty(),
                _ => true,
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
    let kinds: Vec<String> = results["cases"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter_map(|c| c["kind"].as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let missing = missing_metadata(&meta_table, &kinds);
    if !missing.is_empty() {
        return Err(at(meta, format!("missing metadata: {}", missing.join(", "))));
    }
    let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    let mut found = Vec::new();
    files_below(report, report, &mut found).map_err(|e| at(report, e.to_string()))?;
    for (name, path) in found {
        // The output folder's own bookkeeping is not part of the report.
        if name.starts_with('.') || name == MANIFEST {
            continue;
        }
        files.insert(name, std::fs::read(&path).map_err(|e| at(&path, e.to_string()))?);
    }
    for case in results["cases"].as_array().into_iter().flatten() {
        let file = PathBuf::from(case["file"].as_str().unwrap_or_default());
        let bytes =
            std::fs::read(&file).map_err(|e| at(&file, format!("the case file of `{}`: {e}", case["id"])))?;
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
    let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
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
        let mut bytes = Vec::new();
        if let Err(e) = entry.read_to_end(&mut bytes) {
            problems.push(format!("{name}: cannot be read: {e}"));
            continue;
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
    let kinds: Vec<String> = results["cases"]
        .as_array()
        .map(|c| {
            c.iter()
                .filter_map(|c| c["kind"].as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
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
        let outcome = match crate::grade::outcome(spec.as_ref(), Path::new(&case_name), &data) {
            Ok((_, o)) => o,
            Err(e) => {
                let shown = e.to_string().replace(&format!("{}/", dir.path().display()), "");
                problems.push(shown);
                continue;
            }
        };
        let checks = match spec.judge(&outcome) {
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
