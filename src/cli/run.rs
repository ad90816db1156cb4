//! `rheosweep run`: one simulation with a progress bar; `--json`, `--out`, checkpoints.
//! Exit codes (DESIGN.md §4): 0 done, 2 invalid input (message on stderr), 3 unstable
//! (`{"error": "unstable", …}` on stdout), 1 anything else (I/O).
use crate::input::{apply_set, load_file, params_from_map, Accuracy};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Map};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use vesicle_lbm::params::ParamError;
use vesicle_lbm::{Checkpoint, CoreError, Observer, Params, Progress, Simulation};

/// Arguments of `rheosweep run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// A preset from configs/presets/runs/ (see `rheosweep presets`).
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML or JSON file of parameters (applied after the preset).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// KEY=VALUE overrides, applied last (repeatable), e.g. --set lambda=4 --set collision=bgk.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// draft | standard | paper: the resolution when r0 is not given.
    #[arg(long)]
    pub accuracy: Option<String>,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write result.json, series.csv, VTK files per snapshot and vesicles.svg into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Checkpoint file: resumed from if it exists, rewritten every --checkpoint-every seconds.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 60.0)]
    pub checkpoint_every: f64,
}

/// Assembles the parameters: preset, then file, then accuracy (r0 if unset), then --set.
pub fn assemble(a: &RunArgs) -> Result<Params, Vec<ParamError>> {
    let one = |field: &str, e: anyhow::Error| vec![ParamError::new(field, format!("{e:#}"))];
    let mut map = Map::new();
    if let Some(name) = &a.preset {
        map.extend(crate::presets::run_preset(name).map_err(|e| one("--preset", e))?);
    }
    if let Some(path) = &a.params {
        map.extend(load_file(path).map_err(|e| one("--params", e))?);
    }
    for kv in &a.set {
        apply_set(&mut map, kv).map_err(|e| vec![e])?;
    }
    if let Some(acc) = &a.accuracy {
        let acc = Accuracy::parse(acc).ok_or_else(|| {
            vec![ParamError::new("--accuracy", format!("must be draft, standard or paper, got {acc:?}"))]
        })?;
        acc.apply(&mut map);
    }
    params_from_map(&map, "")
}

struct Bar {
    bar: ProgressBar,
    checkpoint: Option<(PathBuf, f64, Instant)>,
}

impl Observer for Bar {
    fn on_sample(&mut self, p: &Progress) -> ControlFlow<()> {
        self.bar.set_position(p.step);
        let eta = p.eta.map_or("—".to_string(), |e| format!("{e:.4}"));
        self.bar.set_message(format!("γt {:.1}/{:.1}  η* {:.5}  η {eta}", p.strain, p.strain_end, p.eta_star));
        ControlFlow::Continue(())
    }
    fn checkpoint_due(&mut self, _p: &Progress) -> bool {
        self.checkpoint.as_ref().is_some_and(|(_, every, last)| last.elapsed().as_secs_f64() >= *every)
    }
    fn on_checkpoint(&mut self, c: &Checkpoint) {
        if let Some((path, _, last)) = &mut self.checkpoint {
            if let Err(e) = write_checkpoint(path, c) {
                self.bar.println(format!("warning: checkpoint not written: {e:#}"));
            }
            *last = Instant::now();
        }
    }
}

fn write_checkpoint(path: &std::path::Path, c: &Checkpoint) -> anyhow::Result<()> {
    crate::output::write_atomic(path, &serde_json::to_vec(c)?)?;
    Ok(())
}

fn invalid(errors: &[ParamError]) -> ExitCode {
    for e in errors {
        eprintln!("error: {}: {}", e.field, e.message);
    }
    ExitCode::from(2)
}

/// Runs the command.
pub fn run(a: &RunArgs) -> ExitCode {
    let params = match assemble(a) {
        Ok(p) => p,
        Err(e) => return invalid(&e),
    };
    let resumed = a
        .checkpoint
        .as_ref()
        .filter(|p| p.exists())
        .map(|p| -> anyhow::Result<Checkpoint> { Ok(serde_json::from_slice(&std::fs::read(p)?)?) });
    let sim = match resumed {
        Some(Ok(cp)) if cp.params == params => Simulation::resume(&cp),
        Some(Ok(_)) => {
            eprintln!("error: --checkpoint: the checkpoint was written for other parameters");
            return ExitCode::from(2);
        }
        Some(Err(e)) => {
            eprintln!("error: --checkpoint: {e:#}");
            return ExitCode::from(2);
        }
        None => Simulation::new(params),
    };
    let mut sim = match sim {
        Ok(s) => s,
        Err(CoreError::Invalid(e)) => return invalid(&e),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    let d = sim.derived().clone();
    let bar = ProgressBar::new(d.steps_total);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {percent:>3}%  {msg}  ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let mut obs = Bar { bar, checkpoint: a.checkpoint.clone().map(|p| (p, a.checkpoint_every, Instant::now())) };
    let outcome = sim.run(&mut obs);
    obs.bar.finish_and_clear();
    match outcome {
        Ok(out) => {
            if let Some(dir) = &a.out {
                match crate::output::write_all(dir, &out) {
                    Ok(files) => eprintln!("wrote {} files to {}", files.len(), dir.display()),
                    Err(e) => {
                        eprintln!("error: writing {}: {e:#}", dir.display());
                        return ExitCode::from(1);
                    }
                }
            }
            let r = &out.result;
            if a.json {
                println!("{}", serde_json::to_string(r).expect("result serialises"));
            } else {
                let eta = r.eta.map_or("—".into(), |e| format!("{e:.4} ± {:.4}", r.eta_stderr.unwrap_or(f64::NAN)));
                println!(
                    "η = {eta}   η*/η0 = {:.6}   regime {:?}   θ = {}   δ/R0 = {}   {} steps in {:.1} s ({:.1} MLUPS)",
                    r.eta_star,
                    r.regime,
                    r.theta_mean.map_or("—".into(), |t| format!("{t:.2}°")),
                    r.free_layer.map_or("—".into(), |f| format!("{f:.3}")),
                    r.steps,
                    r.wall_seconds,
                    r.mlups
                );
            }
            if let Some(cp) = &a.checkpoint {
                let _ = std::fs::remove_file(cp);
            }
            ExitCode::SUCCESS
        }
        Err(CoreError::Unstable { reason, step, message }) => {
            println!("{}", json!({"error": "unstable", "reason": reason.code(), "step": step, "message": message}));
            if !a.json {
                eprintln!("unstable at step {step} ({}): {message}", reason.code());
            }
            ExitCode::from(3)
        }
        Err(CoreError::Invalid(e)) => invalid(&e),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
