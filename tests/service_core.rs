//! The sweep service core (issue "The sweep service, core"): real SQLite file, real HTTP.
mod common;

use common::*;
use serde_json::{json, Value};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use vesicle_lbm::{Checkpoint, CoreError, Outcome, Params};

fn submit(url: &str, body: &Value) -> Value {
    let (status, v) = post(url, "/api/sweeps", body);
    assert_eq!(status, 201, "{v}");
    v
}

fn job(url: &str, id: &str) -> Value {
    get(url, &format!("/api/jobs/{id}")).1
}

#[test]
fn a_small_sweep_runs_and_is_cached_and_shared() {
    let s = spawn_app(2);
    let body = json!({"name": "three", "base": tiny_base(3.0), "axes": {"lambda": [1, 2, 4]}});
    let v = submit(&s.url, &body);
    assert_eq!((v["jobs"].as_u64(), v["cached"].as_u64()), (Some(3), Some(0)));
    let id = v["id"].as_str().unwrap().to_string();
    let sweep = wait_sweep_done(&s.url, &id, Duration::from_secs(60));
    assert_eq!(sweep["counts"]["succeeded"], 3, "{sweep}");
    let jobs: Vec<String> = sweep["jobs"].as_array().unwrap().iter().map(|j| j.as_str().unwrap().to_string()).collect();
    for j in &jobs {
        let jv = job(&s.url, j);
        assert_eq!(jv["state"], "succeeded");
        assert!(jv["result"]["eta"].as_f64().unwrap().is_finite());
        assert!(jv["result"]["provenance"]["core_version"].is_string());
    }
    // The same body again: every point cached, done at once.
    let again = submit(&s.url, &body);
    assert_eq!(again["cached"], 3);
    let sweep2 = get(&s.url, &format!("/api/sweeps/{}", again["id"].as_str().unwrap())).1;
    assert_eq!(sweep2["progress"], 1.0);
    // A sweep sharing one point (λ = 4) computes only the others.
    let other = submit(&s.url, &json!({"name": "overlap", "base": tiny_base(3.0), "axes": {"lambda": [4, 8]}}));
    assert_eq!(other["cached"], 1);
    let done = wait_sweep_done(&s.url, other["id"].as_str().unwrap(), Duration::from_secs(60));
    let shared = done["jobs"][0].as_str().unwrap();
    assert_eq!(shared, jobs[2], "λ = 4 is the same job");
    assert_eq!(job(&s.url, shared)["attempt"], 1, "the shared point ran once");
    assert_eq!(job(&s.url, shared)["sweeps"].as_array().unwrap().len(), 3);
}

