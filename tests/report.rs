//! The HTML report of a small run: every case and check in it, every figure a well-formed SVG with
//! axis text, and strings from case files escaped.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

/// The shared small case with markup in its strings and a tolerance no run can meet.
fn case() -> String {
    common::SMALL
        .replace(
            "title = \"Small disk\"",
            "title = \"Small disk <script>alert(1)</script>\"",
        )
        .replace("reference = \"test\"", "reference = \"test & check\"")
        .replace(
            "rotation_at_end = { value = 5e-3",
            "rotation_at_end = { value = 1e-12",
        )
        + "\n[notes]\ndoubt = \"<b>not bold</b>\"\n"
}

fn render(dir: &Path) -> PathBuf {
    let file = dir.join("case.toml");
    std::fs::write(&file, case()).unwrap();
    let out = dir.join("report");
    let status = Command::new(env!("CARGO_BIN_EXE_demverify"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    // rotation_at_end = 1e-12 makes some checks fail on purpose: exit 1, and the report still complete.
    assert_eq!(
        status.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    out
}

#[test]
fn report_has_every_case_check_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = render(dir.path());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    for case in results["cases"].as_array().unwrap() {
        let id = case["id"].as_str().unwrap();
        assert!(html.contains(&format!("id=\"{id}\"")), "case {id} missing");
        let checks = case["checks"].as_array().unwrap();
        assert!(!checks.is_empty());
        // Every check has a row: count the rows of the case's check table.
        let rows = html.matches("<tr class=\"pass\">\n    <td><code>").count()
            + html.matches("<tr class=\"fail\">\n    <td><code>").count();
        assert_eq!(rows, checks.len(), "check rows");
        for check in checks {
            assert!(html.contains(&format!("<code>{}</code>", check["quantity"].as_str().unwrap())));
        }
    }
    // A failed check is marked and explained.
    assert!(html.contains("class=\"fail\"") && html.contains("Fails: "));
    // Every figure file the page links exists, parses as XML and has axis text.
    let mut figures = 0;
    for part in html.split("href=\"figures/").skip(1) {
        let rel = &part[..part.find('"').unwrap()];
        let svg = std::fs::read_to_string(out.join("figures").join(rel)).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let texts: Vec<&str> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text())
            .collect();
        assert!(
            texts
                .iter()
                .any(|t| t.contains("time (s)") || t.contains("(deg)")),
            "{rel}: no x-axis title"
        );
        assert!(texts.len() > 10, "{rel}: no tick labels");
        figures += 1;
    }
    // Eight for a release from touching (no compliant start-up figure).
    assert_eq!(figures, 8);
    // The schematic, from its SVG template, is a well-formed drawing with its labels.
    let start = html
        .find("aria-label=\"A disk on a plane")
        .expect("the incline's schematic");
    let open = html[..start].rfind("<svg").unwrap();
    let close = open + html[open..].find("</svg>").unwrap() + "</svg>".len();
    let doc = roxmltree::Document::parse(&html[open..close]).unwrap();
    let labels: String = doc.descendants().filter_map(|n| n.text()).collect();
    assert!(
        labels.contains("β = 45°") && labels.contains("Mg") && labels.contains("θ̇"),
        "{labels}"
    );
    // Equations are MathML, with no renderer error inside.
    assert!(html.contains("<math") && !html.contains("<merror"));
}

/// Navigation without script: every link of the contents lands on an element of the page, the
/// check table of a case with a failure is unfolded with its failures first, and a pass reads as
/// a share of its tolerance, never as "1e-10 %".
#[test]
fn contents_link_every_section_and_failed_checks_come_first_and_open() {
    let dir = tempfile::tempdir().unwrap();
    let out = render(dir.path());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let start = html.find("<nav class=\"contents\"").expect("a contents list");
    let nav = &html[start..start + html[start..].find("</nav>").unwrap()];
    let links: Vec<&str> = nav
        .split("href=\"#")
        .skip(1)
        .map(|p| &p[..p.find('"').unwrap()])
        .collect();
    for id in [
        "summary",
        "reproduce",
        "small-disk",
        "small-disk-checks",
        "small-disk-problem",
    ] {
        assert!(links.contains(&id), "{id} not in the contents: {links:?}");
    }
    assert!(links.iter().any(|l| l.starts_with("fig-small-disk-")));
    for id in &links {
        assert!(html.contains(&format!("id=\"{id}\"")), "#{id} links nowhere");
    }
    let details = &html[html
        .find("<details class=\"checks\"")
        .expect("a folded check table")..];
    assert!(details.starts_with("<details class=\"checks\" open>"));
    let table = &details[..details.find("</table>").unwrap()];
    let rows: Vec<&str> = table
        .split("<tr class=\"")
        .skip(1)
        .map(|r| &r[..r.find('"').unwrap()])
        .collect();
    let failed = rows.iter().filter(|r| **r == "fail").count();
    assert!(
        failed > 0 && rows[..failed].iter().all(|r| *r == "fail"),
        "{rows:?}"
    );
    let summary = &details[..details.find("</summary>").unwrap()];
    assert!(
        summary.contains(&format!("{failed} of {} checks fail", rows.len())),
        "{summary}"
    );
    let tiny = regex::Regex::new(r"\de-\d+ %").unwrap();
    assert!(
        !html.contains("× inside") && !tiny.is_match(&html),
        "{:?}",
        tiny.find(&html)
    );
    assert!(html.contains("Passes: the "));
}

/// A case whose checks all pass keeps its table folded.
#[test]
fn a_passing_case_folds_its_checks() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::disk_report(dir.path());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("<details class=\"checks\">\n<summary>"));
    assert!(!html.contains("<details class=\"checks\" open>"));
    assert!(html.contains(" of 41 checks pass; the closest to its tolerance, "));
}

