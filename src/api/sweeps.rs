//! `/api/sweeps`: submit (or dry-run), list, read, delete, cancel, retry, curve.
use super::schema::{
    CountsBody, Deleted, DryRun, DryRunPoint, ErrorBody, SweepCounts, SweepCreated, SweepList, SweepRequest,
    SweepSummary, SweepView,
};
use super::{internal, ApiError, AppState};
use crate::input::{Fault, FieldError};
use crate::queue::JobState;
use crate::sweep::curve::{self, Curve, PointInput};
use crate::sweep::{coords_of, expand, parse_spec};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Deserialize;
use serde_json::Value;

/// Speed assumed for estimates before any job has finished (MLUPS of the scalar kernel).
const DEFAULT_MLUPS: f64 = 40.0;

/// Parses a JSON body, mapping a too-large body to 413 and bad JSON to 400.
pub fn json_body(body: Result<Bytes, BytesRejection>, limit: usize) -> Result<Value, ApiError> {
    let bytes = body.map_err(|r| {
        if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "payload_too_large",
                format!("the body exceeds the limit of {limit} bytes"),
            )
        } else {
            ApiError::new(StatusCode::BAD_REQUEST, "malformed_request", r.body_text())
        }
    })?;
    serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::fields(vec![FieldError::new("", format!("malformed JSON: {e}"), Fault::Malformed)]))
}

/// Query of `POST /api/sweeps`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct PostQuery {
    /// Validate and estimate only; store nothing.
    pub dry_run: Option<bool>,
}

