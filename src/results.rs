//! `results.json`: the machine-readable record of a run (schema `demverify.results/1`).

use serde::Serialize;

use crate::check::Check;
use crate::outcome::{Column, Outcome, Params, Scalar};

pub const SCHEMA: &str = "demverify.results/1";

#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub schema: &'static str,
    pub tool: Tool,
    pub generated_utc: String,
    /// The command that repeats this run from the root of a checkout of `tool.commit`.
    pub command: String,
    pub machine: Machine,
    pub verdict: Verdict,
    /// The code whose results were graded (`demverify grade`); absent for our own engine's runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub code: Option<crate::grade::CodeInfo>,
    pub cases: Vec<CaseResult>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Tool {
    pub name: &'static str,
    pub version: &'static str,
    /// Short git commit of the build, "unknown" outside a checkout.
    pub commit: &'static str,
    /// Whether tracked files differed from that commit when the binary was built (null: unknown).
    pub dirty: Option<bool>,
    /// `rustc --version` of the build.
    pub rustc: &'static str,
    pub target: &'static str,
    pub profile: &'static str,
}

impl Tool {
    pub fn this() -> Tool {
        Tool {
            name: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            commit: env!("DEMVERIFY_COMMIT"),
            dirty: match env!("DEMVERIFY_DIRTY") {
                "true" => Some(true),
                "false" => Some(false),
                _ => None,
            },
            rustc: env!("DEMVERIFY_RUSTC"),
            target: env!("DEMVERIFY_TARGET"),
            profile: env!("DEMVERIFY_PROFILE"),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Machine {
    pub cpu: String,
    pub cores: usize,
    pub threads_used: usize,
    /// What the pair loop runs with on this CPU: "avx512", "avx2" or "baseline".
    pub instruction_set: &'static str,
}

impl Machine {
    pub fn this(threads_used: usize) -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|info| {
                info.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split(':').nth(1))
                    .map(|s| s.trim().to_string())
            })
            .unwrap_or_else(|| std::env::consts::ARCH.to_string());
        Machine {
            cpu,
            cores: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
            threads_used,
            instruction_set: crate::engine::pairs::instruction_set(),
        }
    }
}

/// The run at a glance: "pass" only when every case produced a result and every check passed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Verdict {
    pub status: Status,
    pub cases: usize,
    pub cases_passed: usize,
    pub checks: usize,
    pub checks_passed: usize,
    pub checks_failed: usize,
    /// Cases that produced no result.
    pub errors: usize,
}

impl Verdict {
    pub fn of(cases: &[CaseResult]) -> Verdict {
        let checks: Vec<&Check> = cases.iter().flat_map(|c| &c.checks).collect();
        let cases_passed = cases.iter().filter(|c| c.status == Status::Pass).count();
        let checks_passed = checks.iter().filter(|c| c.passed).count();
        Verdict {
            status: if cases_passed == cases.len() {
                Status::Pass
            } else {
                Status::Fail
            },
            cases: cases.len(),
            cases_passed,
            checks: checks.len(),
            checks_passed,
            checks_failed: checks.len() - checks_passed,
            errors: cases.iter().filter(|c| c.status == Status::Error).count(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Pass,
    Fail,
    /// The case produced no result (an unstable run, say): nothing of it is judged or drawn.
    Error,
}

#[derive(Clone, Debug, Serialize)]
pub struct SeriesRef {
    pub params: Params,
    pub summary: Params,
    pub columns: Vec<Column>,
    /// Path relative to the output folder.
    pub file: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    pub id: String,
    pub kind: String,
    pub title: String,
    pub reference: String,
    pub file: String,
    pub sha256: String,
    pub status: Status,
    pub error: Option<String>,
    pub parameters: Params,
    pub checks: Vec<Check>,
    pub scalars: Vec<Scalar>,
    pub series: Vec<SeriesRef>,
    /// Whose series were judged, when not our engine's (`demverify grade`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub graded: Option<String>,
}

impl CaseResult {
    /// Path of a run's CSV inside the output folder.
    pub fn series_path(case_id: &str, label: &str) -> String {
        format!("data/{case_id}/{label}.csv")
    }

    pub fn from_outcome(head: CaseHead, outcome: &Outcome, checks: Vec<Check>) -> CaseResult {
        let status = if checks.iter().all(|c| c.passed) {
            Status::Pass
        } else {
            Status::Fail
        };
        let series = outcome
            .runs
            .iter()
            .map(|run| SeriesRef {
                params: run.params.clone(),
                summary: run.summary.clone(),
                columns: run.series.columns.clone(),
                file: Self::series_path(&head.id, &run.label),
            })
            .collect();
        CaseResult {
            id: head.id,
            kind: head.kind,
            title: head.title,
            reference: head.reference,
            file: head.file,
            sha256: head.sha256,
            status,
            error: None,
            parameters: outcome.parameters.clone(),
            checks,
            scalars: outcome.scalars.clone(),
            series,
            graded: None,
        }
    }

    pub fn from_error(head: CaseHead, error: String) -> CaseResult {
        CaseResult {
            id: head.id,
            kind: head.kind,
            title: head.title,
            reference: head.reference,
            file: head.file,
            sha256: head.sha256,
            status: Status::Error,
            error: Some(error),
            parameters: Params::new(),
            checks: Vec::new(),
            scalars: Vec::new(),
            series: Vec::new(),
            graded: None,
        }
    }
}

/// What identifies a case in the results, from its file.
#[derive(Clone, Debug)]
pub struct CaseHead {
    pub id: String,
    pub kind: String,
    pub title: String,
    pub reference: String,
    pub file: String,
    pub sha256: String,
}

/// Current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    jiff::Timestamp::now().strftime("%Y-%m-%dT%H:%M:%SZ").to_string()
}
