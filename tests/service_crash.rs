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
    let db = fresh_database(dir.path(), "crash");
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
    let db = fresh_database(dir.path(), "term");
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

/// Issue "Robustness", crash safety: a sweep of three jobs, the server SIGKILLed six times at
/// pseudo-random moments (0.2–1.2 s after each start, a fixed seed) and restarted on the same
/// database each time. Every job must end succeeded with its one result, and that result and
/// its series must equal, bit for bit, an uninterrupted in-process run of the same parameters
/// (DESIGN.md §4: checkpoint + resume is bit-identical).
#[test]
fn six_sigkills_at_random_moments_leave_every_job_succeeded_and_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let db = fresh_database(dir.path(), "kills");
    let (mut child, mut url) = spawn_binary(&db, &ENV);
    let (st, v) = post(
        &url,
        "/api/sweeps",
        // Long enough to outlast six kills with a margin: at strain 150 a fast host finished
        // the sweep after four (CI, eleventh session), and at 300 so did a faster one with a
        // faster coupled step (about 800 MLUPS in f32, twenty-first session).
        &json!({"name": "kills", "base": tiny_base(600.0), "axes": {"lambda": [1.0, 4.0, 16.0]}}),
    );
    assert_eq!(st, 201, "{v}");
    let sweep_id = v["id"].as_str().unwrap().to_string();
    let ids: Vec<String> = get(&url, &format!("/api/sweeps/{sweep_id}")).1["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap().to_string())
        .collect();
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut kills = 0;
    let mut checkpointed_kills = 0;
    while kills < 6 {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let delay = 200 + (seed >> 33) % 1000;
        std::thread::sleep(Duration::from_millis(delay));
        let done = ids.iter().all(|id| job(&url, id)["state"] == "succeeded");
        if done {
            break;
        }
        if ids.iter().any(|id| job(&url, id)["checkpoint_step"].as_i64().unwrap_or(0) > 0) {
            checkpointed_kills += 1;
        }
        child.kill().unwrap();
        child.wait().unwrap();
        kills += 1;
        (child, url) = spawn_binary(&db, &ENV);
    }
    assert!(kills >= 5, "the sweep finished after {kills} kills; the jobs must be longer");
    assert!(checkpointed_kills >= 1, "at least one kill must hit a job with a checkpoint");
    wait_until(Duration::from_secs(120), || ids.iter().all(|id| job(&url, id)["state"] == "succeeded"));
    let attempts: i64 = ids.iter().map(|id| job(&url, id)["attempt"].as_i64().unwrap()).sum();
    assert!(attempts > ids.len() as i64, "some job must have been interrupted and claimed again ({attempts} claims)");
    for id in &ids {
        let j = job(&url, id);
        assert!(j["checkpoint_step"].is_null(), "{id}: checkpoint left behind");
        let params: vesicle_lbm::Params = serde_json::from_value(j["params"].clone()).unwrap();
        let reference = vesicle_lbm::Simulation::new(params).unwrap().run(&mut ()).unwrap();
        let r = &j["result"];
        for key in ["eta", "eta_star", "eta_stderr", "theta_mean", "area_drift", "free_layer"] {
            assert_eq!(
                r[key],
                serde_json::to_value(&reference.result).unwrap()[key],
                "{id} (Λ = {}): {key} differs from the uninterrupted run",
                j["params"]["lambda"]
            );
        }
        assert_eq!(r["steps"], reference.result.steps);
        let series = get(&url, &format!("/api/jobs/{id}/series")).1;
        assert_eq!(series["eta_star"], serde_json::to_value(&reference.series.eta_star).unwrap(), "{id}: series");
    }
    child.kill().unwrap();
    child.wait().unwrap();
}
