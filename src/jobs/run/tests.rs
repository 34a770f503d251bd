//! The decisions of a run's end, without tokio: one line per case.

use std::time::Duration;

use super::*;

const RUNNING: Flags = Flags {
    user_cancel: false,
    timed_out: false,
    time_up: false,
};
const USER_CANCEL: Flags = Flags {
    user_cancel: true,
    timed_out: false,
    time_up: false,
};
const TIMED_OUT: Flags = Flags {
    user_cancel: false,
    timed_out: true,
    time_up: false,
};
const BOTH: Flags = Flags {
    user_cancel: true,
    timed_out: true,
    time_up: false,
};

/// The status an ending records (`None` for a requeue), and its problem's type and field.
fn check(worked: Worked, flags: Flags) -> (Option<JobStatus>, Option<(String, Option<String>)>) {
    match decide(worked, flags, Some(Duration::from_secs(90))) {
        Ending::Requeue => (None, None),
        Ending::Finish { status, problem } => (
            Some(status),
            problem.map(|problem| (problem.problem_type, problem.field)),
        ),
    }
}

fn problem(problem_type: &str, field: Option<&str>) -> Option<(String, Option<String>)> {
    Some((problem_type.to_owned(), field.map(str::to_owned)))
}

#[test]
fn a_completed_run_succeeds_whatever_its_flags() {
    for flags in [RUNNING, USER_CANCEL, TIMED_OUT, BOTH] {
        for stop in [
            StopReason::LowerBound,
            StopReason::TargetGap,
            StopReason::Generations,
        ] {
            let ending = check(Worked::Planned(stop), flags);
            assert_eq!(
                ending,
                (Some(JobStatus::Succeeded), None),
                "{stop:?} {flags:?}"
            );
        }
    }
}

#[test]
fn a_stopped_run_ends_by_who_stopped_it() {
    let stopped = Worked::Planned(StopReason::Cancelled);
    let timeout = problem(ProblemKind::JobTimeout.type_uri(), None);
    assert_eq!(
        check(stopped, USER_CANCEL),
        (Some(JobStatus::Cancelled), None)
    );
    assert_eq!(
        check(stopped, TIMED_OUT),
        (Some(JobStatus::Failed), timeout.clone())
    );
    assert_eq!(check(stopped, BOTH), (Some(JobStatus::Failed), timeout));
    // Neither a user nor the limit: a shutdown, and the job is queued again.
    assert_eq!(check(stopped, RUNNING), (None, None));
}

#[test]
fn a_run_stopped_by_its_time_limit_succeeds_unless_its_job_is_cancelled_or_timed_out() {
    let stopped = Worked::Planned(StopReason::Cancelled);
    let time_up = |flags: Flags| Flags {
        time_up: true,
        ..flags
    };
    assert_eq!(
        check(stopped, time_up(RUNNING)),
        (Some(JobStatus::Succeeded), None)
    );
    assert_eq!(
        check(stopped, time_up(USER_CANCEL)),
        (Some(JobStatus::Cancelled), None)
    );
    assert_eq!(
        check(stopped, time_up(TIMED_OUT)),
        (
            Some(JobStatus::Failed),
            problem(ProblemKind::JobTimeout.type_uri(), None)
        )
    );
}

#[test]
fn the_timeout_problem_names_the_limit() {
    let ending = decide(
        Worked::Planned(StopReason::Cancelled),
        TIMED_OUT,
        Some(Duration::from_secs(90)),
    );
    let Ending::Finish {
        problem: Some(problem),
        ..
    } = ending
    else {
        panic!("a timeout fails the job: {ending:?}");
    };
    assert_eq!(
        (problem.title.as_str(), problem.status),
        ("Job timed out", 500)
    );
    assert!(
        problem.detail.contains("1m 30s (--job-timeout)"),
        "{}",
        problem.detail
    );
}

#[test]
fn a_panicked_or_lost_run_fails() {
    for flags in [RUNNING, USER_CANCEL, TIMED_OUT] {
        let cases = [
            (
                Worked::Panicked,
                problem(ProblemKind::PlannerFailed.type_uri(), None),
            ),
            (
                Worked::Lost,
                problem(ProblemKind::Internal.type_uri(), None),
            ),
        ];
        for (worked, expected) in cases {
            assert_eq!(
                check(worked, flags),
                (Some(JobStatus::Failed), expected),
                "{worked:?}"
            );
        }
    }
}

#[test]
fn a_stored_request_is_read_back_or_fails_the_job() {
    let fields = |request: &str| {
        prepare(request)
            .map(|input| input.mission.n_uavs())
            .map_err(|problem| (problem.problem_type, problem.field, problem.pointer))
    };
    assert_eq!(fields(r#"{"map": {"name": "map1"}, "uavs": 2}"#), Ok(2));
    assert_eq!(
        fields(r#"{"map": {"name": "map1"}, "uavs": 0}"#),
        Err((
            ProblemKind::InvalidMission.type_uri().to_owned(),
            Some("uavs".to_owned()),
            Some("/uavs".to_owned())
        ))
    );
    assert_eq!(
        fields("{"),
        Err((ProblemKind::Internal.type_uri().to_owned(), None, None))
    );
}

#[test]
fn a_job_given_up_says_how_often_it_was_interrupted() {
    let problem = attempts_exhausted_problem(3);
    assert_eq!(
        problem.problem_type,
        ProblemKind::AttemptsExhausted.type_uri()
    );
    assert_eq!(problem.status, 500);
    assert!(
        problem.detail.contains("interrupted 3 times"),
        "{}",
        problem.detail
    );
}
