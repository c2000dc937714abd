//! `schema/results-1.schema.json` describes results.json: the results of a real `run`, of a `grade`
//! and of a case that produced no result validate, and a missing or mistyped field does not.
//!
//! The validator is the subset of JSON Schema 2020-12 the schema uses; a keyword outside it is an
//! error, so the schema cannot quietly rely on one that is not checked here.

use std::path::{Path, PathBuf};

use demverify::cases::Registry;
use serde_json::{json, Value};

mod common;

const ANNOTATIONS: [&str; 5] = ["$schema", "$id", "$defs", "title", "description"];

struct Validator<'a> {
    root: &'a Value,
}

impl Validator<'_> {
    fn validate(&self, schema: &Value, value: &Value, at: &str, errors: &mut Vec<String>) {
        let Some(map) = schema.as_object() else {
            if schema == &json!(false) {
                errors.push(format!("{at}: not allowed"));
            }
            return;
        };
        for (key, rule) in map {
            match key.as_str() {
                k if ANNOTATIONS.contains(&k) => {}
                "$ref" => {
                    let pointer = rule.as_str().unwrap().strip_prefix('#').expect("a local $ref");
                    let target = self.root.pointer(pointer).expect("$ref resolves");
                    self.validate(target, value, at, errors);
                }
                "type" => {
                    let types: Vec<&str> = match rule {
                        Value::String(t) => vec![t.as_str()],
                        Value::Array(ts) => ts.iter().map(|t| t.as_str().unwrap()).collect(),
                        _ => panic!("type: {rule}"),
                    };
                    if !types.iter().any(|t| has_type(value, t)) {
                        errors.push(format!("{at}: {value} is not of type {rule}"));
                    }
                }
                "const" => {
                    if value != rule {
                        errors.push(format!("{at}: {value} is not {rule}"));
                    }
                }
                "enum" => {
                    if !rule.as_array().unwrap().contains(value) {
                        errors.push(format!("{at}: {value} is not one of {rule}"));
                    }
                }
                "minimum" => {
                    if value.as_f64().is_some_and(|v| v < rule.as_f64().unwrap()) {
                        errors.push(format!("{at}: {value} < {rule}"));
                    }
                }
                "minLength" => {
                    if value
                        .as_str()
                        .is_some_and(|s| (s.chars().count() as u64) < rule.as_u64().unwrap())
                    {
                        errors.push(format!("{at}: shorter than {rule}"));
                    }
                }
                "pattern" => {
                    let re = regex::Regex::new(rule.as_str().unwrap()).unwrap();
                    if value.as_str().is_some_and(|s| !re.is_match(s)) {
                        errors.push(format!("{at}: {value} does not match {rule}"));
                    }
                }
                "minItems" => {
                    if value
                        .as_array()
                        .is_some_and(|a| (a.len() as u64) < rule.as_u64().unwrap())
                    {
                        errors.push(format!("{at}: fewer than {rule} items"));
                    }
                }
                "items" => {
                    for (i, item) in value.as_array().into_iter().flatten().enumerate() {
                        self.validate(rule, item, &format!("{at}/{i}"), errors);
                    }
                }
                "required" => {
                    if let Some(object) = value.as_object() {
                        for name in rule.as_array().unwrap() {
                            if !object.contains_key(name.as_str().unwrap()) {
                                errors.push(format!("{at}: missing {name}"));
                            }
                        }
                    }
                }
                "properties" => {
                    for (name, item) in value.as_object().into_iter().flatten() {
                        if let Some(sub) = rule.get(name) {
                            self.validate(sub, item, &format!("{at}/{name}"), errors);
                        }
                    }
                }
                "additionalProperties" => {
                    let declared = map.get("properties").and_then(Value::as_object);
                    for (name, item) in value.as_object().into_iter().flatten() {
                        if !declared.is_some_and(|d| d.contains_key(name)) {
                            self.validate(rule, item, &format!("{at}/{name}"), errors);
                        }
                    }
                }
                other => panic!("{at}: keyword `{other}` is outside the validator's subset"),
            }
        }
    }
}

fn has_type(value: &Value, name: &str) -> bool {
    match name {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "string" => value.is_string(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        "number" => value.is_number(),
        "integer" => value.is_i64() || value.is_u64() || value.as_f64().is_some_and(|v| v.fract() == 0.0),
        _ => panic!("unknown type {name}"),
    }
}

fn schema() -> Value {
    serde_json::from_str(include_str!("../schema/results-1.schema.json")).unwrap()
}

fn errors(value: &Value) -> Vec<String> {
    let schema = schema();
    let mut errors = Vec::new();
    Validator { root: &schema }.validate(&schema, value, "", &mut errors);
    errors
}

fn read(dir: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(dir.join("results.json")).unwrap()).unwrap()
}

