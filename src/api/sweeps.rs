//! `/api/sweeps`: submit, read, cancel, retry.
use super::{ApiError, AppState};
use crate::input::{Fault, FieldError};
use crate::sweep::{expand, parse_spec};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, StatusCode};
use axum::Json;
use serde_json::{json, Value};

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

/// `POST /api/sweeps` → 201 {"id", "jobs", "cached", "warnings"}.
pub async fn post(
    State(s): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    s.authorize(&headers)?;
    let value = json_body(body, s.cfg.max_body_bytes)?;
    let limits = s.limits();
    // Expansion validates every point (placement included): CPU work, off the async threads.
    let (spec, points) = tokio::task::spawn_blocking(move || {
        let spec = parse_spec(&value, &limits)?;
        let points = expand(&spec, &limits)?;
        Ok::<_, Vec<FieldError>>((spec, points))
    })
    .await
    .map_err(|e| {
        tracing::error!("expansion task: {e}");
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", "internal error")
    })?
    .map_err(ApiError::fields)?;
    let submitted = s.store.submit(&spec, &points).await?;
    s.wake.notify();
    let mut warnings: Vec<String> = Vec::new();
    for p in &points {
        for w in &p.warnings {
            if !warnings.contains(w) {
                warnings.push(w.clone());
            }
        }
    }
    tracing::info!(sweep = %submitted.id, jobs = submitted.jobs, cached = submitted.cached, "sweep submitted");
    Ok((
        StatusCode::CREATED,
        Json(json!({"id": submitted.id, "jobs": submitted.jobs, "cached": submitted.cached, "warnings": warnings})),
    ))
}

/// `GET /api/sweeps/{id}`.
pub async fn get(State(s): State<AppState>, Path(id): Path<String>) -> Result<Json<Value>, ApiError> {
    let sweep = s.store.sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    let counts = s.store.counts(&id).await?;
    let progress = s.store.progress(&id).await?;
    let jobs = s.store.sweep_jobs(&id).await?;
    Ok(Json(json!({
        "id": sweep.id,
        "name": sweep.name,
        "created_at": sweep.created_at,
        "base": sweep.base,
        "axes": sweep.axes,
        "accuracy": sweep.accuracy,
        "priority": sweep.priority,
        "cancelled": sweep.cancelled,
        "counts": counts,
        "progress": progress,
        "jobs": jobs,
    })))
}

/// `POST /api/sweeps/{id}/cancel` → {"id", "counts"}.
pub async fn cancel(
    State(s): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    s.authorize(&headers)?;
    let counts = s.store.cancel_sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    tracing::info!(sweep = %id, "sweep cancelled");
    Ok(Json(json!({"id": id, "counts": counts})))
}

/// `POST /api/sweeps/{id}/retry` → {"id", "counts"}.
pub async fn retry(
    State(s): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    s.authorize(&headers)?;
    let counts = s.store.retry_sweep(&id).await?.ok_or_else(|| ApiError::not_found("sweep", &id))?;
    s.wake.notify();
    Ok(Json(json!({"id": id, "counts": counts})))
}
