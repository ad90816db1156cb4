//! `GET /health`.
use super::AppState;
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde_json::{json, Value};

/// `{"status": "ok", "db": "ok"}`, or 503 when the database does not answer.
pub async fn get(State(s): State<AppState>) -> (StatusCode, Json<Value>) {
    if s.store.healthy().await {
        (StatusCode::OK, Json(json!({"status": "ok", "db": "ok"})))
    } else {
        (StatusCode::SERVICE_UNAVAILABLE, Json(json!({"status": "degraded", "db": "error"})))
    }
}