#[test]
fn the_schema_names_the_results_schema() {
    let schema = schema();
    assert_eq!(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
    assert_eq!(schema["title"], demverify::results::SCHEMA);
    assert_eq!(
        schema["properties"]["schema"]["const"],
        demverify::results::SCHEMA
    );
}

#[test]
fn a_run_validates_and_a_missing_or_mistyped_field_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let results = read(&common::disk_report(dir.path()));
    assert_eq!(errors(&results), Vec::<String>::new());
    let verdict = &results["verdict"];
    assert_eq!(verdict["status"], "pass");
    assert_eq!(
        verdict["checks"],
        results["cases"][0]["checks"].as_array().unwrap().len()
    );
    assert_eq!(verdict["checks"], verdict["checks_passed"]);

    let broken = |edit: &dyn Fn(&mut Value)| {
        let mut v = results.clone();
        edit(&mut v);
        errors(&v)
    };
    let missing = broken(&|v| {
        v["cases"][0]["checks"][0]
            .as_object_mut()
            .unwrap()
            .remove("tolerance");
    });
    assert!(
        missing.iter().any(|e| e.contains("missing \"tolerance\"")),
        "{missing:?}"
    );
    let mistyped = broken(&|v| v["cases"][0]["checks"][0]["passed"] = json!("yes"));
    assert!(
        mistyped.iter().any(|e| e.contains("/checks/0/passed")),
        "{mistyped:?}"
    );
    let unknown = broken(&|v| v["tool"]["extra"] = json!(1));
    assert!(unknown.iter().any(|e| e.contains("/tool/extra")), "{unknown:?}");
    let verdict = broken(&|v| v["verdict"]["status"] = json!("error"));
    assert!(!verdict.is_empty());
    let no_set = broken(&|v| {
        v["machine"].as_object_mut().unwrap().remove("instruction_set");
    });
    assert!(!no_set.is_empty());
    let hash = broken(&|v| v["cases"][0]["sha256"] = json!("abc"));
    assert!(!hash.is_empty());
}

#[test]
fn a_grade_validates() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("graded");
    let code = demverify::app::grade(
        &Registry::builtin(),
        Path::new("cases/incline-sphere-artigaut2019.toml"),
        Path::new("tests/fixtures/lammps-incline"),
        None,
        &out,
        "cargo run --release -- grade cases/incline-sphere-artigaut2019.toml tests/fixtures/lammps-incline --out graded"
            .into(),
    );
    assert_eq!(code, 0);
    let results = read(&out);
    assert_eq!(results["code"]["name"], "LAMMPS");
    assert!(results["cases"][0]["graded"].is_string());
    assert_eq!(errors(&results), Vec::<String>::new());
}

#[test]
fn a_case_without_result_validates() {
    use demverify::results::{CaseHead, CaseResult, Machine, Results, Tool, Verdict, SCHEMA};
    let head = CaseHead {
        id: "x".into(),
        kind: "incline".into(),
        title: "x".into(),
        reference: "x".into(),
        file: "x.toml".into(),
        sha256: "0".repeat(64),
    };
    let cases = vec![CaseResult::from_error(head, "unstable".into())];
    let results = Results {
        schema: SCHEMA,
        tool: Tool::this(),
        generated_utc: demverify::results::utc_now(),
        command: "cargo run --release -- run x.toml --out report".into(),
        machine: Machine::this(1),
        verdict: Verdict::of(&cases),
        code: None,
        cases,
    };
    let value = serde_json::to_value(&results).unwrap();
    assert_eq!(value["verdict"]["status"], "fail");
    assert_eq!(value["verdict"]["errors"], 1);
    assert_eq!(errors(&value), Vec::<String>::new());
}

/// The command of a binary run from the checkout gives the case file and output folder relative to
/// it, quoted where they need it.
#[test]
fn the_command_repeats_the_run_from_a_checkout() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("my report");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_demverify"))
        .args([
            "run",
            "cases/incline-disk-kebray1995.toml",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        status.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let results = read(&out);
    assert_eq!(
        results["command"],
        format!(
            "cargo run --release -- run cases/incline-disk-kebray1995.toml --out '{}' --threads 1",
            out.display()
        )
    );
    assert_eq!(errors(&results), Vec::<String>::new());
}
