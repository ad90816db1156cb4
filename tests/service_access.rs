//! Access control (DESIGN.md §5): loopback without a token; elsewhere a token is required, and
//! with a token every mutating endpoint wants `Authorization: Bearer <token>`.
mod common;

use common::*;
use serde_json::json;
use std::process::Command;
use std::sync::Arc;

#[test]
fn with_a_token_mutating_endpoints_require_it_and_reads_do_not() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = test_config(dir.path(), 0);
    cfg.api_token = Some("s3cret-token".into());
    let s = spawn_app_with(cfg, Arc::new(rheosweep::worker::SimulationRunner), Some(dir));
    let body = json!({"base": tiny_base(2.0)});
    let (st, e) = post(&s.url, "/api/sweeps", &body);
    assert_eq!(st, 401, "{e}");
    assert_eq!(e["error"], "unauthorized");
    let agent: ureq::Agent = ureq::Agent::config_builder().http_status_as_error(false).build().into();
    let wrong = agent
        .post(format!("{}/api/sweeps", s.url))
        .header("authorization", "Bearer s3cret-tokeX")
        .send(body.to_string())
        .unwrap();
    assert_eq!(wrong.status().as_u16(), 401);
    let mut ok = agent
        .post(format!("{}/api/sweeps", s.url))
        .header("authorization", "Bearer s3cret-token")
        .send(body.to_string())
        .unwrap();
    assert_eq!(ok.status().as_u16(), 201);
    let id = ok.body_mut().read_json::<serde_json::Value>().unwrap()["id"].as_str().unwrap().to_string();
    // Reads stay open; cancel, retry and delete are mutations.
    assert_eq!(get(&s.url, &format!("/api/sweeps/{id}")).0, 200);
    assert_eq!(post(&s.url, &format!("/api/sweeps/{id}/cancel"), &json!({})).0, 401);
    assert_eq!(post(&s.url, &format!("/api/sweeps/{id}/retry"), &json!({})).0, 401);
    assert_eq!(agent.delete(format!("{}/api/sweeps/{id}", s.url)).call().unwrap().status().as_u16(), 401);
}

#[test]
fn binding_off_loopback_without_a_token_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["serve", "--bind", "0.0.0.0:0", "--workers", "0", "--database"])
        .arg(format!("sqlite://{}", dir.path().join("x.sqlite").display()))
        .env_remove("RHEOSWEEP_API_TOKEN")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("RHEOSWEEP_API_TOKEN"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_health_command_checks_a_running_server() {
    let s = spawn_app(0);
    let ok = Command::new(env!("CARGO_BIN_EXE_rheosweep")).args(["health", "--server", &s.url]).output().unwrap();
    assert!(ok.status.success());
    assert!(String::from_utf8_lossy(&ok.stdout).contains("\"db\":\"ok\""));
    let down = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["health", "--server", "http://127.0.0.1:9"])
        .output()
        .unwrap();
    assert!(!down.status.success());
}

#[test]
fn token_comparison_is_exact() {
    use rheosweep::api::constant_time_eq;
    assert!(constant_time_eq(b"abc", b"abc"));
    assert!(!constant_time_eq(b"abc", b"abd"));
    assert!(!constant_time_eq(b"abc", b"abcd"));
    assert!(!constant_time_eq(b"", b"a"));
}
