//! `junit.xml`: the results as JUnit, for CI readers (GitHub Actions, GitLab). One testsuite per
//! case, one testcase per check; a case that produced no result is one errored testcase.

use std::collections::BTreeMap;
use std::time::Duration;

use quick_junit::{NonSuccessKind, Property, Report, TestCase, TestCaseStatus, TestSuite};

use crate::check::{Check, ToleranceKind};
use crate::results::{Results, Status};

/// A check's testcase name: its quantity and the parameters that tell it from the others.
pub fn check_name(check: &Check) -> String {
    name_of(&check.quantity, &check.params)
}

/// `quantity [key=value, ...]`.
pub fn name_of(quantity: &str, params: &crate::outcome::Params) -> String {
    if params.is_empty() {
        return quantity.to_string();
    }
    let params: Vec<String> = params
        .iter()
        .map(|(k, v)| match v {
            serde_json::Value::String(s) => format!("{k}={s}"),
            other => format!("{k}={other}"),
        })
        .collect();
    format!("{quantity} [{}]", params.join(", "))
}

/// The numbers of a check, as one line.
pub fn check_numbers(check: &Check) -> String {
    let kind = match check.tolerance_kind {
        ToleranceKind::Relative => "relative",
        ToleranceKind::Absolute => "absolute",
    };
    let rel = check
        .rel_error
        .map_or_else(|| "n/a".to_string(), |r| format!("{r:e}"));
    format!(
        "simulated {:e} {unit}, analytic {:e} {unit}, absolute error {:e}, relative error {rel}, \
         tolerance {:e} ({kind})",
        check.simulated,
        check.analytic,
        check.abs_error,
        check.tolerance,
        unit = check.unit
    )
}

/// Renders `results` as JUnit XML; `seconds` is each case's wall time, by id.
pub fn render(results: &Results, seconds: &BTreeMap<String, f64>) -> Result<String, String> {
    let mut report = Report::new("demverify");
    for case in &results.cases {
        let mut suite = TestSuite::new(case.id.as_str());
        let time = Duration::from_secs_f64(seconds.get(&case.id).copied().unwrap_or(0.0).max(0.0));
        suite.set_time(time);
        suite.add_property(Property::new(
            "tool",
            format!("{} {}", results.tool.name, results.tool.version),
        ));
        suite.add_property(Property::new("tool_commit", results.tool.commit));
        suite.add_property(Property::new("case_file", case.file.as_str()));
        suite.add_property(Property::new("case_sha256", case.sha256.as_str()));
        if let Some(code) = &results.code {
            suite.add_property(Property::new("code", code.label()));
        }
        let figures = format!("figures/{}/", case.id);
        if case.status == Status::Error {
            let mut status = TestCaseStatus::non_success(NonSuccessKind::Error);
            let why = case.error.clone().unwrap_or_default();
            status.set_message(why.as_str());
            status.set_description(why.as_str());
            let mut test = TestCase::new("run", status);
            test.set_classname(case.id.as_str());
            test.extra.insert("file".into(), case.file.as_str().into());
            test.set_time(time);
            suite.add_test_case(test);
        }
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        for check in &case.checks {
            let mut name = check_name(check);
            let n = seen.entry(name.clone()).or_insert(0);
            *n += 1;
            if *n > 1 {
                name = format!("{name} #{n}");
            }
            let numbers = check_numbers(check);
            let status = if check.passed {
                TestCaseStatus::success()
            } else {
                let mut status = TestCaseStatus::non_success(NonSuccessKind::Failure);
                status.set_message(format!("{}: {numbers}", check.quantity));
                status.set_type("outside tolerance");
                status.set_description(format!("{numbers}\nbasis: {}", check.basis));
                status
            };
            let mut test = TestCase::new(name, status);
            test.set_classname(case.id.as_str());
            test.extra.insert("file".into(), case.file.as_str().into());
            test.set_time(Duration::ZERO);
            test.set_system_out(format!(
                "{numbers}\nfigures: {figures} (report: index.html#{})",
                case.id
            ));
            suite.add_test_case(test);
        }
        report.add_test_suite(suite);
    }
    report.to_string().map_err(|e| e.to_string())
}
