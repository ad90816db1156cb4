//! `rheosweep slurm-script`: a Slurm job-array batch script that runs `rheosweep worker --once`
//! on each of `--nodes` array tasks against the configured database. Slurm sends SIGTERM
//! `--grace` seconds before the time limit (`#SBATCH --signal=B:TERM@…`); the script `exec`s the
//! worker so the signal reaches it, and the worker checkpoints, releases its jobs and exits.
use crate::config::{redact_url, Overrides};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rheosweep slurm-script`.
#[derive(Args, Debug)]
pub struct SlurmArgs {
    /// Array tasks (one node each).
    #[arg(long)]
    pub nodes: u32,
    /// Job threads per node (`--cpus-per-task`).
    #[arg(long, default_value_t = 1)]
    pub workers_per_node: u32,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account.
    #[arg(long)]
    pub account: Option<String>,
    /// Time limit per task, [D-]HH:MM:SS.
    #[arg(long, default_value = "01:00:00")]
    pub time: String,
    /// Seconds before the time limit at which Slurm sends SIGTERM (time to checkpoint).
    #[arg(long, default_value_t = 120)]
    pub grace: u32,
    /// Configuration file (for the database URL).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Database URL of the server (default: the configuration's). A password in it is not
    /// written into the script: keep it in ~/.pgpass or PGPASSWORD on the nodes.
    #[arg(long)]
    pub database: Option<String>,
    /// The rheosweep binary as the nodes see it (default: this one).
    #[arg(long)]
    pub binary: Option<PathBuf>,
}

/// Errors in the script's arguments, naming the flag.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SlurmError {
    /// A flag's value is out of range or malformed.
    #[error("--{flag}: {message}")]
    Invalid {
        /// The flag.
        flag: &'static str,
        /// What is wrong.
        message: String,
    },
}

fn invalid(flag: &'static str, message: impl Into<String>) -> SlurmError {
    SlurmError::Invalid { flag, message: message.into() }
}

/// Whether `t` is a Slurm time limit of the form [D-]HH:MM:SS.
fn valid_time(t: &str) -> bool {
    let (days, hms) = match t.split_once('-') {
        Some((d, rest)) => (Some(d), rest),
        None => (None, t),
    };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let parts: Vec<&str> = hms.split(':').collect();
    days.is_none_or(digits)
        && parts.len() == 3
        && parts.iter().all(|p| digits(p))
        && parts[1].len() == 2
        && parts[2].len() == 2
        && parts[1] < "60"
        && parts[2] < "60"
}

/// A word safe in a single-quoted shell string.
fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The URL without its password (the nodes read it from ~/.pgpass or PGPASSWORD).
fn without_password(url: &str) -> (String, bool) {
    let redacted = redact_url(url);
    if redacted == url {
        return (url.to_string(), false);
    }
    (redacted.replacen(":<redacted>@", "@", 1), true)
}

/// The batch script.
pub fn script(a: &SlurmArgs, database: &str, binary: &str) -> Result<String, SlurmError> {
    if a.nodes == 0 || a.nodes > 10_000 {
        return Err(invalid("nodes", format!("{} is not in 1..=10000", a.nodes)));
    }
    if a.workers_per_node == 0 || a.workers_per_node > 1024 {
        return Err(invalid("workers-per-node", format!("{} is not in 1..=1024", a.workers_per_node)));
    }
    if !valid_time(&a.time) {
        return Err(invalid("time", format!("{:?} is not [D-]HH:MM:SS", a.time)));
    }
    let name_ok = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_alphanumeric() || b"_-,.".contains(&b));
    for (flag, v) in [("partition", &a.partition), ("account", &a.account)] {
        if let Some(v) = v {
            if !name_ok(v) {
                return Err(invalid(flag, format!("{v:?} holds characters Slurm names do not")));
            }
        }
    }
    let (url, _) = without_password(database);
    let w = a.workers_per_node;
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# rheosweep workers as a Slurm job array: {} task(s), {w} job thread(s) each.\n# Submit with: sbatch <this file>\n",
        a.nodes
    ));
    s.push_str("#SBATCH --job-name=rheosweep-worker\n");
    s.push_str(&format!("#SBATCH --array=0-{}\n", a.nodes - 1));
    s.push_str("#SBATCH --nodes=1\n#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={w}\n"));
    s.push_str(&format!("#SBATCH --time={}\n", a.time));
    if let Some(p) = &a.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(acc) = &a.account {
        s.push_str(&format!("#SBATCH --account={acc}\n"));
    }
    s.push_str(&format!("#SBATCH --signal=B:TERM@{}\n", a.grace));
    s.push_str("#SBATCH --output=rheosweep-worker-%A_%a.log\n");
    s.push_str("set -euo pipefail\n\n");
    s.push_str("# The server's database. Its password, if any, belongs in ~/.pgpass or PGPASSWORD, not here.\n");
    s.push_str(&format!(
        "export RHEOSWEEP_DATABASE_URL=\"${{RHEOSWEEP_DATABASE_URL:-{}}}\"\n",
        url.replace('"', "%22")
    ));
    s.push_str(&format!(
        "# Slurm sends SIGTERM {} s before the time limit; exec makes the worker the batch shell's\n\
         # process, so the signal reaches it: it checkpoints into the database, releases its jobs\n\
         # and exits, and any other worker resumes them. --once ends the task when the queue is empty.\n",
        a.grace
    ));
    s.push_str(&format!("exec {} worker --workers {w} --once\n", shell_quote(binary)));
    Ok(s)
}

/// Runs the command.
pub fn run(a: &SlurmArgs) -> ExitCode {
    let flags = Overrides { bind: None, database: a.database.clone(), workers: None };
    let cfg = match super::serve::load_config(a.config.as_deref(), &flags) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let binary = match &a.binary {
        Some(b) => b.clone(),
        None => std::env::current_exe().unwrap_or_else(|_| PathBuf::from("rheosweep")),
    };
    match script(a, &cfg.database, &binary.to_string_lossy()) {
        Ok(s) => {
            if without_password(&cfg.database).1 {
                eprintln!(
                    "note: the database password is not written into the script; put it in ~/.pgpass on the nodes"
                );
            }
            if cfg.database.starts_with("sqlite") {
                eprintln!("note: {} is SQLite: workers on other hosts need PostgreSQL", cfg.database);
            }
            print!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> SlurmArgs {
        SlurmArgs {
            nodes: 4,
            workers_per_node: 8,
            partition: Some("compute".into()),
            account: None,
            time: "02:00:00".into(),
            grace: 120,
            config: None,
            database: None,
            binary: None,
        }
    }

    #[test]
    fn the_script_holds_the_array_limits_signal_and_worker_line() {
        let s = script(&args(), "postgres://rs:pw@db:5432/rs", "/opt/rheo sweep/rheosweep").unwrap();
        for line in [
            "#SBATCH --array=0-3",
            "#SBATCH --cpus-per-task=8",
            "#SBATCH --time=02:00:00",
            "#SBATCH --partition=compute",
            "#SBATCH --signal=B:TERM@120",
            "exec '/opt/rheo sweep/rheosweep' worker --workers 8 --once",
        ] {
            assert!(s.lines().any(|l| l == line), "missing {line:?} in\n{s}");
        }
        assert!(!s.contains("pw"), "the password must not be written into the script");
        assert!(s.contains("postgres://rs@db:5432/rs"));
    }

    #[test]
    fn bad_flags_are_named() {
        let mut a = args();
        a.time = "2h".into();
        assert!(matches!(script(&a, "postgres://db/rs", "rheosweep"), Err(SlurmError::Invalid { flag: "time", .. })));
        a.time = "1-00:61:00".into();
        assert!(script(&a, "postgres://db/rs", "rheosweep").is_err());
        a.time = "1-10:00:00".into();
        assert!(script(&a, "postgres://db/rs", "rheosweep").is_ok());
        a.nodes = 0;
        assert!(matches!(script(&a, "postgres://db/rs", "rheosweep"), Err(SlurmError::Invalid { flag: "nodes", .. })));
        let mut a = args();
        a.partition = Some("a;rm -rf".into());
        assert!(matches!(
            script(&a, "postgres://db/rs", "rheosweep"),
            Err(SlurmError::Invalid { flag: "partition", .. })
        ));
    }
}