/// Submit a sweep (or, with `dry_run=true`, validate it and estimate its cost).
#[utoipa::path(post, path = "/api/sweeps", request_body = SweepRequest, params(PostQuery),
    responses((status = 201, description = "stored", body = SweepCreated), (status = 200, description = "dry run", body = DryRun),
              (status = 400, body = ErrorBody), (status = 401, body = ErrorBody), (status = 413, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn post(
    State(s): State<AppState>,
    headers: HeaderMap,
    query: Result<Query<PostQuery>, axum::extract::rejection::QueryRejection>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    s.authorize(&headers)?;
    let dry_run = query
        .map_err(|e| ApiError::fields(vec![FieldError::new("dry_run", e.body_text(), Fault::Malformed)]))?
        .dry_run
        .unwrap_or(false);
    let value = json_body(body, s.cfg.max_body_bytes)?;
    let limits = s.limits();
    // Expansion validates every point (placement included): CPU work, off the async threads.
    let (spec, points) = tokio::task::spawn_blocking(move || {
        let spec = parse_spec(&value, &limits)?;
        let points = expand(&spec, &limits)?;
        Ok::<_, Vec<FieldError>>((spec, points))
    })
    .await
    .map_err(internal)?
    .map_err(ApiError::fields)?;
    if dry_run {
        let ids: Vec<String> = points.iter().map(|p| p.job_id.to_string()).collect();
        let states = s.store.states(&ids).await?;
        let cached =
            states.iter().filter(|st| matches!(st, JobState::Succeeded | JobState::Queued | JobState::Running)).count();
        let mlups = s.store.measured_mlups().await?.unwrap_or(DEFAULT_MLUPS);
        let mut known = std::collections::HashMap::new();
        for (id, st) in ids.iter().zip(&states) {
            known.insert(id.clone(), *st);
        }
        let cost: f64 = points
            .iter()
            .filter(|p| {
                !matches!(
                    known.get(&p.job_id.to_string()),
                    Some(JobState::Succeeded | JobState::Queued | JobState::Running)
                )
            })
            .map(|p| p.cost)
            .sum();
        let body = DryRun {
            jobs: points.len(),
            cached,
            points: points
                .iter()
                .map(|p| DryRunPoint {
                    params: serde_json::to_value(&p.params).unwrap_or(Value::Null),
                    derived: serde_json::to_value(&p.derived).unwrap_or(Value::Null),
                    warnings: p.warnings.clone(),
                })
                .collect(),
            estimated_cpu_seconds: cost / (mlups * 1e6),
        };
        return Ok((StatusCode::OK, Json(body)).into_response());
    }
    let submitted = s.store.submit(&spec, &points).await?;
    s.wake.notify();
    let mut warnings: Vec<String> = Vec::new();
    for w in points.iter().flat_map(|p| &p.warnings) {
        if !warnings.contains(w) {
            warnings.push(w.clone());
        }
    }
    tracing::info!(sweep = %submitted.id, jobs = submitted.jobs, cached = submitted.cached, "sweep submitted");
    let body = SweepCreated { id: submitted.id, jobs: submitted.jobs, cached: submitted.cached, warnings };
    Ok((StatusCode::CREATED, Json(body)).into_response())
}

/// Query of `GET /api/sweeps`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct ListQuery {
    /// Page size (1–500, default 50).
    pub limit: Option<i64>,
    /// Sweeps to skip (default 0).
    pub offset: Option<i64>,
}

/// List sweeps, newest first.
#[utoipa::path(get, path = "/api/sweeps", params(ListQuery),
    responses((status = 200, body = SweepList), (status = 400, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn list(
    State(s): State<AppState>,
    query: Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<SweepList>, ApiError> {
    let q = query.map_err(|e| ApiError::fields(vec![FieldError::new("limit", e.body_text(), Fault::Malformed)]))?;
    let limit = q.limit.unwrap_or(50);
    let offset = q.offset.unwrap_or(0);
    if !(1..=500).contains(&limit) {
        return Err(ApiError::fields(vec![FieldError::new(
            "limit",
            format!("must be in [1, 500], got {limit}"),
            Fault::Invalid,
        )]));
    }
    if offset < 0 {
        return Err(ApiError::fields(vec![FieldError::new(
            "offset",
            format!("must be ≥ 0, got {offset}"),
            Fault::Invalid,
        )]));
    }
    let (rows, total) = s.store.list_sweeps(limit, offset).await?;
    let mut sweeps = Vec::with_capacity(rows.len());
    for r in rows {
        let (counts, progress) = s.store.counts_and_progress(&r.id).await?;
        sweeps.push(SweepSummary { id: r.id, name: r.name, created_at: r.created_at, counts: counts.into(), progress });
    }
    Ok(Json(SweepList { sweeps, total }))
}

/// One sweep with its counts, progress and jobs.
#[utoipa::path(get, path = "/api/sweeps/{id}", params(("id" = String, Path, description = "sweep id")),
    responses((status = 200, body = SweepView), (status = 404, body = ErrorBody)))]
pub async fn get(State(s): State<AppState>, Path(id): Path<String>) -> Result<Json<SweepView>, ApiError> {
    let sweep = s.store.sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    let (counts, progress) = s.store.counts_and_progress(&id).await?;
    let counts = counts.into();
    let jobs = s.store.sweep_jobs(&id).await?;
    Ok(Json(SweepView {
        id: sweep.id,
        name: sweep.name,
        created_at: sweep.created_at,
        base: sweep.base,
        axes: sweep.axes,
        accuracy: sweep.accuracy,
        priority: sweep.priority,
        cancelled: sweep.cancelled,
        counts,
        progress,
        jobs,
    }))
}

/// Delete a sweep; jobs other sweeps use are kept.
#[utoipa::path(delete, path = "/api/sweeps/{id}", params(("id" = String, Path, description = "sweep id")),
    responses((status = 200, body = Deleted), (status = 401, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn delete(
    State(s): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<Json<Deleted>, ApiError> {
    s.authorize(&headers)?;
    let n = s.store.delete_sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    tracing::info!(sweep = %id, jobs_deleted = n, "sweep deleted");
    Ok(Json(Deleted { id, deleted: true, jobs_deleted: n }))
}

/// Cancel a sweep: its jobs that no other unfinished sweep needs.
#[utoipa::path(post, path = "/api/sweeps/{id}/cancel", params(("id" = String, Path, description = "sweep id")),
    responses((status = 200, body = SweepCounts), (status = 401, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn cancel(
    State(s): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<Json<SweepCounts>, ApiError> {
    s.authorize(&headers)?;
    let counts = s.store.cancel_sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    tracing::info!(sweep = %id, "sweep cancelled");
    Ok(Json(SweepCounts { id, counts: CountsBody::from(counts) }))
}

/// Queue a sweep's failed and cancelled jobs again.
#[utoipa::path(post, path = "/api/sweeps/{id}/retry", params(("id" = String, Path, description = "sweep id")),
    responses((status = 200, body = SweepCounts), (status = 401, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn retry(
    State(s): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<Json<SweepCounts>, ApiError> {
    s.authorize(&headers)?;
    let counts = s.store.retry_sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    s.wake.notify();
    Ok(Json(SweepCounts { id, counts: CountsBody::from(counts) }))
}

/// Query of the curve.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
pub struct CurveQuery {
    /// One of the sweep's numeric axes.
    pub x: String,
    /// eta | eta_star | theta_mean | free_layer | tumbling_fraction (default eta).
    pub y: Option<String>,
    /// `seed`: average replicate seeds.
    pub aggregate: Option<String>,
    /// `csv` for CSV instead of JSON.
    pub format: Option<String>,
}

/// A curve y(x) of the sweep, series grouped by the other axes.
#[utoipa::path(get, path = "/api/sweeps/{id}/curve", params(("id" = String, Path, description = "sweep id"), CurveQuery),
    responses((status = 200, body = Curve), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn curve(
    State(s): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<CurveQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let q = query.map_err(|e| ApiError::fields(vec![FieldError::new("x", e.body_text(), Fault::Malformed)]))?;
    let sweep = s.store.sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    let axes = sweep.axes.as_object().cloned().unwrap_or_default();
    let base = sweep.base.as_object().cloned().unwrap_or_default();
    let points: Vec<PointInput> = s
        .store
        .sweep_points(&id)
        .await?
        .into_iter()
        .map(|(index, job_id, state, result)| PointInput { coords: coords_of(&axes, index), state, result, job_id })
        .collect();
    let c = curve::build(&axes, &base, &points, &q.x, q.y.as_deref().unwrap_or("eta"), q.aggregate.as_deref())
        .map_err(|e| ApiError::fields(vec![FieldError::new(e.field, e.message, Fault::Invalid)]))?;
    match q.format.as_deref() {
        None | Some("json") => Ok(Json(c).into_response()),
        Some("csv") => Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], curve::to_csv(&c)).into_response()),
        Some(f) => Err(ApiError::fields(vec![FieldError::new(
            "format",
            format!("must be json or csv, got {f:?}"),
            Fault::Invalid,
        )])),
    }
}
