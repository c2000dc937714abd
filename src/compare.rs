//! `demverify compare`: several codes' results of the same cases side by side — every code's
//! curves on the same figures against the analytic ones, and one table of every code's error per
//! check. Each input is a folder `run` or `grade` wrote.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::cases::Registry;
use crate::outcome::Outcome;

/// One code's report folder as read back.
struct Source {
    code: String,
    results: Value,
    outcomes: BTreeMap<String, Outcome>,
}

fn read_source(registry: &Registry, dir: &Path) -> Result<Source, String> {
    let path = dir.join("results.json");
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let results: Value = serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    if results["schema"] != json!(crate::results::SCHEMA) {
        return Err(format!(
            "{}: not a demverify results.json ({})",
            path.display(),
            results["schema"]
        ));
    }
    let code = match &results["code"] {
        Value::Object(c) => format!(
            "{} {}",
            c.get("name").and_then(Value::as_str).unwrap_or("?"),
            c.get("version").and_then(Value::as_str).unwrap_or("")
        ),
        _ => format!("demverify {}", results["tool"]["version"].as_str().unwrap_or("")),
    };
    let mut outcomes = BTreeMap::new();
    for case in results["cases"].as_array().into_iter().flatten() {
        let id = case["id"].as_str().unwrap_or_default().to_string();
        if case["status"] == json!("error") {
            continue;
        }
        let file = PathBuf::from(case["file"].as_str().unwrap_or_default());
        let spec = registry
            .load(&file)
            .map_err(|e| format!("{}: case `{id}`: {e}", dir.display()))?;
        let (_, outcome) = crate::grade::outcome(spec.spec.as_ref(), &file, &dir.join("data").join(&id))
            .map_err(|e| e.to_string())?;
        outcomes.insert(id, outcome);
    }
    Ok(Source {
        code: code.trim().to_string(),
        results,
        outcomes,
    })
}

const PAGE: &str = r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>demverify — codes compared</title>
<style>{{ css | safe }}</style></head><body>
<header class="masthead"><p class="kicker">Round-robin comparison</p>
<h1>Codes compared against closed-form solutions</h1>
<p class="lede">The same cases, judged by the same checks and tolerances, for every code below; each
figure draws every code in its own colour against the analytic curve.</p>
<dl class="meta">{% for s in sources %}<dt>{{ s.code }}</dt><dd><code>{{ s.dir }}</code></dd>{% endfor %}</dl>
</header><main>
{% for case in cases %}
<section id="{{ case.id }}"><h2>{{ case.title }}</h2>
<p class="reference">case file <code>{{ case.file }}</code> · id <code>{{ case.id }}</code></p>
{% for fig in case.figures %}<figure>{{ fig.svg | safe }}<figcaption><strong>{{ fig.title }}.</strong> {{ fig.caption }}</figcaption></figure>{% endfor %}
<table class="checks"><thead><tr><th>Check</th><th>Analytic</th>{% for s in sources %}<th>{{ s.code }}</th>{% endfor %}<th>Tolerance</th></tr></thead><tbody>
{% for row in case.rows %}<tr><td><code>{{ row.name }}</code></td><td>{{ row.analytic }}</td>
{% for cell in row.cells %}<td class="{% if cell.passed == true %}pass{% elif cell.passed == false %}fail{% endif %}">{{ cell.text }}</td>{% endfor %}
<td>{{ row.tolerance }}</td></tr>{% endfor %}
</tbody></table></section>
{% endfor %}
</main></body></html>"#;

