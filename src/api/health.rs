//! `GET /health`.
use super::schema::Health;
use super::AppState;
use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;

/// Liveness and database check.
#[utoipa::path(get, path = "/health", responses((status = 200, body = Health), (status = 503, body = Health)))]
pub async fn get(State(s): State<AppState>) -> (StatusCode, Json<Health>) {
    if s.store.healthy().await {
        (StatusCode::OK, Json(Health { status: "ok".into(), db: "ok".into() }))
    } else {
        (StatusCode::SERVICE_UNAVAILABLE, Json(Health { status: "degraded".into(), db: "error".into() }))
    }
}
