//! The literate report: `index.html` (self-contained: inline CSS and SVG, MathML equations, no
//! script) and every figure as `figures/<case>/<figure>.svg`. Generic over what the cases present:
//! figures, tables and a narrative context for the case kind's template.

pub mod figure;
pub mod format;

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;
use serde_json::{json, Value};
use tera::Tera;

use crate::check::Check;
use crate::results::{CaseResult, Results, Status};
use figure::Figure;
use format::{sci, sig};

/// A table of preformatted cells.
#[derive(Clone, Debug, Serialize)]
pub struct Table {
    pub caption: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    /// Columns whose cells are LaTeX, set as MathML.
    pub math_columns: Vec<usize>,
}

/// What a case hands the renderer.
#[derive(Clone, Debug, Serialize)]
pub struct Presentation {
    /// The case kind's narrative template (tera), rendered as `cases/<kind>.html`.
    #[serde(skip)]
    pub template: &'static str,
    /// How the kind's run parameters read in a check's row: key → (symbol, unit after the value).
    #[serde(skip)]
    pub symbols: BTreeMap<&'static str, (&'static str, &'static str)>,
    /// An inline SVG drawing of the problem.
    pub schematic: String,
    pub figures: Vec<Figure>,
    pub tables: BTreeMap<String, Table>,
    /// What each check quantity means, in words, for the verdict sentences.
    pub quantities: BTreeMap<String, String>,
    /// Anything else the case kind's template reads (numbers already formatted).
    pub context: Value,
}

const TEMPLATES: [(&str, &str); 6] = [
    ("base.html", include_str!("../../templates/base.html")),
    ("style.css", include_str!("../../templates/style.css")),
    (
        "partials/checks.html",
        include_str!("../../templates/partials/checks.html"),
    ),
    (
        "partials/table.html",
        include_str!("../../templates/partials/table.html"),
    ),
    (
        "partials/figures.html",
        include_str!("../../templates/partials/figures.html"),
    ),
    (
        "partials/verdicts.html",
        include_str!("../../templates/partials/verdicts.html"),
    ),
];

/// LaTeX to MathML, for `{{ "..." | math }}` (inline) and `{{ "..." | math(display=true) }}`.
struct MathFilter;

impl tera::Filter for MathFilter {
    fn filter(&self, value: &Value, args: &std::collections::HashMap<String, Value>) -> tera::Result<Value> {
        let latex = value
            .as_str()
            .ok_or_else(|| tera::Error::msg("math: needs a string"))?;
        let display = args.get("display").and_then(Value::as_bool).unwrap_or(false);
        Ok(Value::String(
            latex_to_mathml(latex, display).map_err(tera::Error::msg)?,
        ))
    }

    fn is_safe(&self) -> bool {
        true
    }
}

pub fn latex_to_mathml(latex: &str, display: bool) -> Result<String, String> {
    use pulldown_latex::config::DisplayMode;
    let storage = pulldown_latex::Storage::new();
    let parser = pulldown_latex::Parser::new(latex, &storage);
    let config = pulldown_latex::RenderConfig {
        display_mode: if display {
            DisplayMode::Block
        } else {
            DisplayMode::Inline
        },
        ..Default::default()
    };
    let mut out = String::new();
    pulldown_latex::push_mathml(&mut out, parser, config).map_err(|e| format!("{latex}: {e}"))?;
    // The renderer marks bad input in the output rather than failing: treat it as an error.
    if out.contains("<merror") {
        return Err(format!("LaTeX not understood: {latex}"));
    }
    Ok(out)
}

fn engine() -> Result<Tera, String> {
    let mut tera = Tera::default();
    tera.add_raw_templates(TEMPLATES.to_vec())
        .map_err(|e| format!("templates: {e:?}"))?;
    tera.autoescape_on(vec![".html"]);
    tera.register_filter("math", MathFilter);
    Ok(tera)
}

fn render_error(e: tera::Error) -> String {
    let mut msg = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        msg.push_str(": ");
        msg.push_str(&s.to_string());
        source = s.source();
    }
    msg
}

