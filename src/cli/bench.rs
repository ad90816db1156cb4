//! `rheosweep bench …`.
use crate::bench::kernel::{measure, KernelCase, KernelResult};
use clap::{Args, Subcommand};
use std::process::ExitCode;
use vesicle_lbm::CollisionKind;

/// Benchmarks.
#[derive(Subcommand)]
pub enum BenchCommand {
    /// Fluid-only MLUPS in a periodic box. Without --nx/--ny: the matrix 200² and 1000²,
    /// TRT/BGK, f64/f32, 1 and 2 threads.
    Kernel(KernelArgs),
    /// One paper-size single-vesicle run (R0 = 20, the default window, 10⁶ steps): wall time
    /// and MLUPS. `--set key=value` changes parameters (e.g. stop=converged).
    Run(RunBenchArgs),
    /// The coupled step (one vesicle at Λ = 8, R0 = 20: walls, forcing, flags, IBM) against the
    /// fluid kernel of the same size, interleaved block by block in one run: the median ratio.
    /// `--set key=value` changes parameters.
    Coupled(CoupledArgs),
    /// Run time against error: one vesicle (Λ = 4, Ca = 10, Δ = 0.8, χ = 0.2) at several R0,
    /// fixed τ and fixed Mach, f64/f32, TRT/BGK. Resumable: finished cases and checkpoints
    /// live in --state; rerun the same command to continue.
    Accuracy(AccuracyArgs),
    /// The numerical stability map: Λ × Ca × Re × τ_out × φ × kernel at R0 = 10, each case
    /// capped at 30 strain units or 2·10⁵ steps; every case is rejected, completed or unstable.
    Stability(StabilityArgs),
}

/// Arguments of `bench stability`.
#[derive(Args)]
pub struct StabilityArgs {
    /// The 20-case CI subset instead of the 1800-case grid.
    #[arg(long)]
    quick: bool,
    /// Cases run at once (one thread each).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Print JSON lines (one per case) instead of the table.
    #[arg(long)]
    json: bool,
    /// State file (JSON lines): finished cases are appended as they end and skipped on a rerun,
    /// so the full grid can be finished over several sittings.
    #[arg(long)]
    state: Option<std::path::PathBuf>,
    /// Write the map from the state file: STEM.md (tables), STEM.svg and STEM.png (picture).
    #[arg(long)]
    report: Option<std::path::PathBuf>,
    /// Only write the report; run nothing.
    #[arg(long, requires = "report")]
    report_only: bool,
}

