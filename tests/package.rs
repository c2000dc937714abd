//! The round-robin package: built reproducibly, verified, and refused when any byte of it changes,
//! when a verdict is edited (even with a consistent manifest), or when metadata is missing.

mod common;

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use demverify::cases::Registry;
use demverify::package;

const META: &str = r#"
[participant]
name = "A. Tester"
affiliation = "A university"
email = "tester@example.org"

[code]
name = "demverify"
version = "0.1.0"
source_modified = false
parallel = "1 thread"

[contact]
model = "linear springs"
values = "kn, ks and the damping ratio of the case file"

[damping]
kind = "viscous, a fraction of critical"
value = "as in the case file"
restitution_mapping = "none: linear damping ratio"

[integration]
integrator = "velocity Verlet"
timestep_s = 1e-5
timestep_over_critical = "as reported"
criterion = "2/omega_n of the normal spring"

[incline]
gravity_or_wall = "tilted gravity, flat wall"
initial_overlap = "touching"

[hardware]
cpu = "x86-64"
wall_time_s = 1
peak_memory_mb = 20
"#;

fn report(dir: &Path) -> PathBuf {
    common::disk_report(dir)
}

fn unzip(bytes: &[u8]) -> BTreeMap<String, Vec<u8>> {
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    let mut files = BTreeMap::new();
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).unwrap();
        let mut data = Vec::new();
        entry.read_to_end(&mut data).unwrap();
        files.insert(entry.name().unwrap().into_owned(), data);
    }
    files
}

fn rezip(files: &BTreeMap<String, Vec<u8>>, path: &Path) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for (name, bytes) in files {
        zip.start_file(name.as_str(), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

/// Recomputes the manifest's checksums and id over `files`, as a forger would.
fn reseal(files: &mut BTreeMap<String, Vec<u8>>) {
    let mut manifest: package::Manifest = serde_json::from_slice(&files[package::MANIFEST]).unwrap();
    for entry in manifest.files.iter_mut() {
        entry.sha256 = sha(&files[&entry.path]);
        entry.size = files[&entry.path].len() as u64;
    }
    let listing: String = manifest
        .files
        .iter()
        .map(|e| format!("{} {}\n", e.path, e.sha256))
        .collect();
    manifest.package_id = sha(listing.as_bytes());
    files.insert(
        package::MANIFEST.into(),
        serde_json::to_vec_pretty(&manifest).unwrap(),
    );
}

fn sha(bytes: &[u8]) -> String {
    use sha2::Digest;
    format!("{:x}", sha2::Sha256::digest(bytes))
}

#[test]
fn a_package_verifies_and_any_changed_byte_is_refused_by_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = report(dir.path());
    let meta = dir.path().join("meta.toml");
    std::fs::write(&meta, META).unwrap();
    let bytes = package::build(&out, &meta, None).unwrap();
    assert_eq!(
        bytes,
        package::build(&out, &meta, None).unwrap(),
        "byte-reproducible"
    );
    let zip_path = dir.path().join("p.zip");
    std::fs::write(&zip_path, &bytes).unwrap();
    let registry = Registry::builtin();
    assert_eq!(package::verify(&registry, &zip_path), Vec::<String>::new());

    let files = unzip(&bytes);
    for must in [
        "results.json",
        "junit.xml",
        "index.html",
        "metadata.toml",
        "cases/incline-disk-kebray1995.toml",
    ] {
        assert!(files.contains_key(must), "{must} in {:?}", files.keys());
    }
    assert!(files
        .keys()
        .any(|k| k.starts_with("data/") && k.ends_with("submission.toml")));
    for name in files.keys() {
        let mut changed = files.clone();
        let data = changed.get_mut(name).unwrap();
        let at = data.len() / 2;
        data[at] = if data[at] == b'0' { b'1' } else { b'0' };
        let path = dir.path().join("changed.zip");
        rezip(&changed, &path);
        let problems = package::verify(&registry, &path);
        assert!(!problems.is_empty(), "{name}: a changed byte was not caught");
        if name != package::MANIFEST {
            assert!(
                problems.iter().any(|p| p.starts_with(&format!("{name}:"))),
                "{name}: {problems:?}"
            );
        }
    }
}

#[test]
fn an_edited_verdict_is_caught_even_with_a_consistent_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let out = report(dir.path());
    let meta = dir.path().join("meta.toml");
    std::fs::write(&meta, META).unwrap();
    let mut files = unzip(&package::build(&out, &meta, None).unwrap());
    // A looser tolerance written into the results, the manifest's checksums recomputed to match.
    let mut results: serde_json::Value = serde_json::from_slice(&files["results.json"]).unwrap();
    results["cases"][0]["checks"][0]["tolerance"] = serde_json::json!(0.5);
    files.insert(
        "results.json".into(),
        serde_json::to_vec_pretty(&results).unwrap(),
    );
    reseal(&mut files);
    let path = dir.path().join("edited.zip");
    rezip(&files, &path);
    let problems = package::verify(&Registry::builtin(), &path);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(
        problems[0].contains("results.json") && problems[0].contains("check 1 (rotation_at_end)"),
        "{problems:?}"
    );
}

