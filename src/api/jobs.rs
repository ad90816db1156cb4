//! `/api/jobs`.
use super::{ApiError, AppState};
use axum::extract::{Path, State};
use axum::Json;
use serde_json::{json, Value};

/// `GET /api/jobs/{id}` → {"id", "state", "params", "derived", "progress", "result", "error", "sweeps", …}.
pub async fn get(State(s): State<AppState>, Path(id): Path<String>) -> Result<Json<Value>, ApiError> {
    let job = s.store.job(&id).await?.ok_or_else(|| ApiError::not_found("job", &id))?;
    let result = s.store.result(&id).await?;
    let sweeps = s.store.job_sweeps(&id).await?;
    Ok(Json(json!({
        "id": job.id,
        "state": job.state,
        "params": job.params,
        "derived": job.derived,
        "warnings": job.warnings,
        "progress": job.progress,
        "step": job.step,
        "strain": job.strain,
        "eta_so_far": job.eta_so_far,
        "attempt": job.attempt,
        "checkpoint_step": job.checkpoint_step,
        "cost": job.cost,
        "created_at": job.created_at,
        "started_at": job.started_at,
        "finished_at": job.finished_at,
        "result": result,
        "error": job.error,
        "sweeps": sweeps,
    })))
}