fn stability(a: &StabilityArgs) -> anyhow::Result<()> {
    use crate::bench::stability::{estimated_cost, full_grid, load_state, quick_grid, run, Record, Verdict};
    use std::io::Write;
    let done = match &a.state {
        Some(p) => load_state(p).map_err(|e| anyhow::anyhow!("--state {}: {e}", p.display()))?,
        None => Vec::new(),
    };
    if !a.report_only {
        let mut cases = if a.quick { quick_grid() } else { full_grid() };
        cases.retain(|c| !done.iter().any(|r| r.case == *c));
        // Cheap cases first (rejections cost nothing), so a long map fills in quickly.
        cases.sort_by(|x, y| estimated_cost(x).total_cmp(&estimated_cost(y)));
        let work: f64 = cases.iter().map(estimated_cost).sum();
        // The rate measured on the cases already run (weighted updates per CPU second), else
        // 100 M/s: the coupled step at R0 = 10 on one core of the reference machine.
        let ran: Vec<&Record> = done.iter().filter(|r| !matches!(r.verdict, Verdict::Rejected { .. })).collect();
        let (ran_work, ran_seconds) =
            ran.iter().fold((0.0, 0.0), |(w, t), r| (w + estimated_cost(&r.case), t + r.seconds));
        let (rate, basis) = if ran_seconds > 60.0 {
            (ran_work / ran_seconds, format!("the rate of the {} cases already run", ran.len()))
        } else {
            (1e8, "100 MLUPS".to_string())
        };
        eprintln!(
            "{} cases already in the state file, {} to run: about {:.1} CPU h at {basis}",
            done.len(),
            cases.len(),
            work / rate / 3600.0
        );
        let mut state = match &a.state {
            Some(p) => Some(
                std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(p)
                    .map_err(|e| anyhow::anyhow!("--state {}: {e}", p.display()))?,
            ),
            None => None,
        };
        let next = std::sync::atomic::AtomicUsize::new(0);
        let out = std::sync::Mutex::new(&mut state);
        let counts = std::sync::Mutex::new(std::collections::BTreeMap::<&'static str, usize>::new());
        if !a.json {
            println!(
                "{:>6} {:>7} {:>5} {:>5} {:>5} {:>8} {:>10}  detail",
                "lambda", "ca", "re", "tau", "phi", "kernel", "outcome"
            );
        }
        std::thread::scope(|s| {
            for _ in 0..a.jobs.max(1) {
                s.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(c) = cases.get(i) else { break };
                    let t = std::time::Instant::now();
                    let v = run(c);
                    let record = Record { case: *c, verdict: v, seconds: t.elapsed().as_secs_f64() };
                    let v = &record.verdict;
                    *counts.lock().expect("counts").entry(v.name()).or_default() += 1;
                    let mut state = out.lock().expect("output lock");
                    if let Some(f) = state.as_mut() {
                        // One line per case, flushed at once: a crash loses at most the case running.
                        let line = serde_json::to_string(&record).expect("a record serialises");
                        if let Err(e) = writeln!(f, "{line}").and_then(|_| f.flush()) {
                            eprintln!("warning: state file: {e}");
                        }
                    }
                    if a.json {
                        println!("{}", serde_json::json!({ "case": c, "verdict": v }));
                    } else {
                        let detail = match v {
                            Verdict::Rejected { reason } => reason.clone(),
                            Verdict::Completed { steps, eta_star, area_drift, max_mach } => {
                                format!(
                                    "{steps} steps, η* = {eta_star:.4}, area drift {area_drift:.1e}, Ma {max_mach:.3}"
                                )
                            }
                            Verdict::Unstable { reason, step } => format!("{reason} at step {step}"),
                        };
                        println!(
                            "{:>6} {:>7} {:>5} {:>5} {:>5} {:>8} {:>10}  {detail}  ({:.1} s)",
                            c.lambda,
                            c.ca,
                            c.re,
                            c.tau_out,
                            c.phi,
                            c.kernel.name(),
                            v.name(),
                            record.seconds
                        );
                    }
                });
            }
        });
        eprintln!("{:?}", counts.into_inner().expect("counts"));
    }
    if let Some(stem) = &a.report {
        let records = match &a.state {
            Some(p) => load_state(p)?,
            None => anyhow::bail!("--report needs --state (the finished cases)"),
        };
        if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let svg = crate::bench::stability_report::map_svg(&records);
        crate::output::write_atomic(
            &stem.with_extension("md"),
            crate::bench::stability_report::table(&records).as_bytes(),
        )?;
        crate::output::write_atomic(&stem.with_extension("svg"), svg.as_bytes())?;
        crate::output::write_atomic(&stem.with_extension("png"), &crate::output::plot::svg_to_png(&svg)?)?;
        eprintln!("wrote {0}.md, {0}.svg, {0}.png", stem.display());
    }
    Ok(())
}

/// Arguments of `bench accuracy`.
#[derive(Args)]
pub struct AccuracyArgs {
    /// Radii (lattice units), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "5,7.5,10,15,20")]
    r0: Vec<f64>,
    /// Families: fixed-tau, fixed-mach.
    #[arg(long, value_delimiter = ',', default_value = "fixed-tau,fixed-mach")]
    family: Vec<String>,
    /// Collision operators: trt, bgk.
    #[arg(long, value_delimiter = ',', default_value = "trt,bgk")]
    collision: Vec<String>,
    /// Precisions: f64, f32.
    #[arg(long, value_delimiter = ',', default_value = "f64,f32")]
    precision: Vec<String>,
    /// End of the run in strain units (default: the parameter default, the paper's window).
    #[arg(long)]
    strain_end: Option<f64>,
    /// Directory of finished cases and checkpoints.
    #[arg(long, default_value = "bench-accuracy")]
    state: std::path::PathBuf,
    /// Cases run at once (each on one thread).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Write the plot (<stem>.svg and <stem>.png).
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
    /// Print JSON (the rows with their errors).
    #[arg(long)]
    json: bool,
    /// Only report the finished cases of --state; run nothing.
    #[arg(long)]
    report_only: bool,
}

