//! `rheosweep reproduce … --local` end to end through the real binary (issue "Reproduce"):
//! fig1 at draft accuracy (R0 = 10, two runs of the full default window, about a minute),
//! checking the files it writes and the physics they hold.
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
    // A second invocation reuses the cache: same JSON points, no new runs.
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
    assert_eq!(again["points"], doc["points"]);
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