/// Builds the comparison of `dirs` (the first one's cases, in its order): the page's files.
pub fn build(registry: &Registry, dirs: &[PathBuf]) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    let sources: Vec<Source> = dirs
        .iter()
        .map(|d| read_source(registry, d))
        .collect::<Result<_, _>>()?;
    let first = sources
        .first()
        .ok_or("compare needs at least one results folder")?;
    let mut cases = Vec::new();
    let mut table = Vec::new();
    for case in first.results["cases"].as_array().into_iter().flatten() {
        let id = case["id"].as_str().unwrap_or_default();
        let file = PathBuf::from(case["file"].as_str().unwrap_or_default());
        let spec = registry.load(&file).map_err(|e| e.to_string())?;
        let codes: Vec<(String, Outcome)> = sources
            .iter()
            .filter_map(|s| Some((s.code.clone(), s.outcomes.get(id)?.clone())))
            .collect();
        let mut figures = Vec::new();
        for fig in spec.spec.compare_figures(&codes) {
            let svg = crate::report::figure::draw(&fig)?;
            figures.push(json!({"title": fig.title, "caption": fig.caption, "svg": svg}));
        }
        // Rows: every check of any code, matched by name, in the judge's order (φ = 5° before
        // 10°, not as text).
        let mut names: Vec<String> = Vec::new();
        let checks_of = |s: &Source| -> Vec<(String, Value)> {
            let c = s.results["cases"]
                .as_array()
                .and_then(|cs| cs.iter().find(|c| c["id"] == json!(id)));
            c.and_then(|c| c["checks"].as_array())
                .into_iter()
                .flatten()
                .map(|check| {
                    let params: crate::outcome::Params =
                        serde_json::from_value(check["params"].clone()).unwrap_or_default();
                    let name = crate::junit::name_of(check["quantity"].as_str().unwrap_or("?"), &params);
                    (name, check.clone())
                })
                .collect()
        };
        let per_code: Vec<Vec<(String, Value)>> = sources.iter().map(checks_of).collect();
        for m in &per_code {
            for (k, _) in m {
                if !names.contains(k) {
                    names.push(k.clone());
                }
            }
        }
        let find =
            |m: &[(String, Value)], name: &str| m.iter().find(|(k, _)| k == name).map(|(_, c)| c.clone());
        let mut rows = Vec::new();
        for name in &names {
            let any = per_code.iter().find_map(|m| find(m, name)).unwrap_or(Value::Null);
            let cells: Vec<Value> = per_code
                .iter()
                .zip(&sources)
                .map(|(m, s)| match find(m, name) {
                    Some(c) => {
                        let ratio = c["tolerance"].as_f64().map(|t| {
                            let err = if c["tolerance_kind"] == json!("relative") {
                                c["rel_error"].as_f64().unwrap_or(f64::INFINITY)
                            } else {
                                c["abs_error"].as_f64().unwrap_or(f64::INFINITY)
                            };
                            err / t
                        });
                        table.push(
                            json!({"case": id, "check": name, "code": s.code, "simulated": c["simulated"],
                            "analytic": c["analytic"], "error_over_tolerance": ratio, "passed": c["passed"]}),
                        );
                        json!({
                            "text": format!("{} ({} of tol.)",
                                crate::report::format::sig(c["simulated"].as_f64().unwrap_or(f64::NAN), 6),
                                crate::report::format::sig(ratio.unwrap_or(f64::NAN), 2)),
                            "passed": c["passed"],
                        })
                    }
                    None => json!({"text": "not judged", "passed": null}),
                })
                .collect();
            rows.push(json!({
                "name": name,
                "analytic": crate::report::format::sig(any["analytic"].as_f64().unwrap_or(f64::NAN), 6),
                "tolerance": format!("{} {}", crate::report::format::sig(any["tolerance"].as_f64().unwrap_or(f64::NAN), 2),
                    any["tolerance_kind"].as_str().unwrap_or("")),
                "cells": cells,
            }));
        }
        cases.push(
            json!({"id": id, "title": case["title"], "file": case["file"], "figures": figures, "rows": rows}),
        );
    }
    let mut ctx = tera::Context::new();
    ctx.insert("css", include_str!("../templates/style.css"));
    ctx.insert(
        "sources",
        &sources
            .iter()
            .zip(dirs)
            .map(|(s, d)| json!({"code": s.code, "dir": d.display().to_string()}))
            .collect::<Vec<_>>(),
    );
    ctx.insert("cases", &cases);
    let html =
        tera::Tera::one_off(PAGE, &ctx, true).map_err(|e| format!("cannot render the comparison: {e:?}"))?;
    let json = serde_json::to_vec_pretty(&json!({"schema": "demverify.compare/1", "rows": table}))
        .map_err(|e| e.to_string())?;
    Ok(vec![
        ("index.html".into(), html.into_bytes()),
        ("compare.json".into(), json),
    ])
}