#[test]
fn cancelling_a_sweep_stops_its_own_jobs_but_not_shared_ones_and_retry_requeues_them() {
    let s = spawn_app(2);
    // Long points: several seconds each.
    let long = tiny_base(3000.0);
    let a = submit(&s.url, &json!({"name": "a", "base": long, "axes": {"lambda": [1, 2]}}));
    let b = submit(&s.url, &json!({"name": "b", "base": long, "axes": {"lambda": [2]}}));
    let (a_id, b_id) = (a["id"].as_str().unwrap(), b["id"].as_str().unwrap());
    let jobs_a: Vec<String> = get(&s.url, &format!("/api/sweeps/{a_id}")).1["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap().into())
        .collect();
    wait_until(Duration::from_secs(20), || jobs_a.iter().all(|j| job(&s.url, j)["state"] == "running"));
    let t = Instant::now();
    let (status, c) = post(&s.url, &format!("/api/sweeps/{a_id}/cancel"), &json!({}));
    assert_eq!(status, 200, "{c}");
    // λ = 1 belongs to a only: cancelled; λ = 2 is needed by b: it carries on.
    assert_eq!(job(&s.url, &jobs_a[0])["state"], "cancelled");
    assert_eq!(job(&s.url, &jobs_a[1])["state"], "running");
    // The worker of the cancelled job lets go within 2 s: the other sweep's work continues
    // and no result is ever written for the cancelled job.
    let before = job(&s.url, &jobs_a[0])["step"].as_i64().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(t.elapsed() < Duration::from_secs(4));
    let after = job(&s.url, &jobs_a[0]);
    assert_eq!(after["state"], "cancelled");
    assert_eq!(after["step"].as_i64().unwrap(), before, "a cancelled job's worker stopped reporting");
    assert!(after["result"].is_null());
    // Retry queues it again (it resumes from its checkpoint).
    let (status, r) = post(&s.url, &format!("/api/sweeps/{a_id}/retry"), &json!({}));
    assert_eq!(status, 200, "{r}");
    let st = job(&s.url, &jobs_a[0])["state"].as_str().unwrap().to_string();
    assert!(st == "queued" || st == "running", "{st}");
    let _ = post(&s.url, &format!("/api/sweeps/{a_id}/cancel"), &json!({}));
    let _ = post(&s.url, &format!("/api/sweeps/{b_id}/cancel"), &json!({}));
}

#[test]
fn bad_requests_answer_4xx_json_naming_the_field() {
    let s = spawn_app(1);
    let check = |status: u16, v: &Value, want: u16, field: Option<&str>| {
        assert_eq!(status, want, "{v}");
        assert!(v["error"].is_string() && v["message"].is_string(), "{v}");
        if let Some(f) = field {
            assert_eq!(v["field"], f, "{v}");
        }
    };
    let (st, v) = post_raw(&s.url, "/api/sweeps", "{\"name\": ");
    check(st, &v, 400, None);
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"base": {"lambda": 2, "warp": 9}}));
    check(st, &v, 422, Some("base.warp"));
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"base": {"lambda": "two"}}));
    check(st, &v, 400, Some("base.lambda"));
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"axes": {"lambda": [1, -1]}}));
    check(st, &v, 422, Some("axes.lambda[1]"));
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"axes": {"lambda": []}}));
    check(st, &v, 422, Some("axes.lambda"));
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"axes": {"lambda": 3}}));
    check(st, &v, 400, Some("axes.lambda"));
    let (st, v) = post(&s.url, "/api/sweeps", &json!({"name": 5}));
    check(st, &v, 400, Some("name"));
    let (st, v) = get(&s.url, "/api/sweeps/00000000-0000-0000-0000-000000000000");
    check(st, &v, 404, Some("id"));
    let (st, v) = post(&s.url, "/api/sweeps/nope/cancel", &json!({}));
    check(st, &v, 404, None);
    let (st, v) = get(&s.url, "/api/jobs/nope");
    check(st, &v, 404, None);
    let (st, v) = get(&s.url, "/no/such/route");
    check(st, &v, 404, None);
}

/// Panics for λ = 3, runs the simulation otherwise.
struct PanicAtLambda3;

impl rheosweep::worker::Runner for PanicAtLambda3 {
    fn run(
        &self,
        p: Params,
        cp: Option<Checkpoint>,
        obs: &mut rheosweep::worker::JobObserver,
    ) -> Result<Outcome, CoreError> {
        if p.lambda == 3.0 {
            panic!("injected fault at lambda = 3");
        }
        rheosweep::worker::SimulationRunner.run(p, cp, obs)
    }
}

#[test]
fn a_panic_fails_that_job_only_and_the_worker_lives_on() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = test_config(dir.path(), 1);
    let s = spawn_app_with(cfg, Arc::new(PanicAtLambda3), Some(dir));
    let v = submit(&s.url, &json!({"base": tiny_base(2.0), "axes": {"lambda": [1, 3, 5]}}));
    let sweep = wait_sweep_done(&s.url, v["id"].as_str().unwrap(), Duration::from_secs(60));
    assert_eq!(sweep["counts"]["succeeded"], 2, "{sweep}");
    assert_eq!(sweep["counts"]["failed"], 1);
    let failed = job(&s.url, sweep["jobs"][1].as_str().unwrap());
    assert_eq!(failed["state"], "failed");
    assert_eq!(failed["error"]["error"], "panic");
    assert!(failed["error"]["message"].as_str().unwrap().contains("injected fault"));
}

/// A store at `url` holding one sweep of one tiny job, and that sweep.
async fn store_with_one_tiny_job(url: &str) -> (rheosweep::store::Store, rheosweep::store::Submitted) {
    let store = rheosweep::store::Store::open(url).await.unwrap();
    let limits = rheosweep::sweep::Limits { max_jobs_per_sweep: 10, max_cells: 1_000_000 };
    let spec = rheosweep::sweep::parse_spec(&json!({"base": tiny_base(1.0)}), &limits).unwrap();
    let points = rheosweep::sweep::expand(&spec, &limits).unwrap();
    let sweep = store.submit(&spec, &points).await.unwrap();
    (store, sweep)
}