/// A case's schematic from its SVG template (tera) and the geometry the case computed; a template
/// error is drawn as a note, never a panic (the templates are built in and tested).
pub fn schematic(template: &str, ctx: &tera::Context) -> String {
    tera::Tera::one_off(template, ctx, false)
        .unwrap_or_else(|e| format!("<p>schematic: {}</p>", render_error(e)))
}

/// A table row from cell texts.
pub fn row(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

/// `k = v` for a check's parameters, with the kind's symbols where it gives them. A time in
/// seconds (`…_s`) without a symbol repeats what the run's other parameters say (a time step
/// beside its fraction of the critical one) and is left out; one with a symbol (an impact's speed
/// in m/s, its spin in rad/s) is what tells the runs apart.
pub fn params_text(
    params: &BTreeMap<String, Value>,
    symbols: &BTreeMap<&'static str, (&'static str, &'static str)>,
) -> String {
    params
        .iter()
        .filter(|(k, _)| !k.ends_with("_s") || symbols.contains_key(k.as_str()))
        .map(|(k, v)| match (symbols.get(k.as_str()), v.as_f64()) {
            (Some((symbol, unit)), Some(x)) => format!("{symbol} = {}{unit}", sig(x, 6)),
            (None, Some(x)) => format!("{k} = {}", sig(x, 6)),
            _ => format!(
                "{k} = {}",
                v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string())
            ),
        })
        .map(|s| s.replace(" = ", "\u{a0}=\u{a0}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One plain sentence on what a check's outcome means.
/// The check's verdict in a sentence. A failure says why where the case knows it (a `finding`
/// instead of a value, a `note` on what the physics leaves within reach); else that the code does
/// not reproduce the analytic value.
pub fn verdict(check: &Check, meaning: &str) -> String {
    let said = |key: &str| {
        check
            .detail
            .as_ref()
            .and_then(|d| d.get(key))
            .and_then(|n| n.as_str())
    };
    let (article, measure) = match check.tolerance_kind {
        crate::check::ToleranceKind::Relative => ("a", "relative error"),
        crate::check::ToleranceKind::Absolute => ("an", "absolute error"),
    };
    let ratio = check.error() / check.tolerance;
    if check.passed {
        if ratio > 0.0 {
            format!(
                "Passes: the {measure} {} is {} of the tolerance {}.",
                sci(check.error()),
                format::share(ratio),
                sci(check.tolerance)
            )
        } else {
            "Passes: simulated and analytic values agree to the last digit.".into()
        }
    } else if let Some(finding) = said("finding") {
        format!("Fails: {finding}.")
    } else if !check.simulated.is_finite() {
        format!("Fails: {meaning} came out non-finite.")
    } else {
        format!(
            "Fails: {meaning} is off by {article} {measure} of {}, {}× the tolerance {}; {}.",
            sci(check.error()),
            sig(ratio, 3),
            sci(check.tolerance),
            said("note").unwrap_or("the code does not reproduce the analytic value here")
        )
    }
}

fn check_rows(
    case: &CaseResult,
    quantities: &BTreeMap<String, String>,
    symbols: &BTreeMap<&'static str, (&'static str, &'static str)>,
) -> Vec<Value> {
    // Failed checks first, each group in the case's order.
    let mut ordered: Vec<&Check> = case.checks.iter().collect();
    ordered.sort_by_key(|c| c.passed);
    ordered
        .into_iter()
        .map(|c| {
            let meaning = quantities.get(&c.quantity).map(String::as_str).unwrap_or(c.quantity.as_str());
            json!({
                "quantity": c.quantity,
                "unit": c.unit,
                "params": params_text(&c.params, symbols),
                "simulated": sig(c.simulated, 10),
                "analytic": sig(c.analytic, 10),
                "error": sci(c.error()),
                "measure": match c.tolerance_kind { crate::check::ToleranceKind::Relative => "rel", _ => "abs" },
                "tolerance": format::tol(c.tolerance),
                "passed": c.passed,
                "verdict": verdict(c, meaning),
                "basis": c.basis,
            })
        })
        .collect()
}

/// Rows of the front page: one per case and quantity, with the worst check of that quantity.
fn summary_rows(
    case: &CaseResult,
    symbols: &BTreeMap<&'static str, (&'static str, &'static str)>,
) -> Vec<Value> {
    let mut groups: Vec<(&str, Vec<&Check>)> = Vec::new();
    for c in &case.checks {
        match groups.iter_mut().find(|(q, _)| *q == c.quantity) {
            Some((_, list)) => list.push(c),
            None => groups.push((&c.quantity, vec![c])),
        }
    }
    groups
        .into_iter()
        .map(|(q, list)| {
            let worst = list
                .iter()
                .max_by(|a, b| (a.error() / a.tolerance).total_cmp(&(b.error() / b.tolerance)))
                .copied();
            let passed = list.iter().filter(|c| c.passed).count();
            let w = worst.expect("a group has a check");
            json!({
                "quantity": q,
                "count": list.len(),
                "passed": passed,
                "all_passed": passed == list.len(),
                "worst_error": sci(w.error()),
                "worst_at": params_text(&w.params, symbols),
                "tolerance": format::tol(w.tolerance),
                "measure": match w.tolerance_kind { crate::check::ToleranceKind::Relative => "rel", _ => "abs" },
                "margin": format::share(w.error() / w.tolerance),
            })
        })
        .collect()
}

/// The line a case's folded check table sits under: how many pass, and the check nearest its
/// tolerance (or furthest past it).
fn checks_line(case: &CaseResult, symbols: &BTreeMap<&'static str, (&'static str, &'static str)>) -> String {
    let n = case.checks.len();
    let failed = case.checks.iter().filter(|c| !c.passed).count();
    let ratio = |c: &Check| {
        let r = c.error() / c.tolerance;
        if r.is_nan() {
            f64::INFINITY
        } else {
            r
        }
    };
    let Some(worst) = case.checks.iter().max_by(|a, b| ratio(a).total_cmp(&ratio(b))) else {
        return "No checks.".into();
    };
    let at = params_text(&worst.params, symbols);
    let at = if at.is_empty() {
        String::new()
    } else {
        format!(" at {at}")
    };
    let plural = if n == 1 { "" } else { "s" };
    if failed == 0 {
        format!(
            "{n} of {n} check{plural} pass; the closest to its tolerance, {}{at}, uses {} of it.",
            worst.quantity,
            format::share(ratio(worst))
        )
    } else if !worst.error().is_finite() {
        format!(
            "{failed} of {n} check{plural} fail (listed first); {}{at} came out non-finite.",
            worst.quantity
        )
    } else {
        format!(
            "{failed} of {n} check{plural} fail (listed first); the worst, {}{at}, is {}× its tolerance.",
            worst.quantity,
            sig(ratio(worst), 2)
        )
    }
}

/// Gives every `<h3>` of a case's body an id (`<case>-<words>`) and returns the headings, for the
/// contents list; a heading that has an id keeps it.
fn anchor_headings(body: &str, case_id: &str) -> (String, Vec<Value>) {
    let mut out = String::with_capacity(body.len() + 256);
    let mut headings = Vec::new();
    let mut rest = body;
    while let Some(start) = rest.find("<h3") {
        let (before, from) = rest.split_at(start);
        out.push_str(before);
        let (Some(open_end), Some(close)) = (from.find('>'), from.find("</h3>")) else {
            break;
        };
        let attrs = &from[3..open_end];
        let inner = &from[open_end + 1..close];
        let text = strip_tags(inner);
        let id = match attrs.split_once("id=\"") {
            Some((_, tail)) => tail.split('"').next().unwrap_or_default().to_string(),
            None => {
                let words: Vec<String> = text
                    .split(|c: char| !c.is_alphanumeric())
                    .filter(|w| !w.is_empty())
                    .map(str::to_lowercase)
                    .collect();
                format!("{case_id}-{}", words.join("-"))
            }
        };
        if attrs.contains("id=") {
            out.push_str(&from[..close + 5]);
        } else {
            out.push_str(&format!("<h3 id=\"{id}\"{attrs}>{inner}</h3>"));
        }
        headings.push(json!({"id": id, "text": text}));
        rest = &from[close + 5..];
    }
    out.push_str(rest);
    (out, headings)
}

/// A fragment's text without its tags (entities stay escaped).
fn strip_tags(html: &str) -> String {
    let mut text = String::new();
    let mut in_tag = false;
    for c in html.chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            c if !in_tag => text.push(c),
            _ => {}
        }
    }
    text.trim().to_string()
}

fn status_name(s: Status) -> &'static str {
    match s {
        Status::Pass => "pass",
        Status::Fail => "fail",
        Status::Error => "error",
    }
}