#[test]
fn strings_from_case_files_are_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let out = render(dir.path());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        !html.contains("<script>"),
        "a case-file string reached the page unescaped"
    );
    assert!(html.contains("&lt;script&gt;alert(1)&lt;&#x2F;script&gt;") || html.contains("&lt;script&gt;"));
    assert!(!html.contains("<b>not bold</b>"));
    assert!(html.contains("test &amp; check"));
}

/// The disk of Ke & Bray's figures: per-metre units, typeset scripts, captions from the run.
#[test]
fn disk_figures_are_per_metre_typeset_and_captioned_from_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = common::disk_report(dir.path());
    let figures = out.join("figures/incline-disk-kebray1995");
    let mut texts = Vec::new();
    for entry in std::fs::read_dir(&figures).unwrap() {
        let path = entry.unwrap().path();
        let svg = std::fs::read_to_string(&path).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for t in doc.descendants().filter(|n| n.has_tag_name("text")) {
            let text: String = t.descendants().filter_map(|n| n.text()).collect();
            // A script mark left in a label: `_` or `^` right after a letter or digit.
            let raw = text
                .chars()
                .zip(text.chars().skip(1))
                .any(|(a, b)| a.is_alphanumeric() && (b == '_' || b == '^'));
            assert!(!raw, "{}: raw script in {text:?}", path.display());
            texts.push(text);
        }
    }
    assert!(
        texts.iter().any(|t| t.contains("torque (N m/m)")),
        "torque axis per metre"
    );
    assert!(
        texts.iter().any(|t| t.contains("normal force (N/m)")),
        "force axis per metre"
    );
    assert!(figures.join("torque-deviation.svg").is_file());
    let csv = std::fs::read_to_string(out.join("data/incline-disk-kebray1995/friction_5deg.csv")).unwrap();
    assert!(
        csv.starts_with("time [s],torque [N m/m],")
            && csv.lines().next().unwrap().contains("normal_force [N/m]")
    );
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let checks = results["cases"][0]["checks"].as_array().unwrap();
    assert!(checks
        .iter()
        .filter(|c| c["quantity"] == "torque_plateau")
        .all(|c| c["unit"] == "N m/m"));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    // Tables escape the slash.
    assert!(html.contains("<td>kg&#x2F;m</td>") && !html.contains("kg per m"));
    // The torque's caption measures the start-up instead of asserting one.
    assert!(!html.contains("within microseconds"));
    assert!(
        html.contains("stays within 1 % of its plateau from t ="),
        "torque caption"
    );
    // Symbols in captions are typeset, names are not.
    assert!(html.contains("φ<sub>L</sub>"));
}

/// A control character in a template is a TeX escape lost on its way in ("\v" of \varepsilon
/// became a vertical tab and the page read "arepsilon"); the case files' notes likewise.
#[test]
fn templates_and_case_files_hold_no_control_characters() {
    fn walk(dir: &Path, found: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, found);
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            for (n, line) in text.lines().enumerate() {
                if line.chars().any(|c| c.is_control() && c != '\t' && c != '\r') {
                    found.push(format!("{}:{}", path.display(), n + 1));
                }
            }
        }
    }
    let mut found = Vec::new();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    walk(&root.join("templates"), &mut found);
    walk(&root.join("cases"), &mut found);
    assert!(found.is_empty(), "control characters at {found:?}");
}