#[test]
fn missing_metadata_and_escaping_entries_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = report(dir.path());
    let meta = dir.path().join("meta.toml");
    std::fs::write(
        &meta,
        META.replace("email = \"tester@example.org\"\n", "")
            .replace("[incline]", "[other]"),
    )
    .unwrap();
    let e = package::build(&out, &meta, None).unwrap_err();
    assert!(
        e.contains("participant.email") && e.contains("incline.gravity_or_wall"),
        "{e}"
    );
    assert!(!e.contains("fcc."), "no FCC case, no FCC fields: {e}");

    std::fs::write(&meta, META).unwrap();
    let mut files = unzip(&package::build(&out, &meta, None).unwrap());
    files.insert("../outside.txt".into(), b"x".to_vec());
    let path = dir.path().join("escape.zip");
    rezip(&files, &path);
    let problems = package::verify(&Registry::builtin(), &path);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("../outside.txt") && p.contains("escapes")),
        "{problems:?}"
    );
}

#[test]
fn only_the_reports_own_files_are_packed_and_doubled_or_foreign_cases_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = report(dir.path());
    let meta = dir.path().join("meta.toml");
    std::fs::write(&meta, META).unwrap();
    std::fs::write(out.join("notes.txt"), "private").unwrap();
    let files = unzip(&package::build(&out, &meta, None).unwrap());
    assert!(
        !files.contains_key("notes.txt"),
        "a file the report did not write was packed"
    );

    // A doubled entry: the tampered copy first.
    let mut bytes_of = files.clone();
    let csv = files.keys().find(|k| k.ends_with(".csv")).unwrap().clone();
    let path = dir.path().join("doubled.zip");
    {
        // The writer refuses a doubled name: the copy goes in under a name of the same length,
        // renamed in the finished bytes (names are not checksummed).
        let stand_in = csv.replace(".csv", ".csx");
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let options = zip::write::SimpleFileOptions::default();
        zip.start_file(stand_in.as_str(), options).unwrap();
        zip.write_all(b"time [s]\n").unwrap();
        for (name, bytes) in &bytes_of {
            zip.start_file(name.as_str(), options).unwrap();
            zip.write_all(bytes).unwrap();
        }
        let mut raw = zip.finish().unwrap().into_inner();
        let (from, to) = (stand_in.as_bytes(), csv.as_bytes());
        let mut i = 0;
        while i + from.len() <= raw.len() {
            if &raw[i..i + from.len()] == from {
                raw[i..i + from.len()].copy_from_slice(to);
            }
            i += 1;
        }
        std::fs::write(&path, raw).unwrap();
    }
    let problems = package::verify(&Registry::builtin(), &path);
    assert!(
        problems.iter().any(|p| p.contains("stored twice")),
        "{problems:?}"
    );

    // The shipped id over other text (a looser tolerance), everything else consistent.
    let case = "cases/incline-disk-kebray1995.toml";
    let looser = String::from_utf8(bytes_of[case].clone()).unwrap() + "\n# edited\n";
    bytes_of.insert(case.into(), looser.into_bytes());
    let mut results: serde_json::Value = serde_json::from_slice(&bytes_of["results.json"]).unwrap();
    results["cases"][0]["sha256"] = serde_json::json!(sha(&bytes_of[case]));
    bytes_of.insert(
        "results.json".into(),
        serde_json::to_vec_pretty(&results).unwrap(),
    );
    reseal(&mut bytes_of);
    let path = dir.path().join("foreign.zip");
    rezip(&bytes_of, &path);
    let problems = package::verify(&Registry::builtin(), &path);
    assert!(
        problems.iter().any(|p| p.contains(case) && p.contains("shipped")),
        "{problems:?}"
    );
}
