//! `rheosweep reproduce … --local` end to end through the real binary (issue "Reproduce"):
//! fig1 at draft accuracy (R0 = 10, two runs of the full default window, about a minute),
//! checking the files it writes and the physics they hold.
mod common;

use std::process::Command;

#[test]
fn reproduce_fig1_at_draft_writes_its_files_with_a_tank_treading_and_a_tumbling_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cache = dir.path().join("cache");
    let o = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["reproduce", "fig1", "--local", "--accuracy", "draft", "--jobs", "2"])
        .arg("--out")
        .arg(&out)
        .arg("--cache")
        .arg(&cache)
        .output()
        .expect("binary runs");
    assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
    for f in ["fig1.json", "fig1.csv", "fig1.svg", "fig1.png", "fig1-theta.svg", "fig1-theta.png"] {
        let p = out.join(f);
        assert!(std::fs::metadata(&p).map(|m| m.len() > 100).unwrap_or(false), "{f} missing or empty");
    }
    let png = std::fs::read(out.join("fig1.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("fig1.json")).unwrap()).unwrap();
    let pts = doc["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    assert_eq!(doc["meta"]["accuracy"], "draft");
    for p in pts {
        assert_eq!(p["params"]["r0"], 10.0);
        let lambda = p["coords"]["lambda"].as_f64().unwrap();
        let regime = p["result"]["regime"].as_str().unwrap();
        // The study's Fig. 1: Λ = 4 tank-treads, Λ = 16 tumbles (also at R0 = 10, measured:
        // θ ≈ 22° steady and a tumbling period of ≈ 15 strain units).
        let want = if lambda == 4.0 { "tank_treading" } else { "tumbling" };
        assert_eq!(regime, want, "Λ = {lambda}");
        let s = &p["series"];
        let n = s["strain"].as_array().unwrap().len();
        assert!(n > 1000 && s["eta"].as_array().unwrap().len() == n, "one η per sample");
        assert!(p["result"]["eta"].as_f64().unwrap().is_finite());
    }
    let svg = std::fs::read_to_string(out.join("fig1.svg")).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 2, "one line per run");
    let csv = std::fs::read_to_string(out.join("fig1.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header and two rows");
    // A second invocation reads the cache instead of running: mark one cached point and
    // expect the mark in the output (a rerun would compute the true η again).
    let entries: Vec<_> = std::fs::read_dir(&cache).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(entries.len(), 2, "one cache file per run");
    let mut cached: serde_json::Value = serde_json::from_slice(&std::fs::read(&entries[0]).unwrap()).unwrap();
    cached["result"]["eta"] = serde_json::json!(12345.0);
    std::fs::write(&entries[0], serde_json::to_vec(&cached).unwrap()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
        .args(["reproduce", "fig1", "--local", "--accuracy", "draft"])
        .arg("--out")
        .arg(&out)
        .arg("--cache")
        .arg(&cache)
        .output()
        .unwrap();
    assert!(o.status.success());
    let again: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("fig1.json")).unwrap()).unwrap();
    let etas: Vec<f64> =
        again["points"].as_array().unwrap().iter().map(|p| p["result"]["eta"].as_f64().unwrap()).collect();
    assert_eq!(etas.iter().filter(|e| **e == 12345.0).count(), 1, "the marked point came from the cache: {etas:?}");
    let unmarked = again["points"].as_array().unwrap().iter().find(|p| p["result"]["eta"] != 12345.0).unwrap();
    assert!(pts.iter().any(|p| p["result"] == unmarked["result"]), "the other point is unchanged");
}

#[test]
fn reproduce_rejects_unknown_figures_and_accuracies_naming_them() {
    for (args, word) in [
        (vec!["reproduce", "fig10", "--local"], "fig10"),
        (vec!["reproduce", "fig1", "--accuracy", "sloppy"], "accuracy"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_rheosweep")).args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(word));
    }
}

/// The server path: a figure preset on disk (./configs/presets/figures/ wins over the embedded
/// one) with tiny runs, submitted to a real server on 127.0.0.1:0; the points come back through
/// the API and agree with the same preset run --local (determinism, DESIGN.md §4).
#[test]
fn reproduce_through_a_server_matches_the_local_path() {
    let dir = tempfile::tempdir().unwrap();
    let figs = dir.path().join("configs/presets/figures");
    std::fs::create_dir_all(&figs).unwrap();
    std::fs::write(
        figs.join("fig2.toml"),
        r#"title = "tiny fig2"
kind = "curve"
x = "lambda"
y = "eta"
paper = "test"
[[sweep]]
label = "TRT"
[sweep.base]
n_vesicles = 1
r0 = 6
confinement = 0.25
strain_skip = 1.0
strain_end = 3.0
[sweep.axes]
lambda = [1.0, 8.0]
"#,
    )
    .unwrap();
    let (mut server, url) = common::spawn_binary(&common::fresh_database(dir.path(), "db"), &[]);
    let run = |extra: &[&str], out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_rheosweep"))
            .current_dir(dir.path())
            .args(["reproduce", "fig2", "--accuracy", "draft", "--server", &url, "--out", out])
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "stderr: {}", String::from_utf8_lossy(&o.stderr));
        let doc: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(out).join("fig2.json")).unwrap()).unwrap();
        doc
    };
    let remote = run(&[], "remote");
    let local = run(&["--local", "--cache", "cache"], "local");
    let _ = server.kill();
    assert_eq!(remote["meta"]["mode"], "server");
    let (r, l) = (remote["points"].as_array().unwrap(), local["points"].as_array().unwrap());
    assert_eq!(r.len(), 2);
    for (a, b) in r.iter().zip(l) {
        assert_eq!(a["coords"], b["coords"]);
        assert_eq!(a["result"]["eta"], b["result"]["eta"], "bit-identical η through either path");
        assert_eq!(a["result"]["steps"], b["result"]["steps"]);
    }
    assert!(dir.path().join("remote/fig2.png").exists());
}
