//! Many worker processes against one database (issue "Beyond one machine"): one server with no
//! job threads, three `rheosweep worker` processes, and one of them SIGKILLed mid-job. The
//! sweep must complete with every job run to completion exactly once: the killed job is
//! re-queued, resumed from its checkpoint in the database by another worker, and ends with the
//! result an uninterrupted run gives, bit for bit. Runs on SQLite, or on PostgreSQL when
//! `RHEOSWEEP_TEST_POSTGRES` is set (the CI runs both). Also: the Slurm script's worker line
//! runs locally and `--once` exits when the queue is empty.
mod common;

use common::*;
use serde_json::{json, Value};
use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const ENV: [(&str, &str); 5] = [
    ("RHEOSWEEP_CHECKPOINT_EVERY_S", "0.3"),
    ("RHEOSWEEP_PROGRESS_EVERY_S", "0.1"),
    ("RHEOSWEEP_LEASE_S", "3"),
    ("RHEOSWEEP_REAP_EVERY_S", "0.5"),
    ("RUST_LOG", "warn"),
];

fn worker(database: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["worker", "--database", database, "--workers", "1"])
        .args(extra)
        .envs(ENV)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("worker starts")
}

fn job(url: &str, id: &str) -> Value {
    get(url, &format!("/api/jobs/{id}")).1
}

fn submit(url: &str, lambdas: &[f64], strain_end: f64) -> Vec<String> {
    let body = json!({"name": "workers", "base": tiny_base(strain_end), "axes": {"lambda": lambdas}});
    let (st, v) = post(url, "/api/sweeps", &body);
    assert_eq!(st, 201, "{v}");
    let sweep = get(url, &format!("/api/sweeps/{}", v["id"].as_str().unwrap())).1;
    sweep["jobs"].as_array().unwrap().iter().map(|j| j.as_str().unwrap().to_string()).collect()
}

/// Sends SIGTERM and returns the exit status and stdout.
fn terminate(mut c: Child) -> (std::process::ExitStatus, String) {
    // SAFETY: kill on the pid of a child we own.
    unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
    let status = c.wait().unwrap();
    let mut out = String::new();
    c.stdout.take().unwrap().read_to_string(&mut out).unwrap();
    (status, out)
}

#[test]
fn three_workers_one_killed_mid_job_every_job_runs_to_completion_once() {
    let dir = tempfile::tempdir().unwrap();
    let db = fresh_database(dir.path(), "workers");
    let mut env: Vec<(&str, &str)> = ENV.to_vec();
    env.push(("RHEOSWEEP_WORKERS", "0")); // `serve --workers 0`: the API alone
    let (mut server, url) = spawn_binary(&db, &env);
    let ids = submit(&url, &[1.0, 2.0, 4.0, 8.0, 16.0, 20.0], 150.0);
    let mut workers: Vec<Child> = (0..3).map(|_| worker(&db, &[])).collect();

    // Wait until the first worker runs a job that has a checkpoint, then kill it (SIGKILL: no
    // release, no last checkpoint).
    let victim_pid = workers[0].id();
    let mut victim_job = None;
    wait_until(Duration::from_secs(60), || {
        victim_job = ids.iter().find(|id| {
            let j = job(&url, id);
            j["state"] == "running"
                && j["owner"].as_str().is_some_and(|o| o.split(':').nth(1) == Some(&victim_pid.to_string()))
                && j["checkpoint_step"].as_i64().unwrap_or(0) > 0
        });
        victim_job.is_some()
    });
    let victim_job = victim_job.unwrap().clone();
    let checkpoint = job(&url, &victim_job)["checkpoint_step"].as_i64().unwrap();
    workers[0].kill().unwrap();
    workers[0].wait().unwrap();

    let mut resumed_from_checkpoint = true;
    wait_until(Duration::from_secs(180), || {
        let j = job(&url, &victim_job);
        if j["state"] == "running" && j["owner"].as_str().is_some_and(|o| !o.contains(&format!(":{victim_pid}:"))) {
            resumed_from_checkpoint &= j["step"].as_i64().unwrap() >= checkpoint;
        }
        ids.iter().all(|id| job(&url, id)["state"] == "succeeded")
    });
    assert!(resumed_from_checkpoint, "the second worker must resume from step {checkpoint}, not from zero");

    for id in &ids {
        let j = job(&url, id);
        let expected = if *id == victim_job { 2 } else { 1 };
        assert_eq!(j["attempt"], expected, "{id}: claims");
        assert!(j["checkpoint_step"].is_null(), "{id}: checkpoint left behind");
        assert!(j["owner"].is_null(), "{id}: owner left behind");
    }
    // The interrupted job, resumed on another process, equals an uninterrupted run bit for bit.
    let j = job(&url, &victim_job);
    let params: vesicle_lbm::Params = serde_json::from_value(j["params"].clone()).unwrap();
    let reference = vesicle_lbm::Simulation::new(params).unwrap().run(&mut ()).unwrap();
    let reference = serde_json::to_value(&reference.result).unwrap();
    for key in ["eta", "eta_star", "theta_mean", "area_drift", "steps"] {
        assert_eq!(j["result"][key], reference[key], "{key} of the resumed job differs from an uninterrupted run");
    }

    // The survivors leave on SIGTERM with exit 0, having shared the rest of the work.
    let mut total = 0;
    for w in workers.drain(1..) {
        let (status, out) = terminate(w);
        assert!(status.success(), "worker exit {status:?}");
        total +=
            out.trim().strip_prefix("worker finished: ").unwrap().split(' ').next().unwrap().parse::<usize>().unwrap();
    }
    assert_eq!(total, ids.len(), "the two surviving workers ran every job to its end (the killed one recorded none)");
    server.kill().unwrap();
    server.wait().unwrap();
}

#[test]
fn the_slurm_script_passes_bash_n_and_its_worker_line_drains_the_queue() {
    let dir = tempfile::tempdir().unwrap();
    let db = fresh_database(dir.path(), "slurm");
    let mut env: Vec<(&str, &str)> = ENV.to_vec();
    env.push(("RHEOSWEEP_WORKERS", "0"));
    let (mut server, url) = spawn_binary(&db, &env);
    let ids = submit(&url, &[1.0, 4.0], 10.0);

    let out = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["slurm-script", "--nodes", "3", "--workers-per-node", "2", "--partition", "short", "--time", "00:30:00"])
        .args(["--database", &db])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = String::from_utf8(out.stdout).unwrap();
    for line in
        ["#SBATCH --array=0-2", "#SBATCH --cpus-per-task=2", "#SBATCH --partition=short", "#SBATCH --time=00:30:00"]
    {
        assert!(script.lines().any(|l| l == line), "{line:?} missing:\n{script}");
    }
    let path = dir.path().join("workers.sbatch");
    std::fs::write(&path, &script).unwrap();
    let syntax = Command::new("bash").arg("-n").arg(&path).output().unwrap();
    assert!(syntax.status.success(), "bash -n: {}", String::from_utf8_lossy(&syntax.stderr));

    // Run the script itself, outside Slurm (the #SBATCH lines are comments to bash): its worker
    // line must drain the queue and exit 0 because of --once.
    let run = Command::new("bash").arg(&path).envs(ENV).env_remove("RHEOSWEEP_DATABASE_URL").output().unwrap();
    assert!(run.status.success(), "script: {}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(
        String::from_utf8_lossy(&run.stdout).trim(),
        format!("worker finished: {} jobs run to an end", ids.len())
    );
    for id in &ids {
        assert_eq!(job(&url, id)["state"], "succeeded", "{id}");
    }
    server.kill().unwrap();
    server.wait().unwrap();
}
