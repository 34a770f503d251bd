//! A job's identity and state: [`JobId`] (a UUID v7) and [`JobStatus`].
//!
//! No JSON here: the HTTP views of a status live in `http::views`.

use std::fmt;

use uuid::Uuid;

/// A job id: a UUID v7, so ids sort by creation time (the list's keyset order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub(crate) struct JobId(Uuid);

impl JobId {
    /// A fresh id; ids made by one process are strictly increasing.
    #[allow(clippy::new_without_default)]
    pub(crate) fn new() -> JobId {
        JobId(Uuid::now_v7())
    }

    /// Parses the hyphenated form; `None` for anything else.
    pub(crate) fn parse(text: &str) -> Option<JobId> {
        if text.len() != 36 {
            return None;
        }
        Uuid::try_parse(text).ok().map(JobId)
    }

    /// The opaque pagination cursor that lists jobs older than this one.
    pub(crate) fn cursor(self) -> String {
        format!("j{}", self.0.simple())
    }

    /// Reads a cursor made by [`JobId::cursor`]; `None` for anything else.
    pub(crate) fn from_cursor(cursor: &str) -> Option<JobId> {
        let hex = cursor.strip_prefix('j')?;
        if hex.len() != 32 {
            return None;
        }
        Uuid::try_parse(hex).ok().map(JobId)
    }
}

impl fmt::Display for JobId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0.hyphenated())
    }
}

/// The state of a job. `queued` → `running` → one of the three terminal states; a queued
/// job can also be cancelled directly, and a running one goes back to `queued` when a
/// shutdown or crash interrupts it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub(crate) const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    pub(crate) fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    pub(crate) fn parse(text: &str) -> Option<JobStatus> {
        JobStatus::ALL
            .into_iter()
            .find(|status| status.as_str() == text)
    }

    pub(crate) fn is_terminal(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_id_reads_back_from_its_text_and_its_cursor() {
        let id = JobId::new();
        assert_eq!(JobId::parse(&id.to_string()), Some(id));
        assert_eq!(JobId::from_cursor(&id.cursor()), Some(id));
        assert!(JobId::new() > id, "ids made later sort later");
        let simple = id.cursor()[1..].to_owned();
        for bad in ["", "not-a-uuid", simple.as_str(), "j1234"] {
            assert_eq!(JobId::parse(bad), None, "{bad:?}");
            assert_eq!(JobId::from_cursor(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn a_status_reads_back_from_its_name() {
        for status in JobStatus::ALL {
            assert_eq!(JobStatus::parse(status.as_str()), Some(status));
        }
        assert_eq!(JobStatus::parse("done"), None);
        let terminal: Vec<JobStatus> = JobStatus::ALL
            .into_iter()
            .filter(|status| status.is_terminal())
            .collect();
        assert_eq!(
            terminal,
            [
                JobStatus::Succeeded,
                JobStatus::Failed,
                JobStatus::Cancelled
            ]
        );
    }
}
