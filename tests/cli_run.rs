//! `rheosweep run` through the real binary: exit codes and messages of DESIGN.md §4.
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rheosweep")).args(args).output().expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bad_input_exits_2_and_names_the_key_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let nan = dir.path().join("nan.toml");
    std::fs::write(&nan, "lambda = nan\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "tau_out=0.5"], "tau_out"),
        (vec!["--set", "swelling=1.2"], "swelling"),
        (vec!["--set", "swelling=0"], "swelling"),
        (vec!["--set", "ca=-3"], "ca"),
        (vec!["--params", nan.to_str().unwrap()], "lambda"),
        (vec!["--set", "lambda=NaN"], "lambda"),
        (vec!["--set", "phi=0.1", "--set", "n_vesicles=3"], "phi"),
        (vec!["--set", "n_vesicles=40"], "n_vesicles"),
        (vec!["--set", "r0=300", "--set", "confinement=0.1"], "r0"),
        (vec!["--set", "r0=4"], "re"),
        (vec!["--set", "frobnicate=1"], "frobnicate"),
    ];
    for (args, key) in cases {
        let mut a = vec!["run"];
        a.extend(args.iter().copied());
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(&format!("error: {key}:")), "{args:?}: stderr does not name {key}: {e}");
        assert!(o.stdout.is_empty(), "{args:?}: nothing on stdout");
    }
}

#[test]
fn json_prints_one_result_object_and_exits_0() {
    let o = run(&["run", "--preset", "couette", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    // The contract's fields (DESIGN.md §4).
    for key in [
        "eta",
        "eta_stderr",
        "eta_star",
        "eta_star_stderr",
        "phi",
        "regime",
        "theta_mean",
        "tumbling_fraction",
        "free_layer",
        "area_drift",
        "perimeter_drift",
        "steps",
        "strain_reached",
        "stopped_early",
        "wall_seconds",
        "mlups",
        "warnings",
        "provenance",
        "derived",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in [
        "lx",
        "ly",
        "chi",
        "tau_in",
        "tau_out",
        "nu_out",
        "shear_rate",
        "kappa",
        "u_wall",
        "mach",
        "nodes_per_vesicle",
        "steps_total",
    ] {
        assert!(v["derived"].get(key).is_some(), "missing derived.{key}");
    }
    for key in ["core_version", "git_commit", "simd", "collision", "kernel", "precision"] {
        assert!(v["provenance"].get(key).is_some(), "missing provenance.{key}");
    }
    assert!((v["eta_star"].as_f64().unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn an_unstable_run_prints_the_error_object_and_exits_3() {
    // κ_A = 1000 passes the range check but the explicit coupling cannot integrate it.
    let o = run(&["run", "--preset", "quick", "--set", "kappa_a=1000", "--json"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["error"], "unstable");
    assert!(v["reason"].is_string() && v["step"].as_u64().unwrap() > 0 && v["message"].is_string());
}

#[test]
fn out_writes_series_result_vtk_and_a_picture() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = run(&[
        "run",
        "--set",
        "r0=6",
        "--set",
        "confinement=0.25",
        "--set",
        "strain_skip=1",
        "--set",
        "strain_end=3",
        "--set",
        "snapshots=[2]",
        "--set",
        "lambda=3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert!(csv.starts_with("strain,eta_star,eta,theta_0\n"));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert!(result["eta"].as_f64().unwrap().is_finite());
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    // One snapshot at γt = 2 plus the final one, each a fields and a membranes file.
    assert_eq!(names.iter().filter(|n| n.ends_with(".vtk")).count(), 4, "{names:?}");
    let vtk = std::fs::read_to_string(out.join(names.iter().find(|n| n.starts_with("fields_000")).unwrap())).unwrap();
    assert!(vtk.contains("DATASET STRUCTURED_POINTS") && vtk.contains("SCALARS pressure"));
    let svg = std::fs::read_to_string(out.join("vesicles.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<polygon"));
}

#[test]
fn presets_are_listed_and_runnable_by_name() {
    let o = run(&["presets"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for name in ["quick", "couette", "paper-tt", "paper-tb"] {
        assert!(text.contains(name), "{name} missing from {text}");
    }
    let o = run(&["run", "--preset", "no-such-preset"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no preset"));
}

/// `bench coupled` prints the ratio of the coupled step to the bare kernel, taken block by
/// block in one run. Only its contract is tested here (speed is measured in benchmarks): the
/// keys, a positive ratio inside its own range, and the requested number of rounds.
#[test]
fn bench_coupled_prints_the_median_ratio_of_interleaved_blocks() {
    let o = run(&[
        "bench",
        "coupled",
        "--set",
        "r0=6",
        "--set",
        "confinement=0.25",
        "--set",
        "strain_skip=0.1",
        "--set",
        "strain_end=4",
        "--rounds",
        "3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["rounds"], 3, "{v}");
    let (r, lo, hi) =
        (v["ratio"].as_f64().unwrap(), v["ratio_min"].as_f64().unwrap(), v["ratio_max"].as_f64().unwrap());
    assert!(r > 0.0 && lo <= r && r <= hi, "{v}");
    assert!(v["ratio_best"].as_f64().is_some_and(|b| b > 0.0), "{v}");
    assert!(v["coupled_mlups"].as_f64().unwrap() > 0.0 && v["kernel_mlups"].as_f64().unwrap() > 0.0);
    assert_eq!((v["lx"].as_u64(), v["ly"].as_u64()), (Some(48), Some(48)), "{v}");
}

/// `bench kernel --json` prints one object with the measured MLUPS and how it swept: in place
/// (one buffer) with one thread, two buffers with two. Only the contract is tested here.
#[test]
fn bench_kernel_prints_one_object_with_mlups_and_the_sweep() {
    for (threads, sweep) in [("1", "one_buffer"), ("2", "two_buffers")] {
        let o =
            run(&["bench", "kernel", "--nx", "24", "--ny", "12", "--threads", threads, "--seconds", "0.05", "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["mlups"].as_f64().unwrap() > 0.0, "{v}");
        assert_eq!((v["nx"].as_u64(), v["ny"].as_u64()), (Some(24), Some(12)), "{v}");
        assert_eq!(v["sweep"], sweep, "{v}");
    }
}
