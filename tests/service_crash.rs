//! Crash safety of the service with the real binary (issue "The sweep service, core"):
//! SIGKILL mid-job then restart on the same database; SIGTERM checkpoints and releases.
mod common;

use common::*;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

const ENV: [(&str, &str); 3] =
    [("RHEOSWEEP_CHECKPOINT_EVERY_S", "0.3"), ("RHEOSWEEP_PROGRESS_EVERY_S", "0.1"), ("RHEOSWEEP_LEASE_S", "120")];

fn one_job(url: &str, strain_end: f64) -> String {
    let (st, v) = post(url, "/api/sweeps", &json!({"name": "crash", "base": tiny_base(strain_end)}));
    assert_eq!(st, 201, "{v}");
    let sweep = get(url, &format!("/api/sweeps/{}", v["id"].as_str().unwrap())).1;
    sweep["jobs"][0].as_str().unwrap().to_string()
}

fn job(url: &str, id: &str) -> Value {
    get(url, &format!("/api/jobs/{id}")).1
}

#[test]
fn sigkill_mid_job_then_restart_resumes_from_the_checkpoint_and_finishes_once() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("crash.sqlite");
    let (mut child, url) = spawn_binary(&db, &ENV);
    let id = one_job(&url, 300.0);
    wait_until(Duration::from_secs(60), || {
        let j = job(&url, &id);
        j["checkpoint_step"].as_i64().unwrap_or(0) > 0 && j["progress"].as_f64().unwrap() > 0.2
    });
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    // Restart on the same database. The lease (120 s) has not expired, but the owner's process
    // is gone, so the job is re-queued at start.
    let (mut child, url) = spawn_binary(&db, &ENV);
    let checkpoint = job(&url, &id)["checkpoint_step"].as_i64().unwrap();
    assert!(checkpoint > 0);
    let t = Instant::now();
    loop {
        let j = job(&url, &id);
        if j["state"] == "running" {
            // Progress reported after the restart continues from the checkpoint, not from zero.
            assert!(j["step"].as_i64().unwrap() >= checkpoint, "step {} < checkpoint {checkpoint}", j["step"]);
        }
        if j["state"] == "succeeded" {
            assert_eq!(j["attempt"], 2, "claimed once before and once after the crash");
            assert!(j["result"]["eta"].as_f64().unwrap().is_finite());
            assert!(j["checkpoint_step"].is_null(), "the checkpoint is deleted once the job succeeds");
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(90), "job did not finish: {j}");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn sigterm_checkpoints_releases_the_job_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("term.sqlite");
    let (mut child, url) = spawn_binary(&db, &ENV);
    let id = one_job(&url, 3000.0);
    wait_until(Duration::from_secs(30), || job(&url, &id)["progress"].as_f64().unwrap() > 0.02);
    // SAFETY: signalling our own child process.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "server did not exit on SIGTERM");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "exit status {status}");
    // Look at the database through a server with no workers.
    let (mut child, url) = spawn_binary(&db, &[("RHEOSWEEP_WORKERS", "0")]);
    let j = job(&url, &id);
    assert_eq!(j["state"], "queued", "released: {j}");
    assert!(j["checkpoint_step"].as_i64().unwrap() > 0, "checkpointed at shutdown: {j}");
    child.kill().unwrap();
    child.wait().unwrap();
}
