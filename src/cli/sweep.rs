//! `rheosweep sweep submit|status|curve|cancel`: a client of a running server
//! (`--server URL` or RHEOSWEEP_SERVER; `--token` or RHEOSWEEP_API_TOKEN).
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Connection options.
#[derive(Args, Debug, Clone)]
pub struct Conn {
    /// Server URL.
    #[arg(long, env = "RHEOSWEEP_SERVER", default_value = "http://127.0.0.1:8080", global = true)]
    pub server: String,
    /// Bearer token for mutating requests.
    #[arg(long, env = "RHEOSWEEP_API_TOKEN", global = true, hide_env_values = true)]
    pub token: Option<String>,
}

/// Client commands.
#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Submit a sweep from a TOML or JSON file (name, base, axes, priority, accuracy).
    Submit {
        /// The sweep file.
        file: PathBuf,
        /// Validate and estimate only (nothing is stored).
        #[arg(long)]
        dry_run: bool,
        /// Watch it to completion with a progress bar.
        #[arg(long)]
        watch: bool,
        /// Print the server's JSON answer.
        #[arg(long)]
        json: bool,
    },
    /// Show a sweep's counts and progress.
    Status {
        /// Sweep id.
        id: String,
        /// Follow with a progress bar until it is done.
        #[arg(long)]
        watch: bool,
        /// Print the server's JSON answer.
        #[arg(long)]
        json: bool,
    },
    /// Print a curve (JSON, or CSV with --csv).
    Curve {
        /// Sweep id.
        id: String,
        /// x axis (default: the sweep's first axis).
        #[arg(long)]
        x: Option<String>,
        /// eta | eta_star | theta_mean | free_layer | tumbling_fraction.
        #[arg(long, default_value = "eta")]
        y: String,
        /// `seed` to average replicate seeds.
        #[arg(long)]
        aggregate: Option<String>,
        /// CSV instead of JSON.
        #[arg(long)]
        csv: bool,
    },
    /// Cancel a sweep.
    Cancel {
        /// Sweep id.
        id: String,
    },
}

/// Arguments of `rheosweep sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    conn: Conn,
    #[command(subcommand)]
    command: SweepCommand,
}

pub(crate) enum Failure {
    /// The server answered 4xx/5xx (exit 2 for 4xx).
    Http(u16, Value),
    /// Anything else (exit 1).
    Other(String),
}

pub(crate) struct Client {
    base: String,
    token: Option<String>,
    agent: ureq::Agent,
}

impl Client {
    pub(crate) fn new(c: &Conn) -> Self {
        let agent = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(60)))
            .build()
            .into();
        Client { base: c.server.trim_end_matches('/').to_string(), token: c.token.clone(), agent }
    }

    fn answer(&self, r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Result<String, Failure> {
        let mut r = r.map_err(|e| Failure::Other(format!("{}: {e}", self.base)))?;
        let status = r.status().as_u16();
        let text = r.body_mut().read_to_string().map_err(|e| Failure::Other(e.to_string()))?;
        if status >= 400 {
            return Err(Failure::Http(status, serde_json::from_str(&text).unwrap_or(Value::String(text))));
        }
        Ok(text)
    }

    pub(crate) fn get(&self, path: &str) -> Result<String, Failure> {
        self.answer(self.agent.get(format!("{}{path}", self.base)).call())
    }

    pub(crate) fn get_json(&self, path: &str) -> Result<Value, Failure> {
        serde_json::from_str(&self.get(path)?).map_err(|e| Failure::Other(format!("bad JSON from the server: {e}")))
    }

    pub(crate) fn post_json(&self, path: &str, body: &Value) -> Result<Value, Failure> {
        let mut req = self.agent.post(format!("{}{path}", self.base)).header("content-type", "application/json");
        if let Some(t) = &self.token {
            req = req.header("authorization", &format!("Bearer {t}"));
        }
        let text = self.answer(req.send(body.to_string()))?;
        serde_json::from_str(&text).map_err(|e| Failure::Other(format!("bad JSON from the server: {e}")))
    }
}

