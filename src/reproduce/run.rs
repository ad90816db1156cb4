//! Computing a figure's points: in-process (`--local`) or through a running server.
use super::{Figure, Kind, PointOut};
use crate::cli::sweep::{Client, Conn, Failure};
use crate::sweep::{expand, parse_spec, Limits, Point};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Duration;
use vesicle_lbm::simulation::Snapshot;
use vesicle_lbm::{Observer, Outcome, Progress, Simulation};

/// Limits for the in-process path (the server applies its own).
const LOCAL_LIMITS: Limits = Limits { max_jobs_per_sweep: 10_000, max_cells: 16_000_000 };

fn bar(len: u64, msg: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise} (eta {eta})")
            .expect("template")
            .progress_chars("=> "),
    );
    b.set_message(msg.to_string());
    b
}

/// The snapshots of `out` nearest each wanted strain.
fn pick_snapshots(all: &[Snapshot], wanted: &[f64]) -> Vec<Snapshot> {
    wanted
        .iter()
        .filter_map(|t| all.iter().min_by(|a, b| (a.strain - t).abs().total_cmp(&(b.strain - t).abs())).cloned())
        .collect()
}

/// What a cached point keeps (fields only where the figure needs them).
fn keep(fig: &Figure, out: Outcome) -> (Value, Option<vesicle_lbm::simulation::Series>, Vec<Snapshot>) {
    let result = serde_json::to_value(&out.result).unwrap_or(Value::Null);
    // The series is kept for every kind: the cache is shared between figures (fig3's points
    // are fig6's), and `plot::write` leaves it out of the JSON of curve figures.
    let series = Some(out.series);
    let snaps = if fig.kind == Kind::Snapshots { pick_snapshots(&out.snapshots, &fig.snapshots) } else { Vec::new() };
    (result, series, snaps)
}

struct Tick<'a> {
    total_steps: &'a AtomicUsize,
    last: u64,
    bar: &'a ProgressBar,
}

impl Observer for Tick<'_> {
    fn on_sample(&mut self, p: &Progress) -> std::ops::ControlFlow<()> {
        let d = p.step.saturating_sub(self.last);
        self.last = p.step;
        let done = self.total_steps.fetch_add(d as usize, Ordering::Relaxed) + d as usize;
        self.bar.set_position(done as u64);
        std::ops::ControlFlow::Continue(())
    }
}

/// Runs every point in-process on `jobs` threads; finished points are cached in `cache`
/// (by job identity), so an interrupted reproduction continues where it stopped.
pub fn local(fig: &Figure, name: &str, accuracy: &str, jobs: usize, cache: &Path) -> anyhow::Result<Vec<PointOut>> {
    std::fs::create_dir_all(cache)?;
    let mut todo: Vec<(String, Point)> = Vec::new();
    for i in 0..fig.sweep.len() {
        let spec = parse_spec(&fig.spec(name, i, accuracy), &LOCAL_LIMITS).map_err(fmt_errors)?;
        for p in expand(&spec, &LOCAL_LIMITS).map_err(fmt_errors)? {
            todo.push((fig.sweep[i].label.clone(), p));
        }
    }
    let steps: u64 = todo.iter().map(|(_, p)| p.derived.steps_total).sum();
    let b = bar(steps, &format!("{name} ({} runs, local)", todo.len()));
    let total = AtomicUsize::new(0);
    let next = AtomicUsize::new(0);
    let outs: Mutex<Vec<Option<PointOut>>> = Mutex::new(vec![None; todo.len()]);
    let errs: Mutex<Vec<String>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some((label, p)) = todo.get(i) else { break };
                let file = cache.join(format!("{}.json", p.identity));
                let cached = std::fs::read(&file).ok().and_then(|b| serde_json::from_slice::<PointOut>(&b).ok());
                let point = match cached {
                    Some(mut c) => {
                        total.fetch_add(p.derived.steps_total as usize, Ordering::Relaxed);
                        c.sweep = label.clone();
                        c.coords = p.coords.clone();
                        c
                    }
                    None => {
                        let run = Simulation::new(p.params.clone())
                            .and_then(|mut sim| sim.run(&mut Tick { total_steps: &total, last: 0, bar: &b }));
                        match run {
                            Ok(out) => {
                                let (result, series, snapshots) = keep(fig, out);
                                let po = PointOut {
                                    sweep: label.clone(),
                                    coords: p.coords.clone(),
                                    params: serde_json::to_value(&p.params).unwrap_or(Value::Null),
                                    result,
                                    series,
                                    snapshots,
                                };
                                if let Ok(body) = serde_json::to_vec(&po) {
                                    if crate::output::write_atomic(&file, &body).is_err() {
                                        b.println(format!("warning: could not cache {}", file.display()));
                                    }
                                }
                                po
                            }
                            Err(e) => {
                                errs.lock().expect("errors").push(format!("{label} {:?}: {e}", p.coords));
                                continue;
                            }
                        }
                    }
                };
                b.set_position(total.load(Ordering::Relaxed) as u64);
                outs.lock().expect("outs")[i] = Some(point);
            });
        }
    });
    b.finish_and_clear();
    let errs = errs.into_inner().expect("errors");
    if !errs.is_empty() {
        anyhow::bail!("{} run(s) failed:\n{}", errs.len(), errs.join("\n"));
    }
    Ok(outs.into_inner().expect("outs").into_iter().flatten().collect())
}

