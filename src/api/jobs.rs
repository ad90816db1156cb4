//! `/api/jobs`: one job, its time series, its snapshots.
use super::schema::{ErrorBody, JobView, OutlineBody, SeriesBody, SnapshotBody};
use super::{ApiError, AppState};
use crate::input::{Fault, FieldError};
use axum::extract::{Path, Query, State};
use axum::Json;
use serde::Deserialize;
use serde_json::{Map, Value};

/// A job: state, parameters, lattice values, progress, result or error.
#[utoipa::path(get, path = "/api/jobs/{id}", params(("id" = String, Path, description = "job id")),
    responses((status = 200, body = JobView), (status = 404, body = ErrorBody)))]
pub async fn get(State(s): State<AppState>, Path(id): Path<String>) -> Result<Json<JobView>, ApiError> {
    let job = s.store.job(&id).await?.ok_or_else(|| ApiError::not_found("job", &id))?;
    let result = s.store.result(&id).await?;
    let sweeps = s.store.job_sweeps(&id).await?;
    Ok(Json(JobView {
        id: job.id,
        state: job.state.as_str().to_string(),
        params: job.params,
        derived: job.derived,
        warnings: serde_json::from_value(job.warnings).unwrap_or_default(),
        progress: job.progress,
        step: job.step,
        strain: job.strain,
        eta_so_far: job.eta_so_far,
        attempt: job.attempt,
        owner: job.owner,
        checkpoint_step: job.checkpoint_step,
        cost: job.cost,
        created_at: job.created_at,
        started_at: job.started_at,
        finished_at: job.finished_at,
        result,
        error: job.error,
        sweeps,
    }))
}

/// The time series of a finished job.
#[utoipa::path(get, path = "/api/jobs/{id}/series", params(("id" = String, Path, description = "job id")),
    responses((status = 200, body = SeriesBody), (status = 404, body = ErrorBody)))]
pub async fn series(State(s): State<AppState>, Path(id): Path<String>) -> Result<Json<SeriesBody>, ApiError> {
    s.store.job(&id).await?.ok_or_else(|| ApiError::not_found("job", &id))?;
    let v = s.store.series(&id).await?.ok_or_else(|| {
        ApiError::new(
            axum::http::StatusCode::NOT_FOUND,
            "not_found",
            format!("job {id:?} has no series yet (not succeeded)"),
        )
    })?;
    serde_json::from_value(v).map(Json).map_err(super::internal)
}

/// Query of the snapshot.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct SnapshotQuery {
    /// The snapshot nearest this strain (default: the final state).
    pub strain: Option<f64>,
    /// Comma-separated fields to include: pressure, velocity (default none).
    pub fields: Option<String>,
}

/// A snapshot: membranes, and the requested fields.
#[utoipa::path(get, path = "/api/jobs/{id}/snapshot", params(("id" = String, Path, description = "job id"), SnapshotQuery),
    responses((status = 200, body = SnapshotBody), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn snapshot(
    State(s): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<SnapshotQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<SnapshotBody>, ApiError> {
    let q = query.map_err(|e| ApiError::fields(vec![FieldError::new("strain", e.body_text(), Fault::Malformed)]))?;
    let wanted: Vec<String> =
        q.fields.as_deref().unwrap_or("").split(',').map(|f| f.trim().to_string()).filter(|f| !f.is_empty()).collect();
    if let Some(bad) = wanted.iter().find(|f| *f != "pressure" && *f != "velocity") {
        return Err(ApiError::fields(vec![FieldError::new(
            "fields",
            format!("unknown field {bad:?} (known: pressure, velocity)"),
            Fault::Invalid,
        )]));
    }
    if let Some(st) = q.strain {
        if !st.is_finite() {
            return Err(ApiError::fields(vec![FieldError::new("strain", "must be a finite number", Fault::Invalid)]));
        }
    }
    s.store.job(&id).await?.ok_or_else(|| ApiError::not_found("job", &id))?;
    let index = s.store.snapshot_index(&id).await?;
    let chosen = match q.strain {
        None => index.last().map(|x| x.0),
        Some(t) => index.iter().min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs())).map(|x| x.0),
    }
    .ok_or_else(|| {
        ApiError::new(axum::http::StatusCode::NOT_FOUND, "not_found", format!("job {id:?} has no snapshots yet"))
    })?;
    let snap = s.store.snapshot(&id, chosen).await?.unwrap_or(Value::Null);
    let mut fields = Map::new();
    if let Some(f) = snap.get("fields").and_then(|f| f.as_object()) {
        for w in &wanted {
            if let Some(v) = f.get(w) {
                fields.insert(w.clone(), v.clone());
            }
        }
    }
    let outlines: Vec<OutlineBody> = serde_json::from_value(snap["vesicles"].clone()).unwrap_or_default();
    Ok(Json(SnapshotBody {
        strain: snap["strain"].as_f64().unwrap_or(0.0),
        step: snap["step"].as_u64().unwrap_or(0),
        lx: snap["lx"].as_u64().unwrap_or(0) as usize,
        ly: snap["ly"].as_u64().unwrap_or(0) as usize,
        vesicles: outlines,
        fields: Value::Object(fields),
        available: index.iter().map(|x| x.1).collect(),
    }))
}
