//! Test support: an in-process server on 127.0.0.1:0 with a fresh database, a blocking HTTP
//! client, and the real binary as a child process for crash tests.
//!
//! The database is a fresh SQLite file, or, when `RHEOSWEEP_TEST_POSTGRES` holds the URL of a
//! PostgreSQL server (`.ci/postgres` starts one), a fresh database created on it: the same tests
//! then run against the PostgreSQL backend.
#![allow(dead_code)]
use rheosweep::config::Config;
use rheosweep::server::App;
use rheosweep::worker::{Runner, SimulationRunner};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A server running in its own runtime thread.
pub struct TestServer {
    pub url: String,
    pub database: String,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
    _dir: Option<tempfile::TempDir>,
}

impl TestServer {
    /// Stops the server (workers checkpoint and release) and waits for it.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(tx) = self.stop.take() {
            let _ = tx.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The PostgreSQL server the tests run against, if any (`RHEOSWEEP_TEST_POSTGRES`).
pub fn postgres_admin_url() -> Option<String> {
    std::env::var("RHEOSWEEP_TEST_POSTGRES").ok().filter(|u| !u.is_empty())
}

/// A fresh, empty database: `dir/NAME.sqlite`, or a new database on the PostgreSQL server of
/// `RHEOSWEEP_TEST_POSTGRES` (each test its own, so tests run in parallel).
pub fn fresh_database(dir: &Path, name: &str) -> String {
    let Some(admin) = postgres_admin_url() else {
        return format!("sqlite://{}", dir.join(format!("{name}.sqlite")).display());
    };
    let db = format!("rs_{name}_{}", uuid::Uuid::new_v4().simple()).to_lowercase();
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        use sqlx::Connection;
        let mut c = sqlx::PgConnection::connect(&admin).await.expect("RHEOSWEEP_TEST_POSTGRES answers");
        sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {db}"))).execute(&mut c).await.unwrap();
    });
    let (base, _) = admin.rsplit_once('/').expect("a database URL ends in /DBNAME");
    format!("{base}/{db}")
}

/// A configuration for tests: short leases and checkpoints, a fresh database (under `dir` when
/// SQLite).
pub fn test_config(dir: &Path, workers: usize) -> Config {
    Config {
        bind: "127.0.0.1:0".into(),
        database: fresh_database(dir, "test"),
        workers: Some(workers),
        checkpoint_every_s: 0.5,
        lease_s: 5.0,
        progress_every_s: 0.1,
        reap_every_s: 0.5,
        ..Config::default()
    }
}

/// Starts a server with `cfg` (and a temp dir it owns when `dir` is given).
pub fn spawn_app_with(cfg: Config, runner: Arc<dyn Runner>, dir: Option<tempfile::TempDir>) -> TestServer {
    let (addr_tx, addr_rx) = std::sync::mpsc::channel();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let database = cfg.database.clone();
    let thread = std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            addr_tx.send(listener.local_addr().unwrap()).unwrap();
            let app = App::build(cfg, runner).await.unwrap();
            app.serve(listener, async move {
                let _ = stop_rx.await;
            })
            .await
            .unwrap();
        });
    });
    let addr = addr_rx.recv_timeout(Duration::from_secs(10)).unwrap();
    let s =
        TestServer { url: format!("http://{addr}"), database, stop: Some(stop_tx), thread: Some(thread), _dir: dir };
    wait_until(Duration::from_secs(10), || get(&s.url, "/health").0 == 200);
    s
}

/// A server with the real simulation and `workers` workers on a fresh database.
pub fn spawn_app(workers: usize) -> TestServer {
    let dir = tempfile::tempdir().unwrap();
    let cfg = test_config(dir.path(), workers);
    spawn_app_with(cfg, Arc::new(SimulationRunner), Some(dir))
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(30)))
        .build()
        .into()
}

fn answer(r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> (u16, Value) {
    let mut r = r.expect("HTTP request");
    let status = r.status().as_u16();
    let text = r.body_mut().read_to_string().unwrap_or_default();
    (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
}

/// GET, returning (status, JSON body).
pub fn get(base: &str, path: &str) -> (u16, Value) {
    answer(agent().get(format!("{base}{path}")).call())
}

/// POST a raw body.
pub fn post_raw(base: &str, path: &str, body: &str) -> (u16, Value) {
    answer(agent().post(format!("{base}{path}")).header("content-type", "application/json").send(body))
}

/// POST JSON.
pub fn post(base: &str, path: &str, body: &Value) -> (u16, Value) {
    post_raw(base, path, &body.to_string())
}

/// Polls `f` every 50 ms until it holds; panics after `timeout`.
pub fn wait_until(timeout: Duration, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < timeout, "condition not met within {timeout:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Polls a sweep until its progress is 1.
pub fn wait_sweep_done(base: &str, id: &str, timeout: Duration) -> Value {
    let mut last = Value::Null;
    wait_until(timeout, || {
        last = get(base, &format!("/api/sweeps/{id}")).1;
        last["progress"].as_f64() == Some(1.0)
    });
    last
}

/// A small, fast point: one vesicle at R0 = 6 in a 48² channel, a few strain units.
pub fn tiny_base(strain_end: f64) -> Value {
    serde_json::json!({"r0": 6, "confinement": 0.25, "strain_skip": strain_end / 3.0, "strain_end": strain_end})
}

/// The real binary serving `database` on a free port; returns the child and its URL.
pub fn spawn_binary(database: &str, envs: &[(&str, &str)]) -> (Child, String) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rheosweep"));
    cmd.args(["serve", "--bind", "127.0.0.1:0", "--database", database])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if !envs.iter().any(|(k, _)| *k == "RHEOSWEEP_WORKERS") {
        cmd.env("RHEOSWEEP_WORKERS", "1");
    }
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().expect("binary starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().strip_prefix("listening on ").expect("listening line").to_string();
    (child, url)
}
