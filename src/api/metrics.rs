//! `GET /metrics`: Prometheus text exposition.
use super::{ApiError, AppState};
use crate::queue::JobState;
use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use std::fmt::Write;

/// Jobs by state, queue depth, lattice updates (total and per second), HTTP responses by status.
pub async fn get(State(s): State<AppState>) -> Result<impl IntoResponse, ApiError> {
    let c = s.store.global_counts().await?;
    let mut o = String::new();
    o.push_str("# HELP rheosweep_jobs Jobs by state.\n# TYPE rheosweep_jobs gauge\n");
    for st in JobState::ALL {
        let n = match st {
            JobState::Queued => c.queued,
            JobState::Running => c.running,
            JobState::Succeeded => c.succeeded,
            JobState::Failed => c.failed,
            JobState::Cancelled => c.cancelled,
        };
        let _ = writeln!(o, "rheosweep_jobs{{state=\"{}\"}} {n}", st.as_str());
    }
    let _ = writeln!(o, "# HELP rheosweep_queue_depth Jobs waiting for a worker.\n# TYPE rheosweep_queue_depth gauge\nrheosweep_queue_depth {}", c.queued);
    let _ = writeln!(
        o,
        "# HELP rheosweep_lattice_updates_total Lattice node updates by this process's workers.\n# TYPE rheosweep_lattice_updates_total counter\nrheosweep_lattice_updates_total {}",
        s.metrics.updates()
    );
    let _ = writeln!(
        o,
        "# HELP rheosweep_lattice_updates_per_second Lattice updates per second since the previous scrape.\n# TYPE rheosweep_lattice_updates_per_second gauge\nrheosweep_lattice_updates_per_second {}",
        s.metrics.updates_rate()
    );
    o.push_str("# HELP rheosweep_http_responses_total HTTP responses by status.\n# TYPE rheosweep_http_responses_total counter\n");
    for (status, n) in s.metrics.responses() {
        let _ = writeln!(o, "rheosweep_http_responses_total{{status=\"{status}\"}} {n}");
    }
    Ok(([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], o))
}
