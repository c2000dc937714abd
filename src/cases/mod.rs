//! Verification cases: each builds its scene from a spec, runs it and states its checks.

pub mod fcc;
pub mod fcc_report;
pub mod incline;
pub mod incline_report;

use indicatif::ProgressBar;

use crate::check::Check;
use crate::outcome::Outcome;
use crate::spec::CaseSpec;

/// Steps a case will take, for the progress bar.
pub fn planned_steps(spec: &CaseSpec) -> u64 {
    match spec {
        CaseSpec::Incline(s) => s.steps() * s.friction_deg.len() as u64,
        CaseSpec::Fcc(s) => s.steps() * s.runs().len() as u64,
    }
}

/// Work and memory of a case before it runs, with `threads` runs at once.
pub fn plan(spec: &CaseSpec, threads: usize) -> crate::plan::Plan {
    match spec {
        CaseSpec::Incline(s) => s.plan(),
        CaseSpec::Fcc(s) => s.plan(threads),
    }
}

/// Runs a case on our engine.
pub fn run(spec: &CaseSpec, progress: &ProgressBar) -> anyhow::Result<Outcome> {
    match spec {
        CaseSpec::Incline(s) => Ok(incline::run(s, progress)?),
        CaseSpec::Fcc(s) => Ok(fcc::run(s, progress)?),
    }
}

/// What the report shows of a case.
pub fn present(spec: &CaseSpec, outcome: &Outcome, checks: &[Check]) -> crate::report::Presentation {
    match spec {
        CaseSpec::Incline(s) => incline_report::present(s, outcome, checks),
        CaseSpec::Fcc(s) => fcc_report::present(s, outcome, checks),
    }
}

/// Judges an outcome against the case's analytic solution.
pub fn judge(spec: &CaseSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    match spec {
        CaseSpec::Incline(s) => incline::judge(s, outcome),
        CaseSpec::Fcc(s) => fcc::judge(s, outcome),
    }
}
