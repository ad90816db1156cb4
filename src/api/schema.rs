//! Response bodies of the API, typed so that the OpenAPI document (utoipa) is generated from
//! the same definitions the handlers serialise. Core types (parameters, derived values,
//! results) appear as free-form objects: the core does not depend on utoipa.
use crate::queue::Counts;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use utoipa::ToSchema;

/// An error: `{"error", "message", "field"?, "errors"?}`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct ErrorBody {
    /// snake_case code (`invalid_parameters`, `malformed_request`, `not_found`, …).
    pub error: String,
    /// Human-readable message.
    pub message: String,
    /// The input at fault, when one is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Every field error, when there are several.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub errors: Option<Vec<FieldErrorBody>>,
}

/// One field error.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct FieldErrorBody {
    /// Dotted field path.
    pub field: String,
    /// Message.
    pub message: String,
}

/// A sweep submission.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepRequest {
    /// Display name.
    pub name: Option<String>,
    /// Parameters shared by every point (DESIGN.md §2 keys).
    #[schema(value_type = Object)]
    pub base: Option<Value>,
    /// Parameter → array of values; the points are their Cartesian product.
    #[schema(value_type = Object)]
    pub axes: Option<Value>,
    /// Queue priority, higher first (default 0).
    pub priority: Option<i64>,
    /// `draft`, `standard` or `paper`: the resolution of points that do not set `r0`.
    pub accuracy: Option<String>,
}

/// `GET /health`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok` or `degraded`.
    pub status: String,
    /// `ok` or `error`.
    pub db: String,
}

/// `POST /api/sweeps` → 201.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepCreated {
    /// Sweep id (UUID).
    pub id: String,
    /// Jobs in the sweep.
    pub jobs: usize,
    /// Points already done or under way for another sweep.
    pub cached: usize,
    /// Warnings of the points (deduplicated).
    pub warnings: Vec<String>,
}

/// One point of a dry run.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct DryRunPoint {
    /// Canonical parameters.
    #[schema(value_type = Object)]
    pub params: Value,
    /// Lattice values.
    #[schema(value_type = Object)]
    pub derived: Value,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// `POST /api/sweeps?dry_run=true` → 200 (nothing stored).
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct DryRun {
    /// Jobs the submission would have.
    pub jobs: usize,
    /// Of which already done or under way.
    pub cached: usize,
    /// Every point.
    pub points: Vec<DryRunPoint>,
    /// CPU seconds of the points not cached, at the measured speed.
    pub estimated_cpu_seconds: f64,
}

/// Counts of jobs by state.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct CountsBody {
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

impl From<Counts> for CountsBody {
    fn from(c: Counts) -> Self {
        CountsBody {
            queued: c.queued,
            running: c.running,
            succeeded: c.succeeded,
            failed: c.failed,
            cancelled: c.cancelled,
        }
    }
}

/// A sweep in the list.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepSummary {
    /// Id.
    pub id: String,
    /// Name.
    pub name: String,
    /// RFC 3339.
    pub created_at: String,
    /// Jobs by state.
    pub counts: CountsBody,
    /// Fraction done in [0, 1].
    pub progress: f64,
}

/// `GET /api/sweeps`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepList {
    /// This page, newest first.
    pub sweeps: Vec<SweepSummary>,
    /// All sweeps.
    pub total: u64,
}

/// `GET /api/sweeps/{id}`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepView {
    /// Id.
    pub id: String,
    /// Name.
    pub name: String,
    /// RFC 3339.
    pub created_at: String,
    /// Base parameters as submitted.
    #[schema(value_type = Object)]
    pub base: Value,
    /// Axes as submitted.
    #[schema(value_type = Object)]
    pub axes: Value,
    /// Accuracy preset.
    pub accuracy: Option<String>,
    /// Priority.
    pub priority: i64,
    /// Cancelled (until retried).
    pub cancelled: bool,
    /// Jobs by state.
    pub counts: CountsBody,
    /// Fraction done in [0, 1].
    pub progress: f64,
    /// Job ids in point order.
    pub jobs: Vec<String>,
}

/// `POST /api/sweeps/{id}/cancel` and `/retry`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SweepCounts {
    /// Sweep id.
    pub id: String,
    /// Jobs by state afterwards.
    pub counts: CountsBody,
}

/// `DELETE /api/sweeps/{id}`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct Deleted {
    /// Sweep id.
    pub id: String,
    /// Always true.
    pub deleted: bool,
    /// Jobs removed with it (those no other sweep uses).
    pub jobs_deleted: u64,
}

/// `GET /api/jobs/{id}`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct JobView {
    /// Id (UUID v5 of the identity).
    pub id: String,
    /// queued | running | succeeded | failed | cancelled.
    pub state: String,
    /// Canonical parameters.
    #[schema(value_type = Object)]
    pub params: Value,
    /// Lattice values.
    #[schema(value_type = Object)]
    pub derived: Value,
    /// Warnings.
    pub warnings: Vec<String>,
    /// Fraction done in [0, 1].
    pub progress: f64,
    /// Steps done.
    pub step: i64,
    /// Strain reached.
    pub strain: f64,
    /// Mean η over the window so far.
    pub eta_so_far: Option<f64>,
    /// Claims so far.
    pub attempt: i64,
    /// The worker running the job (`host:pid:nonce:wN`), while it runs.
    pub owner: Option<String>,
    /// Step of the stored checkpoint.
    pub checkpoint_step: Option<i64>,
    /// Lattice updates of the whole run.
    pub cost: f64,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339.
    pub started_at: Option<String>,
    /// RFC 3339.
    pub finished_at: Option<String>,
    /// The result (DESIGN.md §4) once succeeded.
    #[schema(value_type = Option<Object>)]
    pub result: Option<Value>,
    /// `{"error", "reason", "step", "message"}` of a failed job.
    #[schema(value_type = Option<Object>)]
    pub error: Option<Value>,
    /// Sweeps that contain it.
    pub sweeps: Vec<String>,
}

/// `GET /api/jobs/{id}/series`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SeriesBody {
    /// Strain at each sample.
    pub strain: Vec<f64>,
    /// η*/η0 per sample.
    pub eta_star: Vec<f64>,
    /// η per sample (null without vesicles).
    pub eta: Option<Vec<f64>>,
    /// θ per sample, one value per vesicle (degrees).
    pub theta: Vec<Vec<f64>>,
}

/// A membrane outline.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct OutlineBody {
    /// x of the nodes.
    pub x: Vec<f64>,
    /// y of the nodes.
    pub y: Vec<f64>,
}

/// `GET /api/jobs/{id}/snapshot`.
#[derive(Debug, Serialize, Deserialize, ToSchema)]
pub struct SnapshotBody {
    /// Strain of the snapshot.
    pub strain: f64,
    /// Step.
    pub step: u64,
    /// Columns.
    pub lx: usize,
    /// Rows.
    pub ly: usize,
    /// Outlines.
    pub vesicles: Vec<OutlineBody>,
    /// Requested fields: `pressure` {nx, ny, data}, `velocity` {nx, ny, x, y}.
    #[schema(value_type = Object)]
    pub fields: Value,
    /// Strains of every stored snapshot of the job.
    pub available: Vec<f64>,
}
