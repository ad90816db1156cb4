//! Load (issue "Robustness"): while a sweep runs on one worker, 50 clients poll the sweep's
//! status and curve for 30 s. Measures latency percentiles, errors, and the simulation
//! throughput with and without the load (steps per second of the running jobs, read from the
//! API), in one run. Long and machine-dependent, so `#[ignore]`:
//! `cargo test --release --test service_load -- --ignored --nocapture` (docs/reliability.md).
mod common;

use common::*;
use serde_json::json;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Steps done by all jobs of the sweep, as the API reports them.
fn steps_done(url: &str, ids: &[String]) -> i64 {
    ids.iter().map(|id| get(url, &format!("/api/jobs/{id}")).1["step"].as_i64().unwrap_or(0)).sum()
}

fn rate(url: &str, ids: &[String], over: Duration) -> f64 {
    let (s0, t0) = (steps_done(url, ids), Instant::now());
    std::thread::sleep(over);
    (steps_done(url, ids) - s0) as f64 / t0.elapsed().as_secs_f64()
}

#[test]
#[ignore]
fn fifty_clients_polling_for_30_s_see_no_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, url) = spawn_binary(&fresh_database(dir.path(), "load"), &[("RHEOSWEEP_PROGRESS_EVERY_S", "0.2")]);
    // Jobs long enough to outlast the whole measurement (R0 = 10: ~20 s each on one core).
    let (st, v) = post(
        &url,
        "/api/sweeps",
        &json!({"name": "load", "base": {"r0": 10}, "axes": {"lambda": [1.0, 2.0, 4.0, 8.0, 16.0, 20.0, 3.0, 5.0]}}),
    );
    assert_eq!(st, 201, "{v}");
    let sweep = v["id"].as_str().unwrap().to_string();
    let ids: Vec<String> = get(&url, &format!("/api/sweeps/{sweep}")).1["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap().to_string())
        .collect();
    std::thread::sleep(Duration::from_secs(2));
    let quiet = rate(&url, &ids, Duration::from_secs(8));
    let stop = AtomicBool::new(false);
    let lat = Mutex::new(Vec::<f64>::new());
    let errors = AtomicUsize::new(0);
    let loaded = std::thread::scope(|s| {
        for c in 0..50 {
            let (url, sweep, stop, lat, errors) = (&url, &sweep, &stop, &lat, &errors);
            s.spawn(move || {
                let mut mine = Vec::new();
                let mut k = 0usize;
                while !stop.load(Ordering::Relaxed) {
                    let path = if (c + k).is_multiple_of(2) {
                        format!("/api/sweeps/{sweep}")
                    } else {
                        format!("/api/sweeps/{sweep}/curve?x=lambda&y=eta")
                    };
                    let t = Instant::now();
                    let (st, _) = get(url, &path);
                    mine.push(t.elapsed().as_secs_f64());
                    if st != 200 {
                        errors.fetch_add(1, Ordering::Relaxed);
                    }
                    k += 1;
                }
                lat.lock().unwrap().extend(mine);
            });
        }
        std::thread::sleep(Duration::from_secs(11));
        let r = rate(&url, &ids, Duration::from_secs(8));
        std::thread::sleep(Duration::from_secs(11));
        stop.store(true, Ordering::Relaxed);
        r
    });
    let after = rate(&url, &ids, Duration::from_secs(8));
    let mut l = lat.into_inner().unwrap();
    l.sort_by(f64::total_cmp);
    let q = |p: f64| l[((l.len() as f64 - 1.0) * p) as usize] * 1e3;
    println!(
        "load: {} requests in 30 s ({:.0}/s), {} errors; latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        l.len(),
        l.len() as f64 / 30.0,
        errors.load(Ordering::Relaxed),
        q(0.5),
        q(0.99),
        q(1.0)
    );
    println!(
        "throughput (steps/s): before {quiet:.0}, under load {loaded:.0} ({:.0} %), after {after:.0}",
        100.0 * loaded / quiet
    );
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(errors.load(Ordering::Relaxed), 0);
    assert!(l.len() > 1000, "the clients must actually have loaded the server");
}