fn accuracy(a: &AccuracyArgs) -> anyhow::Result<()> {
    use crate::bench::accuracy::{plot, report, run_case, Case, Family};
    use vesicle_lbm::params::{Collision, Precision};
    let fam = |s: &str| match s {
        "fixed-tau" | "fixed_tau" => Ok(Family::FixedTau),
        "fixed-mach" | "fixed_mach" => Ok(Family::FixedMach),
        _ => Err(anyhow::anyhow!("family: unknown value {s:?} (fixed-tau, fixed-mach)")),
    };
    let col = |s: &str| match s {
        "trt" => Ok(Collision::Trt),
        "bgk" => Ok(Collision::Bgk),
        _ => Err(anyhow::anyhow!("collision: unknown value {s:?} (trt, bgk)")),
    };
    let pre = |s: &str| match s {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        _ => Err(anyhow::anyhow!("precision: unknown value {s:?} (f64, f32)")),
    };
    let mut cases = Vec::new();
    for f in &a.family {
        for c in &a.collision {
            for p in &a.precision {
                for r0 in &a.r0 {
                    if !(r0.is_finite() && *r0 >= 3.0) {
                        anyhow::bail!("r0: {r0} is not a radius ≥ 3 lattice units");
                    }
                    cases.push(Case { r0: *r0, family: fam(f)?, collision: col(c)?, precision: pre(p)? });
                }
            }
        }
    }
    // Cheapest first, so that a short sitting finishes many cases.
    cases.sort_by(|x, y| x.r0.total_cmp(&y.r0));
    std::fs::create_dir_all(&a.state)?;
    eprintln!("bench accuracy: {} cases, state in {}", cases.len(), a.state.display());
    let log = std::sync::Mutex::new(());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    let failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..a.jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(c) = cases.get(i) else { break };
                if a.report_only {
                    if let Some(r) = crate::bench::accuracy::load_case(c, &a.state) {
                        results.lock().expect("results").push(r);
                    }
                    continue;
                }
                match run_case(c, &a.state, a.strain_end, &log) {
                    Ok(r) => results.lock().expect("results").push(r),
                    Err(e) => failures.lock().expect("failures").push(format!("{}: {e:#}", c.key())),
                }
            });
        }
    });
    let results = results.into_inner().expect("results");
    let rep = report(&results);
    if a.json {
        let rows: Vec<serde_json::Value> = rep
            .rows
            .iter()
            .map(|(r, e)| {
                let mut v = serde_json::to_value(r).expect("row");
                v["error"] = serde_json::json!(e);
                v
            })
            .collect();
        println!("{}", serde_json::json!({ "eta_ref": rep.eta_ref, "rows": rows }));
    } else {
        println!(
            "{:>5} {:>10} {:>4} {:>4} {:>6} {:>9} {:>10} {:>9} {:>8} {:>9} {:>8} {:>6}",
            "R0", "family", "coll", "prec", "tau", "lattice", "eta", "±", "theta", "|err|", "wall s", "MLUPS"
        );
        if rep.eta_ref.is_some() {
            eprintln!("reference: the finest f64 TRT fixed-tau run in the table");
        }
        for (r, e) in &rep.rows {
            let f = |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "–".into());
            println!(
                "{:>5} {:>10} {:>4} {:>4} {:>6.4} {:>9} {:>10} {:>9} {:>8} {:>9} {:>8.1} {:>6.1}",
                r.case.r0,
                r.case.family.name().replace('_', "-"),
                crate::bench::accuracy::scheme_names(&r.case).0,
                crate::bench::accuracy::scheme_names(&r.case).1,
                r.tau_out,
                format!("{}x{}", r.lx, r.ly),
                f(r.eta, 5),
                f(r.eta_stderr, 5),
                f(r.theta_mean, 2),
                e.map(|e| format!("{e:.2e}")).unwrap_or_else(|| "–".into()),
                r.wall_seconds,
                r.mlups
            );
        }
    }
    if let Some(stem) = &a.plot {
        plot(&rep, stem)?;
    }
    let failures = failures.into_inner().expect("failures");
    if !failures.is_empty() {
        anyhow::bail!("{} case(s) failed:\n{}", failures.len(), failures.join("\n"));
    }
    Ok(())
}

/// The benchmark's parameters: Λ = `lambda`, then the `--set key=value` overrides.
fn params_with_sets(lambda: f64, sets: &[String]) -> anyhow::Result<vesicle_lbm::Params> {
    let mut map = serde_json::Map::new();
    map.insert("lambda".into(), serde_json::json!(lambda));
    for kv in sets {
        crate::input::apply_set(&mut map, kv).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    crate::input::params_from_map(&map, "")
        .map_err(|e| anyhow::anyhow!("{}", e.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("; ")))
}

/// Arguments of `bench run`.
#[derive(Args)]
pub struct RunBenchArgs {
    /// Parameter overrides, as for `rheosweep run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn run_bench(a: &RunBenchArgs) -> anyhow::Result<()> {
    let params = params_with_sets(4.0, &a.set)?;
    let mut sim = vesicle_lbm::Simulation::new(params.clone())?;
    let d = sim.derived().clone();
    let t = std::time::Instant::now();
    let out = sim.run(&mut ())?;
    let wall = t.elapsed().as_secs_f64();
    let r = &out.result;
    let v = serde_json::json!({
        "wall_seconds": wall, "mlups": r.mlups, "steps": r.steps, "stopped_early": r.stopped_early,
        "lx": d.lx, "ly": d.ly, "eta": r.eta, "eta_stderr": r.eta_stderr, "regime": r.regime,
        "simd": r.provenance.simd, "params": params,
    });
    if a.json {
        println!("{v}");
    } else {
        println!(
            "{}×{} lattice, {} steps in {wall:.1} s = {:.1} MLUPS ({}); η = {:?} ± {:?}, {:?}",
            d.lx, d.ly, r.steps, r.mlups, r.provenance.simd, r.eta, r.eta_stderr, r.regime
        );
    }
    Ok(())
}

/// Arguments of `bench coupled`.
#[derive(Args)]
pub struct CoupledArgs {
    /// Parameter overrides, as for `rheosweep run` (applied after lambda = 8).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Block pairs to time (one sample interval of the simulation each).
    #[arg(long, default_value_t = 40)]
    rounds: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn coupled(a: &CoupledArgs) -> anyhow::Result<()> {
    let params = params_with_sets(8.0, &a.set)?;
    let r = crate::bench::coupled::measure(params, a.rounds)?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{}×{} {} ({}), {} block pairs of {} steps: coupled {:.1} MLUPS, kernel {:.1} MLUPS, ratio {:.3} (median; {:.3}–{:.3}; fastest blocks {:.3})",
            r.lx, r.ly, r.precision, r.simd, r.rounds, r.block_steps, r.coupled_mlups, r.kernel_mlups, r.ratio, r.ratio_min, r.ratio_max, r.ratio_best
        );
    }
    Ok(())
}

