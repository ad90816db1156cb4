//! Job states and who moves them (DESIGN.md §5). The enum mirrors the `job_state` CHECK of
//! migrations/{sqlite,postgres}/0001_init.sql.
//!
//! ```text
//! queued ──claim──▶ running ──▶ succeeded | failed | cancelled
//!   ▲                  │
//!   └── lease expired ─┘        failed | cancelled ──retry──▶ queued      queued ──cancel──▶ cancelled
//! ```
use serde::{Deserialize, Serialize};

/// State of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    /// Waiting for a worker. In: submission, retry, an expired lease (reaper), a worker
    /// releasing at shutdown. Out: claim (→ running), cancel (→ cancelled).
    Queued,
    /// Owned by a worker under a lease. Out: its owner's fenced finish (→ succeeded / failed),
    /// cancel (→ cancelled), lease expiry (→ queued).
    Running,
    /// Has exactly one result. Terminal (cached for later sweeps).
    Succeeded,
    /// Ended with an error (including `unstable`). Out: retry or resubmission (→ queued).
    Failed,
    /// Cancelled by its sweeps. Out: retry or resubmission (→ queued).
    Cancelled,
}

impl JobState {
    /// All states, in display order.
    pub const ALL: [JobState; 5] =
        [JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed, JobState::Cancelled];

    /// The SQL value.
    pub fn as_str(&self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// Parses the SQL value.
    pub fn parse(s: &str) -> Option<Self> {
        JobState::ALL.into_iter().find(|j| j.as_str() == s)
    }

    /// Whether no worker will touch it again without a retry.
    pub fn is_terminal(&self) -> bool {
        matches!(self, JobState::Succeeded | JobState::Failed | JobState::Cancelled)
    }
}

/// Counts of a sweep's jobs by state.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Waiting.
    pub queued: u64,
    /// Being computed.
    pub running: u64,
    /// Done.
    pub succeeded: u64,
    /// Ended with an error.
    pub failed: u64,
    /// Cancelled.
    pub cancelled: u64,
}

impl Counts {
    /// Adds `n` jobs in `state`.
    pub fn add(&mut self, state: JobState, n: u64) {
        match state {
            JobState::Queued => self.queued += n,
            JobState::Running => self.running += n,
            JobState::Succeeded => self.succeeded += n,
            JobState::Failed => self.failed += n,
            JobState::Cancelled => self.cancelled += n,
        }
    }

    /// Total.
    pub fn total(&self) -> u64 {
        self.queued + self.running + self.succeeded + self.failed + self.cancelled
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_match_the_sql_check_constraint() {
        let sql = include_str!("../../migrations/sqlite/0001_init.sql");
        let check = sql.split("CONSTRAINT job_state CHECK (state IN (").nth(1).unwrap().split("))").next().unwrap();
        let listed: Vec<&str> = check.split(',').map(|s| s.trim().trim_matches('\'')).collect();
        let ours: Vec<&str> = JobState::ALL.iter().map(|s| s.as_str()).collect();
        assert_eq!(listed, ours);
        for s in JobState::ALL {
            assert_eq!(JobState::parse(s.as_str()), Some(s));
        }
    }
}