#[test]
fn a_late_finish_from_an_expired_lease_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let url = fresh_database(dir.path(), "lease");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        let (store, _) = store_with_one_tiny_job(&url).await;
        let a = store.claim("host:1:a:w0", 1).await.unwrap().unwrap();
        tokio::time::sleep(Duration::from_millis(20)).await;
        assert_eq!(store.reap(|_| false).await.unwrap(), 1, "the expired lease is reaped");
        let b = store.claim("host:1:b:w0", 60_000).await.unwrap().unwrap();
        assert_eq!((a.id.as_str(), b.attempt), (b.id.as_str(), 2));
        let out = vesicle_lbm::Simulation::new(serde_json::from_str(&a.params).unwrap()).unwrap().run(&mut ()).unwrap();
        assert!(!store.finish_success(&a.id, "host:1:a:w0", &out).await.unwrap(), "A lost its lease");
        assert!(!store.heartbeat(&a.id, "host:1:a:w0", 1000, 0.5, 1, 0.1, None).await.unwrap());
        assert!(store.finish_success(&b.id, "host:1:b:w0", &out).await.unwrap(), "B owns it");
        assert_eq!(store.result_count(&a.id).await.unwrap(), 1);
    });
}

/// The last sample of a run reports the full fraction before the result is written; the sweep
/// must not read as done (progress 1) until the job has ended. CI caught a client seeing
/// progress 1.0 with a job still running.
#[test]
fn a_sweep_reaches_progress_one_only_when_every_job_has_ended() {
    let dir = tempfile::tempdir().unwrap();
    let url = fresh_database(dir.path(), "progress");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        let (store, sweep) = store_with_one_tiny_job(&url).await;
        let a = store.claim("host:1:a:w0", 60_000).await.unwrap().unwrap();
        assert!(store.heartbeat(&a.id, "host:1:a:w0", 60_000, 1.0, 100, 1.0, None).await.unwrap());
        // Counts and progress come from one snapshot (read apart, CI once saw progress 1 next
        // to a running job).
        let (counts, p) = store.counts_and_progress(&sweep.id).await.unwrap();
        assert!(p < 1.0, "a running job at its last sample: sweep progress {p}");
        assert_eq!((counts.running, counts.succeeded), (1, 0));
        assert!((p - 0.999).abs() < 1e-12, "running job capped at 0.999: {p}");
        let out = vesicle_lbm::Simulation::new(serde_json::from_str(&a.params).unwrap()).unwrap().run(&mut ()).unwrap();
        assert!(store.finish_success(&a.id, "host:1:a:w0", &out).await.unwrap());
        let (counts, p) = store.counts_and_progress(&sweep.id).await.unwrap();
        assert_eq!((counts.running, counts.succeeded, p), (0, 1, 1.0));
    });
}

/// Counts runs per job while running the real simulation.
struct Counting(Arc<std::sync::Mutex<std::collections::HashMap<String, usize>>>, Arc<AtomicUsize>);

impl rheosweep::worker::Runner for Counting {
    fn run(
        &self,
        p: Params,
        cp: Option<Checkpoint>,
        obs: &mut rheosweep::worker::JobObserver,
    ) -> Result<Outcome, CoreError> {
        let key = rheosweep::sweep::identity(&p);
        *self.0.lock().unwrap().entry(key).or_default() += 1;
        self.1.fetch_add(1, Ordering::SeqCst);
        rheosweep::worker::SimulationRunner.run(p, cp, obs)
    }
}

#[test]
fn many_tiny_jobs_on_four_workers_each_run_exactly_once() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = test_config(dir.path(), 4);
    let runs = Arc::new(std::sync::Mutex::new(std::collections::HashMap::new()));
    let total = Arc::new(AtomicUsize::new(0));
    let s = spawn_app_with(cfg, Arc::new(Counting(runs.clone(), total.clone())), Some(dir));
    // 40 pure-Couette points (no vesicles): a few ms each, so claims race.
    let seeds: Vec<u64> = (1..=40).collect();
    let base = json!({"n_vesicles": 0, "r0": 4, "re": 0.1, "confinement": 0.5, "strain_skip": 0.2, "strain_end": 0.5});
    let v = submit(&s.url, &json!({"base": base, "axes": {"seed": seeds}}));
    assert_eq!(v["jobs"], 40);
    let sweep = wait_sweep_done(&s.url, v["id"].as_str().unwrap(), Duration::from_secs(60));
    assert_eq!(sweep["counts"]["succeeded"], 40, "{sweep}");
    assert_eq!(total.load(Ordering::SeqCst), 40);
    assert!(runs.lock().unwrap().values().all(|&n| n == 1));
    for j in sweep["jobs"].as_array().unwrap() {
        assert_eq!(job(&s.url, j.as_str().unwrap())["attempt"], 1);
    }
}