/// Arguments of `bench kernel`.
#[derive(Args)]
pub struct KernelArgs {
    #[arg(long)]
    nx: Option<usize>,
    #[arg(long)]
    ny: Option<usize>,
    #[arg(long, default_value = "trt", value_parser = ["trt", "bgk"])]
    collision: String,
    #[arg(long, default_value = "f64", value_parser = ["f64", "f32"])]
    precision: String,
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Minimum timed seconds per case.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Print JSON (one object for one case, an array for the matrix).
    #[arg(long)]
    json: bool,
    /// Kernel path: reference, portable, avx2, avx512 (default: the widest this CPU runs,
    /// `KernelPath::detect`).
    #[arg(long, value_parser = ["reference", "portable", "avx2", "avx512"])]
    simd: Option<String>,
}

fn collision(name: &str) -> CollisionKind {
    match name {
        "bgk" => CollisionKind::Bgk,
        _ => CollisionKind::Trt { magic: 3.0 / 16.0 },
    }
}

fn kernel(a: &KernelArgs) -> anyhow::Result<()> {
    let single = a.nx.is_some() || a.ny.is_some();
    let path = a.simd.as_deref().map(|s| match s {
        "reference" => vesicle_lbm::KernelPath::Reference,
        "portable" => vesicle_lbm::KernelPath::Portable,
        "avx2" => vesicle_lbm::KernelPath::Avx2,
        _ => vesicle_lbm::KernelPath::Avx512,
    });
    let case = |nx, ny, c: &str, p: &str, t| KernelCase {
        path,
        nx,
        ny,
        collision: collision(c),
        precision: p.to_string(),
        threads: t,
        min_seconds: a.seconds,
    };
    let mut cases = Vec::new();
    if single {
        let nx = a.nx.or(a.ny).unwrap_or(200);
        cases.push(case(nx, a.ny.unwrap_or(nx), &a.collision, &a.precision, a.threads));
    } else {
        for n in [200, 1000] {
            for c in ["trt", "bgk"] {
                for p in ["f64", "f32"] {
                    for t in [1, 2] {
                        cases.push(case(n, n, c, p, t));
                    }
                }
            }
        }
    }
    let mut results: Vec<KernelResult> = Vec::new();
    if !a.json {
        println!(
            "{:>6} {:>6} {:>4} {:>4} {:>3} {:>9} {:>8} {:>9} {:>11}",
            "nx", "ny", "coll", "prec", "thr", "MLUPS", "wall s", "simd", "sweep"
        );
    }
    for c in &cases {
        let r = measure(c)?;
        if !a.json {
            println!(
                "{:>6} {:>6} {:>4} {:>4} {:>3} {:>9.1} {:>8.2} {:>9} {:>11}",
                r.nx, r.ny, r.collision, r.precision, r.threads, r.mlups, r.wall_seconds, r.simd, r.sweep
            );
        }
        results.push(r);
    }
    if a.json {
        if single {
            println!("{}", serde_json::to_string(&results[0])?);
        } else {
            println!("{}", serde_json::to_string(&results)?);
        }
    }
    Ok(())
}

/// Runs a bench subcommand.
pub fn main(b: BenchCommand) -> ExitCode {
    let r = match b {
        BenchCommand::Kernel(a) => kernel(&a),
        BenchCommand::Run(a) => run_bench(&a),
        BenchCommand::Coupled(a) => coupled(&a),
        BenchCommand::Accuracy(a) => accuracy(&a),
        BenchCommand::Stability(a) => stability(&a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
