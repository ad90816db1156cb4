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
    let mut map = serde_json::Map::new();
    map.insert("lambda".into(), serde_json::json!(4.0));
    for kv in &a.set {
        crate::input::apply_set(&mut map, kv).map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let params = crate::input::params_from_map(&map, "")
        .map_err(|e| anyhow::anyhow!("{}", e.iter().map(|x| x.to_string()).collect::<Vec<_>>().join("; ")))?;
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
    /// Kernel path: reference, portable, avx2, avx512 (default: the fastest available).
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
            "{:>6} {:>6} {:>4} {:>4} {:>3} {:>9} {:>8} {:>9}",
            "nx", "ny", "coll", "prec", "thr", "MLUPS", "wall s", "simd"
        );
    }
    for c in &cases {
        let r = measure(c)?;
        if !a.json {
            println!(
                "{:>6} {:>6} {:>4} {:>4} {:>3} {:>9.1} {:>8.2} {:>9}",
                r.nx, r.ny, r.collision, r.precision, r.threads, r.mlups, r.wall_seconds, r.simd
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
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
