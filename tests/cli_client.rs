//! `rheosweep sweep …` against a test server: submit, watch to completion, curve as CSV.
mod common;

use common::*;
use std::process::Command;

fn client(url: &str, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rheosweep")).arg("sweep").args(args).env("RHEOSWEEP_SERVER", url).output().unwrap()
}

#[test]
fn submit_watch_and_fetch_the_curve_as_csv() {
    let s = spawn_app(2);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sweep.toml");
    std::fs::write(
        &file,
        "name = \"cli\"\n[base]\nr0 = 6\nconfinement = 0.25\nstrain_skip = 1.0\nstrain_end = 3.0\n[axes]\nlambda = [1.0, 2.0, 4.0]\n",
    )
    .unwrap();
    let dry = client(&s.url, &["submit", file.to_str().unwrap(), "--dry-run"]);
    assert!(dry.status.success(), "{}", String::from_utf8_lossy(&dry.stderr));
    assert!(String::from_utf8_lossy(&dry.stdout).starts_with("3 jobs, 0 cached"));
    let out = client(&s.url, &["submit", file.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let id = String::from_utf8_lossy(&out.stdout).trim().to_string();
    assert_eq!(id.len(), 36, "a UUID: {id}");
    let st = client(&s.url, &["status", &id, "--watch"]);
    assert!(st.status.success());
    assert!(String::from_utf8_lossy(&st.stdout).contains("3 succeeded"), "{}", String::from_utf8_lossy(&st.stdout));
    let csv = client(&s.url, &["curve", &id, "--csv"]);
    assert!(csv.status.success());
    let text = String::from_utf8_lossy(&csv.stdout);
    assert!(text.lines().next().unwrap().ends_with("x,y,y_err,regime,state,job_id"), "{text}");
    assert_eq!(text.lines().count(), 4);
    // A bad id is the server's 404, reported on stderr with exit code 2.
    let bad = client(&s.url, &["cancel", "nope"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("404"));
}