fn fmt_errors(e: Vec<crate::input::FieldError>) -> anyhow::Error {
    anyhow::anyhow!("{}", e.iter().map(|e| format!("{}: {}", e.field, e.message)).collect::<Vec<_>>().join("; "))
}

fn http(e: Failure) -> anyhow::Error {
    match e {
        Failure::Http(status, v) => anyhow::anyhow!(
            "server answered {status}: {}{}",
            v["field"].as_str().map(|f| format!("{f}: ")).unwrap_or_default(),
            v["message"].as_str().unwrap_or(&v.to_string())
        ),
        Failure::Other(m) => anyhow::anyhow!("{m}"),
    }
}

/// Submits the figure's sweeps to a server, waits with a progress bar, and fetches the points.
pub fn server(fig: &Figure, name: &str, accuracy: &str, conn: &Conn) -> anyhow::Result<Vec<PointOut>> {
    let client = Client::new(conn);
    let mut ids = Vec::new();
    for i in 0..fig.sweep.len() {
        let v = client.post_json("/api/sweeps", &fig.spec(name, i, accuracy)).map_err(http)?;
        let id = v["id"].as_str().unwrap_or_default().to_string();
        eprintln!("{name}: sweep {id} ({}): {} jobs, {} cached", fig.sweep[i].label, v["jobs"], v["cached"]);
        ids.push(id);
    }
    let b = bar(1000, &format!("{name} (server)"));
    loop {
        let mut p = 0.0;
        let mut failed = 0;
        for id in &ids {
            let v = client.get_json(&format!("/api/sweeps/{id}")).map_err(http)?;
            p += v["progress"].as_f64().unwrap_or(0.0) / ids.len() as f64;
            failed += v["counts"]["failed"].as_u64().unwrap_or(0) + v["counts"]["cancelled"].as_u64().unwrap_or(0);
        }
        b.set_position((p * 1000.0) as u64);
        if failed > 0 {
            b.finish_and_clear();
            anyhow::bail!("{failed} job(s) of {name} failed or were cancelled; see the dashboard");
        }
        if p >= 1.0 - 1e-12 {
            break;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    b.finish_and_clear();
    let mut out = Vec::new();
    for (i, id) in ids.iter().enumerate() {
        let v = client.get_json(&format!("/api/sweeps/{id}")).map_err(http)?;
        for job in v["jobs"].as_array().into_iter().flatten().filter_map(|j| j.as_str()) {
            let j = client.get_json(&format!("/api/jobs/{job}")).map_err(http)?;
            let params = j["params"].clone();
            let coords =
                fig.sweep[i].axes.keys().map(|k| (k.clone(), params.get(k).cloned().unwrap_or(Value::Null))).collect();
            let series = if fig.kind == Kind::Series {
                Some(serde_json::from_value(client.get_json(&format!("/api/jobs/{job}/series")).map_err(http)?)?)
            } else {
                None
            };
            let mut snapshots = Vec::new();
            for t in &fig.snapshots {
                let s =
                    client.get_json(&format!("/api/jobs/{job}/snapshot?strain={t}&fields=pressure")).map_err(http)?;
                snapshots.push(serde_json::from_value(s)?);
            }
            out.push(PointOut {
                sweep: fig.sweep[i].label.clone(),
                coords,
                params,
                result: j["result"].clone(),
                series,
                snapshots,
            });
        }
    }
    Ok(out)
}