/// Renders the report files (paths relative to the output folder).
pub fn render(
    results: &Results,
    presentations: &[Option<Presentation>],
) -> Result<Vec<(PathBuf, Vec<u8>)>, String> {
    let mut tera = engine()?;
    let mut files = Vec::new();
    let mut sections = Vec::new();
    let mut summary = Vec::new();
    let mut figure_number = 0;
    for (number, (case, presentation)) in results.cases.iter().zip(presentations).enumerate() {
        let mut figures = Vec::new();
        let body = match presentation {
            Some(p) => {
                for fig in &p.figures {
                    figure_number += 1;
                    let svg = figure::draw(fig).map_err(|e| format!("figure {}/{}: {e}", case.id, fig.id))?;
                    let file = format!("figures/{}/{}.svg", case.id, fig.id);
                    files.push((PathBuf::from(&file), svg.clone().into_bytes()));
                    figures.push(json!({
                        "id": fig.id, "number": figure_number, "title": fig.title, "caption": fig.caption,
                        "caption_html": figure::caption_html(&fig.caption),
                        "svg": strip_xml_declaration(&svg), "file": file,
                    }));
                }
                let mut ctx = tera::Context::new();
                ctx.insert("case", case);
                ctx.insert("number", &(number + 1));
                ctx.insert("status", status_name(case.status));
                ctx.insert("p", &p.context);
                ctx.insert("schematic", &p.schematic);
                ctx.insert("tables", &p.tables);
                ctx.insert("figures", &figures);
                ctx.insert("checks", &check_rows(case, &p.quantities, &p.symbols));
                ctx.insert("failed", &case.checks.iter().filter(|c| !c.passed).count());
                ctx.insert("checks_line", &checks_line(case, &p.symbols));
                let name = format!("cases/{}.html", case.kind);
                tera.add_raw_template(&name, p.template).map_err(render_error)?;
                tera.render(&name, &ctx).map_err(render_error)?
            }
            None => String::new(),
        };
        let (body, headings) = anchor_headings(&body, &case.id);
        let passed = case.checks.iter().filter(|c| c.passed).count();
        summary.push(json!({
            "id": case.id, "title": case.title, "status": status_name(case.status), "number": number + 1,
            "error": case.error,
            "rows": summary_rows(case, presentation.as_ref().map_or(&BTreeMap::new(), |p| &p.symbols)),
            "file": case.file, "sha256": case.sha256,
        }));
        sections.push(json!({"id": case.id, "number": number + 1, "title": case.title,
            "status": status_name(case.status), "error": case.error, "body": body,
            "headings": headings, "figures": figures.iter().map(|f| json!({"id": f["id"], "number": f["number"], "title": f["title"]})).collect::<Vec<_>>(),
            "passed": passed, "checks": case.checks.len()}));
    }
    let mut ctx = tera::Context::new();
    ctx.insert("results", results);
    ctx.insert("summary", &summary);
    ctx.insert("sections", &sections);
    ctx.insert(
        "code_settings",
        &results
            .code
            .as_ref()
            .map(|c| c.settings_text())
            .unwrap_or_default(),
    );
    ctx.insert("css", TEMPLATES[1].1);
    let html = tera.render("base.html", &ctx).map_err(render_error)?;
    files.push((PathBuf::from("index.html"), html.into_bytes()));
    Ok(files)
}

