//! Every stated reason of a tolerance gives the value applied: in results.json, check by check, and
//! in the report, where each tolerance of a case's checks table is found in its quantity's reason.
//! A case file that sets a tolerance must say why, and the report shows it.

use std::path::PathBuf;

use demverify::report::format::sci;
use demverify::report::mentions;
use serde_json::Value;

mod common;

/// The reasons a case section lists: (quantities, text), tags stripped.
fn reasons(section: &str) -> Vec<(Vec<String>, String)> {
    let mut out = Vec::new();
    for item in section.split("<li><code>").skip(1) {
        let Some((quantities, rest)) = item.split_once("</code>: ") else {
            continue;
        };
        let text = rest.split("</li>").next().unwrap_or_default();
        let mut plain = String::new();
        let mut in_tag = false;
        for c in text.chars() {
            match c {
                '<' => in_tag = true,
                '>' => in_tag = false,
                c if !in_tag => plain.push(c),
                _ => {}
            }
        }
        out.push((quantities.split(", ").map(str::to_string).collect(), plain));
    }
    out
}

#[test]
fn every_applied_tolerance_is_in_its_stated_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let cases = [
        "cases/incline-disk-kebray1995.toml",
        "cases/fcc-walls-otsubo2016.toml",
        "cases/fcc-triaxial-knight2014.toml",
    ];
    let code = demverify::app::run(
        &demverify::cases::Registry::builtin(),
        &cases.iter().map(PathBuf::from).collect::<Vec<_>>(),
        &out,
        false,
        false,
        "test".into(),
    );
    assert_eq!(code, 0);
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let mut checked = 0;
    let mut composed = 0;
    for case in results["cases"].as_array().unwrap() {
        let id = case["id"].as_str().unwrap();
        let start = html
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("no section {id}"));
        let section = &html[start..];
        let section = &section[..section[1..]
            .find("<section class=\"case\"")
            .map_or(section.len(), |e| e + 1)];
        let listed = reasons(section);
        for check in case["checks"].as_array().unwrap() {
            let quantity = check["quantity"].as_str().unwrap();
            let value = sci(check["tolerance"].as_f64().unwrap());
            let basis = check["basis"].as_str().unwrap();
            assert!(
                mentions(basis, &value),
                "{id} {quantity}: the basis in results.json does not state the applied {value}: {basis}"
            );
            composed += basis.contains(" Here: ") as usize;
            assert!(
                listed
                    .iter()
                    .any(|(qs, text)| qs.iter().any(|q| q == quantity) && mentions(text, &value)),
                "{id} {quantity}: the report's reasons do not state the applied {value}"
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked}");
    // Knight's rigid peak adds the departure the exact reference measures, run by run.
    assert!(composed > 5, "{composed}");
    // The disk's case file sets four tolerances, each with its reason, which the report shows.
    assert!(html.contains("The case file sets 5e-3 (the default is 1e-3): ks = 1e9 N"));
    assert!(html.contains("The case file sets 3e-3 (the default is 2e-3): At 100 kPa"));
}

#[test]
fn mentions_a_number_only_where_it_is_stated_whole() {
    assert!(mentions("1e-3 separates the two.", "1e-3"));
    assert!(mentions("within 5e-1.", "5e-1"));
    assert!(!mentions("within 1e-30", "1e-3"));
    assert!(!mentions("about 2.5e-1", "5e-1"));
    assert!(!mentions("12e-3", "2e-3"));
}

fn load(text: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("case.toml");
    std::fs::write(&file, text).unwrap();
    demverify::cases::load(&file)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

#[test]
fn a_tolerance_the_case_sets_needs_its_reason() {
    let with = |entry: &str| {
        common::SMALL.replace(
            "rotation_at_end = { value = 5e-3, reason = \"soft shear spring\" }",
            entry,
        )
    };
    load(common::SMALL).unwrap();
    let bare = load(&with("rotation_at_end = 5e-3")).unwrap_err();
    assert!(
        bare.contains("tolerances.rotation_at_end")
            && bare.contains("needs its reason")
            && bare.contains("reason = "),
        "{bare}"
    );
    let empty = load(&with("rotation_at_end = { value = 5e-3, reason = \" \" }")).unwrap_err();
    assert!(
        empty.contains("tolerances.rotation_at_end.reason") && empty.contains("empty"),
        "{empty}"
    );
    let unknown = load(&with("rotation = { value = 5e-3, reason = \"r\" }")).unwrap_err();
    assert!(
        unknown.contains("tolerances.rotation")
            && unknown.contains("rotation_at_end, angular_velocity_at_end"),
        "{unknown}"
    );
    let no_value = load(&with("rotation_at_end = { reason = \"r\" }")).unwrap_err();
    assert!(
        no_value.contains("tolerances.rotation_at_end") && no_value.contains("value"),
        "{no_value}"
    );
    let wide = load(&with("rotation_at_end = { value = 0.5, reason = \"r\" }")).unwrap_err();
    assert!(
        wide.contains("tolerances.rotation_at_end") && wide.contains("(0, 0.05]"),
        "{wide}"
    );
}
