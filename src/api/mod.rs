//! The HTTP API (DESIGN.md §5): module = resource, fn = verb. Errors are always
//! `{"error": code, "message", "field"?, "errors"?}`; a 5xx never carries details (they go to
//! the log). The OpenAPI document is generated from the handlers' annotations and the typed
//! bodies of `schema`.
pub mod health;
pub mod jobs;
pub mod metrics;
pub mod schema;
pub mod sweeps;
pub mod web;

use crate::config::Config;
use crate::input::{Fault, FieldError};
use crate::metrics::Metrics;
use crate::store::{Store, StoreError};
use crate::sweep::Limits;
use crate::worker::Wake;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::json;
use std::sync::Arc;
use utoipa::OpenApi;

/// Shared state of the handlers.
#[derive(Clone)]
pub struct AppState {
    /// The database.
    pub store: Store,
    /// Effective configuration.
    pub cfg: Arc<Config>,
    /// Wakes idle workers after a submission.
    pub wake: Arc<Wake>,
    /// Process counters.
    pub metrics: Arc<Metrics>,
}

impl AppState {
    /// The sweep limits from the configuration.
    pub fn limits(&self) -> Limits {
        Limits { max_jobs_per_sweep: self.cfg.max_jobs_per_sweep, max_cells: self.cfg.max_cells }
    }

    /// Checks the bearer token of a mutating request (when the server has one).
    pub fn authorize(&self, headers: &HeaderMap) -> Result<(), ApiError> {
        let Some(token) = &self.cfg.api_token else { return Ok(()) };
        let given = headers.get("authorization").and_then(|v| v.to_str().ok()).and_then(|v| v.strip_prefix("Bearer "));
        match given {
            Some(g) if constant_time_eq(g.as_bytes(), token.as_bytes()) => Ok(()),
            _ => Err(ApiError::new(StatusCode::UNAUTHORIZED, "unauthorized", "missing or wrong bearer token")),
        }
    }
}

/// Compares two byte strings in time independent of where they differ.
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    let mut diff = (a.len() ^ b.len()) as u8;
    for i in 0..a.len().max(b.len()) {
        diff |= a.get(i).copied().unwrap_or(0) ^ b.get(i).copied().unwrap_or(0);
    }
    diff == 0
}

/// An error answer.
#[derive(Debug)]
pub struct ApiError {
    status: StatusCode,
    code: &'static str,
    message: String,
    field: Option<String>,
    errors: Vec<FieldError>,
}

impl ApiError {
    /// An error without a field.
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        ApiError { status, code, message: message.into(), field: None, errors: Vec::new() }
    }

    /// 404 for an unknown id.
    pub fn not_found(what: &str, id: &str) -> Self {
        let mut e = ApiError::new(StatusCode::NOT_FOUND, "not_found", format!("no {what} with id {id:?}"));
        e.field = Some("id".into());
        e
    }

    /// 400 (a malformed field) or 422 (an invalid value), from field errors.
    pub fn fields(errors: Vec<FieldError>) -> Self {
        let malformed = errors.iter().any(|e| e.fault == Fault::Malformed);
        let (status, code) = if malformed {
            (StatusCode::BAD_REQUEST, "malformed_request")
        } else {
            (StatusCode::UNPROCESSABLE_ENTITY, "invalid_parameters")
        };
        let first = errors.first().cloned();
        ApiError {
            status,
            code,
            message: first.as_ref().map_or_else(|| "invalid request".into(), |e| e.message.clone()),
            field: first.map(|e| e.field).filter(|f| !f.is_empty()),
            errors,
        }
    }
}

/// A 500 whose details go to the log only.
pub fn internal(e: impl std::fmt::Display) -> ApiError {
    tracing::error!("{e}");
    ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", "internal error")
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        internal(format!("store: {e}"))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut body = json!({"error": self.code, "message": self.message});
        if let Some(f) = &self.field {
            body["field"] = json!(f);
        }
        if self.errors.len() > 1 {
            body["errors"] =
                json!(self.errors.iter().map(|e| json!({"field": e.field, "message": e.message})).collect::<Vec<_>>());
        }
        (self.status, Json(body)).into_response()
    }
}

async fn not_found() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "not_found", "no such endpoint")
}

async fn count_status(State(m): State<Arc<Metrics>>, req: Request, next: Next) -> Response {
    let resp = next.run(req).await;
    m.count_response(resp.status().as_u16());
    resp
}

/// The OpenAPI document of this API.
#[derive(OpenApi)]
#[openapi(
    info(title = "rheosweep", description = "Parameter sweeps of 2D vesicle-suspension rheology (DESIGN.md §5)"),
    paths(
        health::get,
        sweeps::post,
        sweeps::list,
        sweeps::get,
        sweeps::delete,
        sweeps::cancel,
        sweeps::retry,
        sweeps::curve,
        jobs::get,
        jobs::series,
        jobs::snapshot
    ),
    components(schemas(
        schema::ErrorBody,
        schema::FieldErrorBody,
        schema::SweepRequest,
        schema::Health,
        schema::SweepCreated,
        schema::DryRun,
        schema::DryRunPoint,
        schema::CountsBody,
        schema::SweepSummary,
        schema::SweepList,
        schema::SweepView,
        schema::SweepCounts,
        schema::Deleted,
        schema::JobView,
        schema::SeriesBody,
        schema::OutlineBody,
        schema::SnapshotBody,
        crate::sweep::curve::Curve,
        crate::sweep::curve::CurveSeries,
        crate::sweep::curve::CurvePoint
    ))
)]
pub struct ApiDoc;

async fn openapi() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}

/// The application's routes.
pub fn router(state: AppState) -> Router {
    let limit = state.cfg.max_body_bytes;
    let metrics = state.metrics.clone();
    let mut r = Router::new();
    for (i, (path, _, _)) in web::FILES.iter().enumerate() {
        r = r.route(path, get(web::file(i)));
    }
    r.route("/health", get(health::get))
        .route("/metrics", get(metrics::get))
        .route("/api/openapi.json", get(openapi))
        .route("/api/sweeps", post(sweeps::post).get(sweeps::list))
        .route("/api/sweeps/{id}", get(sweeps::get).delete(sweeps::delete))
        .route("/api/sweeps/{id}/cancel", post(sweeps::cancel))
        .route("/api/sweeps/{id}/retry", post(sweeps::retry))
        .route("/api/sweeps/{id}/curve", get(sweeps::curve))
        .route("/api/jobs/{id}", get(jobs::get))
        .route("/api/jobs/{id}/series", get(jobs::series))
        .route("/api/jobs/{id}/snapshot", get(jobs::snapshot))
        .fallback(not_found)
        .layer(DefaultBodyLimit::max(limit))
        .layer(middleware::from_fn_with_state(metrics, count_status))
        .with_state(state)
}