fn strip_xml_declaration(svg: &str) -> String {
    match svg.strip_prefix("<?xml") {
        Some(rest) => rest
            .split_once("?>")
            .map(|(_, s)| s.trim_start().to_string())
            .unwrap_or_default(),
        None => svg.to_string(),
    }
}

/// Why the tolerances have their values, once per rule: the quantities it covers and, where the
/// applied values are composed per run, each value applied (as the checks table prints it), so
/// that every tolerance in the table is found in its reason.
pub fn bases(checks: &[Check]) -> Vec<Value> {
    let mut groups: Vec<(&str, Vec<&str>, Vec<String>)> = Vec::new();
    for c in checks {
        let i = match groups.iter().position(|(rule, _, _)| *rule == c.rule) {
            Some(i) => i,
            None => {
                groups.push((&c.rule, Vec::new(), Vec::new()));
                groups.len() - 1
            }
        };
        let (_, quantities, applied) = &mut groups[i];
        if !quantities.contains(&c.quantity.as_str()) {
            quantities.push(&c.quantity);
        }
        let value = format::tol(c.tolerance);
        if !applied.contains(&value) {
            applied.push(value);
        }
    }
    groups
        .into_iter()
        .map(|(rule, quantities, mut applied)| {
            let basis = if applied.iter().all(|v| mentions(rule, v)) {
                rule.to_string()
            } else {
                applied.sort_by(|a, b| {
                    let v = |s: &str| s.parse::<f64>().unwrap_or(f64::NAN);
                    v(a).total_cmp(&v(b))
                });
                format!(
                    "{rule} Applied: {} (each run's in its row; its basis in results.json gives the sum).",
                    applied.join(", ")
                )
            };
            json!({"quantity": quantities.join(", "), "basis": basis})
        })
        .collect()
}

