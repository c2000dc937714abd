//! Every stated reason of a tolerance gives the value applied: in results.json, check by check, and
//! in the report, where each tolerance of a case's checks table is found in its quantity's reason.
//! A case file that sets a tolerance must say why, and the report shows it.

use std::path::PathBuf;

use demverify::report::format::tol;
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
            let value = tol(check["tolerance"].as_f64().unwrap());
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
    // Between walls the rigid peak adds the periodic lattice's departure, run by run.
    let otsubo = results["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "fcc-walls-otsubo2016")
        .unwrap();
    let rigid: Vec<&Value> = otsubo["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["quantity"] == "peak_stress_ratio")
        .collect();
    assert_eq!(rigid.len(), 3);
    for c in rigid {
        let basis = c["basis"].as_str().unwrap();
        assert!(
            basis.contains("Here: the periodic lattice's departure"),
            "{basis}"
        );
    }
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

#[test]
fn every_rule_states_the_value_it_is_given() {
    use demverify::cases::{fcc, incline};
    let v = 1.234e-7;
    let shown = tol(v);
    for (name, text) in [
        ("kinematics", incline::basis_kinematics(v)),
        ("torque", incline::basis_torque(v)),
        ("transition", incline::basis_transition(v)),
        ("slip", incline::basis_slip(v)),
        ("compliant", incline::basis_compliant(v, 0.0)),
        ("rigid", fcc::basis_rigid(v)),
        ("rigid_walls", fcc::basis_rigid_walls(v)),
        ("corrected", fcc::basis_corrected(v, 5e-4)),
        ("intermediate", fcc::basis_intermediate(v)),
        ("servo", fcc::basis_servo(v, 2e-3)),
        ("b", fcc::basis_b(v / 2.0, None)),
        ("walls", fcc::basis_walls(v)),
        ("exact", fcc::basis_exact(v)),
        ("strain_driven", fcc::basis_strain_driven(v)),
        ("plateau", fcc::basis_plateau(v)),
    ] {
        assert!(mentions(&text, &shown), "{name}: {text}");
    }
    assert!(fcc::basis_servo(2e-3, 2e-3).contains("beyond"));
    assert!(fcc::basis_servo(5e-4, 2e-3).contains("within"));
    // b's tolerance is twice the servo's: it states its own value and the servo's reason.
    let b = fcc::basis_b(1e-3, Some("SERVO-REASON"));
    assert!(mentions(&b, "2e-3") && b.contains("SERVO-REASON"), "{b}");
}

/// Copies of shipped cases that set tolerances of every sort (applied, derived from another, used
/// by no check), each with a reason the report must show.
#[test]
fn every_reason_a_case_file_gives_is_shown_and_every_value_stated() {
    let dir = tempfile::tempdir().unwrap();
    let walls = std::fs::read_to_string("cases/fcc-walls-otsubo2016.toml")
        .unwrap()
        .replace("id = \"fcc-walls-otsubo2016\"", "id = \"walls-overridden\"")
        .replace(
            "[notes]\n",
            "[tolerances]\nservo = { value = 1e-3, reason = \"SERVO-REASON\" }\nexact = { value = 2e-5, reason = \"EXACT-REASON\" }\n\n[notes]\n",
        );
    let disk = std::fs::read_to_string("cases/incline-disk-kebray1995.toml")
        .unwrap()
        .replace("id = \"incline-disk-kebray1995\"", "id = \"disk-overridden\"")
        .replace(
            "[tolerances]\n",
            "[tolerances]\nregime_threshold = { value = 2e-5, reason = \"THRESHOLD-REASON\" }\ntorque_plateau = { value = 2e-3, reason = \"TORQUE-REASON\" }\n",
        );
    let paths: Vec<PathBuf> = [("walls.toml", walls), ("disk.toml", disk)]
        .iter()
        .map(|(name, text)| {
            let p = dir.path().join(name);
            std::fs::write(&p, text).unwrap();
            p
        })
        .collect();
    let out = dir.path().join("report");
    let code = demverify::app::run(
        &demverify::cases::Registry::builtin(),
        &paths,
        &out,
        false,
        false,
        "test".into(),
    );
    assert_eq!(code, 0);
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for case in results["cases"].as_array().unwrap() {
        for check in case["checks"].as_array().unwrap() {
            let value = tol(check["tolerance"].as_f64().unwrap());
            let basis = check["basis"].as_str().unwrap();
            assert!(
                mentions(basis, &value),
                "{}: {value} not in {basis}",
                check["quantity"]
            );
        }
    }
    for reason in [
        "SERVO-REASON",
        "EXACT-REASON",
        "THRESHOLD-REASON",
        "TORQUE-REASON",
    ] {
        assert!(html.contains(reason), "{reason} is not in the report");
    }
}
