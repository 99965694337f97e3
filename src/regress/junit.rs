//! JUnit XML of a run, for the test views of CI systems (GitHub, GitLab, Jenkins,
//! Azure): one `<testsuite>` for the suite, one `<testcase>` per scene, a
//! `<failure>` for each scene that failed or has no golden, an `<error>` for each
//! that could not be run (JUnit's own distinction: the test did not get to its
//! assertion), with its line as the message and the numbers, notes and artifacts
//! as the text, and the device in
//! `<system-out>` and the suite's properties. Written with `quick-junit`, which
//! escapes everything and keeps the counts consistent.

use super::{CaseResult, RunReport, Status};
use quick_junit::{NonSuccessKind, Property, Report, TestCase, TestCaseStatus, TestSuite};

/// The JUnit XML document of `report`.
pub fn junit_xml(report: &RunReport) -> Result<String, quick_junit::SerializeError> {
    let suite_name = report
        .suite
        .file_name()
        .map_or_else(|| report.suite.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut suite = TestSuite::new(format!("bumpmap regress {}", report.suite.display()));
    suite.set_time(report.time);
    suite.add_property(Property::new("device", report.device.name.clone()));
    suite.add_property(Property::new("driver", report.device.driver()));
    suite.add_property(Property::new("api_version", report.device.api_version.clone()));
    if let Some(mode) = report.update {
        suite.add_property(Property::new("update", mode.name()));
    }
    let stopped = report.stopped.as_ref().map_or(String::new(), |why| format!("the rendering stopped: {why}\n"));
    suite.set_system_out(format!("device: {}\n{}\n{stopped}", report.device.describe(), report.summary()));
    for case in &report.cases {
        let status = match case.status {
            Status::Failed | Status::Missing => {
                let mut status = TestCaseStatus::non_success(NonSuccessKind::Failure);
                status.set_message(case.line());
                status.set_type(if case.status == Status::Missing { "missing golden" } else { "regression" });
                status.set_description(details(case));
                status
            }
            Status::Error => {
                let mut status = TestCaseStatus::non_success(NonSuccessKind::Error);
                status.set_message(case.line());
                status.set_type("could not run");
                status.set_description(details(case));
                status
            }
            Status::NotRun => {
                let mut status = TestCaseStatus::skipped();
                status.set_message(case.line());
                status.set_type("interrupted");
                status
            }
            Status::Passed | Status::Written(_) => TestCaseStatus::success(),
        };
        let mut test = TestCase::new(case.name.clone(), status);
        test.set_classname(format!("regress.{suite_name}"));
        test.set_time(case.time);
        test.set_system_out(format!("{}\n{}device: {}\n", case.line(), details(case), report.device.describe()));
        suite.add_test_case(test);
    }
    let mut junit = Report::new("bumpmap regress");
    junit.set_time(report.time);
    junit.add_test_suite(suite);
    junit.to_string()
}

/// The scene's files, numbers, notes and artifacts, a line each.
fn details(case: &CaseResult) -> String {
    let mut s = format!("scene: {}\ngolden: {}\n", case.scene_path.display(), case.golden_used());
    for error in &case.errors {
        s += &format!("error: {error}\n");
    }
    let t = &case.tolerance;
    s += &format!(
        "tolerance: threshold {}, max_mismatched {}, max_abs {}{}\n",
        t.threshold,
        t.max_mismatched,
        t.max_abs,
        t.ignore_mask.as_ref().map_or(String::new(), |m| format!(", ignore_mask {}", m.display()))
    );
    if let Some(c) = &case.comparison {
        s += &format!(
            "compared: {} mismatched of {} (allowed {}), {} anti-aliased excused, {} ignored; max |Δ| {} levels \
             within the threshold (allowed {}), {} over all pixels; mean |Δ| {:.4}\n",
            c.mismatched,
            c.compared,
            c.allowed_mismatched,
            c.anti_aliased,
            c.ignored,
            c.max_abs_matching,
            t.max_abs,
            c.max_abs,
            c.mean_abs
        );
    }
    if let Some(device) = &case.golden_device {
        s += &format!("golden made on: {device}\n");
    }
    for note in case.notes() {
        s += &format!("note: {note}\n");
    }
    for path in &case.artifacts {
        s += &format!("artifact: {}\n", path.display());
    }
    s
}