/// Whether `text` states the number `value` (not merely a longer number containing it).
pub fn mentions(text: &str, value: &str) -> bool {
    text.match_indices(value).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + value.len()..].chars().next();
        !before.is_some_and(|c| c.is_ascii_digit() || c == '.') && !after.is_some_and(|c| c.is_ascii_digit())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An impact's speed (m/s) and spin (rad/s) tell its runs apart: their keys end in `_s` like
    /// the times left out, and were dropped with them, so four runs read "family = normal, partner
    /// = wall".
    #[test]
    fn run_labels_keep_the_parameters_with_a_symbol() {
        let symbols = BTreeMap::from([("speed_m_s", ("v", " m/s")), ("spin_rad_s", ("ω₀", " rad/s"))]);
        let params = BTreeMap::from([
            ("family".to_string(), serde_json::json!("spinning")),
            ("speed_m_s".to_string(), serde_json::json!(0.2)),
            ("spin_rad_s".to_string(), serde_json::json!(-400.0)),
            ("timestep_s".to_string(), serde_json::json!(1e-7)),
        ]);
        let text = params_text(&params, &symbols).replace('\u{a0}', " ");
        assert_eq!(text, "family = spinning, v = 0.2 m/s, ω₀ = -400 rad/s");
    }

    /// The masthead reads for each state of the build's tree, and a case without result renders.
    #[test]
    fn the_page_renders_for_a_clean_a_dirty_and_an_unknown_tree() {
        use crate::results::{CaseHead, Machine, Tool, Verdict, SCHEMA};
        let head = CaseHead {
            id: "x".into(),
            kind: "incline".into(),
            title: "X".into(),
            reference: "r".into(),
            file: "x.toml".into(),
            sha256: "0".repeat(64),
        };
        let cases = vec![CaseResult::from_error(head, "unstable".into())];
        for (dirty, said) in [
            (Some(false), "(clean tree)"),
            (Some(true), "built with uncommitted changes"),
            (None, "(tree state unknown)"),
        ] {
            let results = Results {
                schema: SCHEMA,
                tool: Tool {
                    dirty,
                    ..Tool::this()
                },
                generated_utc: "2026-01-01T00:00:00Z".into(),
                command: "cargo run --release -- run x.toml --out report".into(),
                machine: Machine::this(1),
                verdict: Verdict::of(&cases),
                code: None,
                cases: cases.clone(),
            };
            let files = render(&results, &[None]).unwrap();
            let html = String::from_utf8(files.last().unwrap().1.clone()).unwrap();
            assert!(html.contains(said), "{said}");
            assert!(html.contains("cargo run --release -- run x.toml --out report"));
            assert!(html.contains("1 case produced no result"));
        }
    }

    #[test]
    fn latex_becomes_mathml_and_bad_latex_is_an_error() {
        let m = latex_to_mathml(r"\tan\phi_L = \frac{2}{7}\tan\beta", true).unwrap();
        assert!(m.starts_with("<math") && m.contains("<mfrac>"));
        assert!(
            latex_to_mathml(r"\frac{1}{", false).is_err() || latex_to_mathml(r"\nocommand", false).is_err()
        );
    }
}