pub(crate) fn counts_line(v: &Value) -> String {
    let c = &v["counts"];
    format!(
        "{} queued, {} running, {} succeeded, {} failed, {} cancelled",
        c["queued"], c["running"], c["succeeded"], c["failed"], c["cancelled"]
    )
}

fn watch(client: &Client, id: &str) -> Result<Value, Failure> {
    let bar = ProgressBar::new(1000);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {percent:>3}%  {msg}  ETA {eta}")
            .expect("template")
            .progress_chars("=> "),
    );
    loop {
        let v = client.get_json(&format!("/api/sweeps/{id}"))?;
        let p = v["progress"].as_f64().unwrap_or(0.0);
        bar.set_position((p * 1000.0) as u64);
        bar.set_message(counts_line(&v));
        if p >= 1.0 {
            bar.finish_and_clear();
            return Ok(v);
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

fn run_command(a: &SweepArgs) -> Result<(), Failure> {
    let client = Client::new(&a.conn);
    match &a.command {
        SweepCommand::Submit { file, dry_run, watch: w, json } => {
            let body = crate::input::load_file(file).map_err(|e| Failure::Other(format!("{e:#}")))?;
            let path = if *dry_run { "/api/sweeps?dry_run=true" } else { "/api/sweeps" };
            let v = client.post_json(path, &Value::Object(body))?;
            if *json {
                println!("{v}");
            } else if *dry_run {
                println!(
                    "{} jobs, {} cached, about {:.0} CPU seconds",
                    v["jobs"],
                    v["cached"],
                    v["estimated_cpu_seconds"].as_f64().unwrap_or(0.0)
                );
            } else {
                println!("{}", v["id"].as_str().unwrap_or(""));
                eprintln!("submitted: {} jobs, {} cached", v["jobs"], v["cached"]);
            }
            for w in v["warnings"].as_array().into_iter().flatten() {
                eprintln!("warning: {}", w.as_str().unwrap_or(""));
            }
            if *w && !*dry_run {
                let done = watch(&client, v["id"].as_str().unwrap_or(""))?;
                eprintln!("done: {}", counts_line(&done));
            }
        }
        SweepCommand::Status { id, watch: w, json } => {
            let v = if *w { watch(&client, id)? } else { client.get_json(&format!("/api/sweeps/{id}"))? };
            if *json {
                println!("{v}");
            } else {
                println!(
                    "{} ({}): {:.1} % — {}",
                    v["name"].as_str().unwrap_or(""),
                    v["id"].as_str().unwrap_or(""),
                    100.0 * v["progress"].as_f64().unwrap_or(0.0),
                    counts_line(&v)
                );
            }
        }
        SweepCommand::Curve { id, x, y, aggregate, csv } => {
            let x = match x {
                Some(x) => x.clone(),
                None => {
                    let v = client.get_json(&format!("/api/sweeps/{id}"))?;
                    v["axes"]
                        .as_object()
                        .and_then(|a| a.keys().next().cloned())
                        .ok_or(Failure::Other("the sweep has no axes".into()))?
                }
            };
            let mut path = format!("/api/sweeps/{id}/curve?x={x}&y={y}");
            if let Some(ag) = aggregate {
                path.push_str(&format!("&aggregate={ag}"));
            }
            if *csv {
                path.push_str("&format=csv");
            }
            print!("{}", client.get(&path)?);
            if !*csv {
                println!();
            }
        }
        SweepCommand::Cancel { id } => {
            let v = client.post_json(&format!("/api/sweeps/{id}/cancel"), &Value::Object(Default::default()))?;
            println!("cancelled: {}", counts_line(&v));
        }
    }
    Ok(())
}

/// Runs the command.
pub fn run(a: &SweepArgs) -> ExitCode {
    match run_command(a) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Http(status, v)) => {
            let field = v["field"].as_str().map(|f| format!("{f}: ")).unwrap_or_default();
            eprintln!("error ({status}): {field}{}", v["message"].as_str().unwrap_or(&v.to_string()));
            for e in v["errors"].as_array().into_iter().flatten().skip(1) {
                eprintln!("error: {}: {}", e["field"].as_str().unwrap_or(""), e["message"].as_str().unwrap_or(""));
            }
            ExitCode::from(if status < 500 { 2 } else { 1 })
        }
        Err(Failure::Other(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}
