//! `rheosweep reproduce fig1…fig9|all [--accuracy …] [--local]`.
use crate::cli::sweep::Conn;
use crate::reproduce::{plot, run, Figure};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Figures: fig1 … fig9, the validations einstein and tt-angle, or all.
    #[arg(required = true)]
    figures: Vec<String>,
    /// Accuracy preset: draft (R0 = 10), standard (15), paper (20).
    #[arg(long, default_value = "standard")]
    accuracy: String,
    /// Run in-process instead of submitting to a server.
    #[arg(long)]
    local: bool,
    /// Simulations run at once with --local (one thread each).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Output directory.
    #[arg(long, default_value = "docs/reproduction")]
    out: PathBuf,
    /// Cache of finished points for --local (by job identity), so a rerun continues.
    #[arg(long, default_value = ".rheosweep-cache/reproduce")]
    cache: PathBuf,
    #[command(flatten)]
    conn: Conn,
}

fn one(name: &str, a: &ReproduceArgs) -> anyhow::Result<()> {
    let fig = Figure::load(name)?;
    let t = std::time::Instant::now();
    let points = if a.local {
        run::local(&fig, name, &a.accuracy, a.jobs, &a.cache)?
    } else {
        run::server(&fig, name, &a.accuracy, &a.conn)?
    };
    let cpu: f64 = points.iter().filter_map(|p| p.result["wall_seconds"].as_f64()).sum();
    let meta = serde_json::json!({
        "accuracy": a.accuracy,
        "mode": if a.local { "local" } else { "server" },
        "runs": points.len(),
        "cpu_seconds": cpu,
        "wall_seconds": t.elapsed().as_secs_f64(),
        "rheosweep": env!("CARGO_PKG_VERSION"),
    });
    let files = plot::write(name, &fig, &points, &meta, &a.out)?;
    eprintln!(
        "{name}: {} runs, {cpu:.0} CPU s; wrote {}",
        points.len(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

/// Runs the command.
pub fn run(a: &ReproduceArgs) -> ExitCode {
    if crate::input::Accuracy::parse(&a.accuracy).is_none() {
        eprintln!("error: accuracy: unknown value {:?} (draft, standard, paper)", a.accuracy);
        return ExitCode::from(2);
    }
    let names: Vec<String> = if a.figures.iter().any(|f| f == "all") {
        Figure::names().into_iter().map(String::from).collect()
    } else {
        a.figures.clone()
    };
    for n in &names {
        if !Figure::names().contains(&n.as_str()) {
            eprintln!("error: figure: no figure {n:?}; known: {}, all", Figure::names().join(", "));
            return ExitCode::from(2);
        }
    }
    for n in &names {
        if let Err(e) = one(n, a) {
            eprintln!("error: {n}: {e:#}");
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}
