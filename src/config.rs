//! Server configuration: built-in defaults, then a TOML file (configs/default.toml or
//! `--config`), then `RHEOSWEEP_*` environment variables, then command-line flags.
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The effective configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Listen address (`RHEOSWEEP_BIND`).
    pub bind: String,
    /// Database URL (`RHEOSWEEP_DATABASE_URL`): `sqlite://PATH` (created with its folder) or
    /// `postgres://USER[:PASSWORD]@HOST[:PORT]/DB` (the database must exist).
    pub database: String,
    /// Worker threads, one job each (`RHEOSWEEP_WORKERS`); default: the number of cores.
    pub workers: Option<usize>,
    /// Bearer token for mutating endpoints (`RHEOSWEEP_API_TOKEN`); required off loopback.
    pub api_token: Option<String>,
    /// Seconds between checkpoints of a running job (`RHEOSWEEP_CHECKPOINT_EVERY_S`).
    pub checkpoint_every_s: f64,
    /// Lease length in seconds (`RHEOSWEEP_LEASE_S`); renewed every `progress_every_s`.
    pub lease_s: f64,
    /// Seconds between progress writes / lease renewals / cancellation checks of a job.
    pub progress_every_s: f64,
    /// Seconds between reaper passes (re-queue jobs whose lease expired).
    pub reap_every_s: f64,
    /// Largest number of jobs in one sweep (`RHEOSWEEP_MAX_JOBS_PER_SWEEP`).
    pub max_jobs_per_sweep: usize,
    /// Largest lattice per job, nodes (`RHEOSWEEP_MAX_CELLS`).
    pub max_cells: usize,
    /// Largest request body, bytes (`RHEOSWEEP_MAX_BODY_BYTES`).
    pub max_body_bytes: usize,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            bind: "127.0.0.1:8080".into(),
            database: "sqlite://data/rheosweep.sqlite".into(),
            workers: None,
            api_token: None,
            checkpoint_every_s: 60.0,
            lease_s: 30.0,
            progress_every_s: 0.5,
            reap_every_s: 5.0,
            max_jobs_per_sweep: 1000,
            max_cells: 1_000_000,
            max_body_bytes: 1 << 20,
        }
    }
}

/// A database URL with its password (if any) replaced by `<redacted>`, for logs and errors.
pub fn redact_url(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else { return url.to_string() };
    let (authority, tail) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
    match authority.rsplit_once('@') {
        Some((userinfo, host)) => match userinfo.split_once(':') {
            Some((user, _password)) => format!("{scheme}://{user}:<redacted>@{host}{tail}"),
            None => url.to_string(),
        },
        None => url.to_string(),
    }
}

/// Flags of `rheosweep serve` that override the rest.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--bind`.
    pub bind: Option<String>,
    /// `--database`.
    pub database: Option<String>,
    /// `--workers`.
    pub workers: Option<usize>,
}

impl Config {
    /// Layers: defaults ← file (if it exists; an explicit `--config` must exist) ← environment ← flags.
    pub fn load(
        file: Option<&Path>,
        env: impl Fn(&str) -> Option<String>,
        flags: &Overrides,
    ) -> anyhow::Result<Config> {
        let mut c = match file {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| anyhow::anyhow!("--config {}: {e}", p.display()))?;
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?
            }
            None => match std::fs::read_to_string("configs/default.toml") {
                Ok(text) => toml::from_str(&text).map_err(|e| anyhow::anyhow!("configs/default.toml: {e}"))?,
                Err(_) => Config::default(),
            },
        };
        let num = |k: &str| -> anyhow::Result<Option<f64>> {
            env(k).map(|v| v.parse::<f64>().map_err(|_| anyhow::anyhow!("{k}={v:?} is not a number"))).transpose()
        };
        if let Some(v) = env("RHEOSWEEP_BIND") {
            c.bind = v;
        }
        if let Some(v) = env("RHEOSWEEP_DATABASE_URL") {
            c.database = v;
        }
        if let Some(v) = num("RHEOSWEEP_WORKERS")? {
            c.workers = Some(v as usize);
        }
        if let Some(v) = env("RHEOSWEEP_API_TOKEN").filter(|v| !v.is_empty()) {
            c.api_token = Some(v);
        }
        if let Some(v) = num("RHEOSWEEP_CHECKPOINT_EVERY_S")? {
            c.checkpoint_every_s = v;
        }
        if let Some(v) = num("RHEOSWEEP_LEASE_S")? {
            c.lease_s = v;
        }
        if let Some(v) = num("RHEOSWEEP_PROGRESS_EVERY_S")? {
            c.progress_every_s = v;
        }
        if let Some(v) = num("RHEOSWEEP_REAP_EVERY_S")? {
            c.reap_every_s = v;
        }
        if let Some(v) = num("RHEOSWEEP_MAX_JOBS_PER_SWEEP")? {
            c.max_jobs_per_sweep = v as usize;
        }
        if let Some(v) = num("RHEOSWEEP_MAX_CELLS")? {
            c.max_cells = v as usize;
        }
        if let Some(v) = num("RHEOSWEEP_MAX_BODY_BYTES")? {
            c.max_body_bytes = v as usize;
        }
        if let Some(v) = &flags.bind {
            c.bind = v.clone();
        }
        if let Some(v) = &flags.database {
            c.database = v.clone();
        }
        if let Some(v) = flags.workers {
            c.workers = Some(v);
        }
        c.validate()?;
        Ok(c)
    }

    /// Sanity of the values.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(self.lease_s > 0.0 && self.lease_s.is_finite(), "lease_s must be > 0");
        anyhow::ensure!(
            self.progress_every_s > 0.0 && self.progress_every_s < self.lease_s,
            "progress_every_s must be in (0, lease_s)"
        );
        anyhow::ensure!(self.checkpoint_every_s > 0.0, "checkpoint_every_s must be > 0");
        anyhow::ensure!(self.reap_every_s > 0.0, "reap_every_s must be > 0");
        anyhow::ensure!(self.max_jobs_per_sweep >= 1, "max_jobs_per_sweep must be ≥ 1");
        Ok(())
    }

    /// Worker threads to start.
    pub fn worker_count(&self) -> usize {
        self.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
    }

    /// The configuration with the token hidden, for the start-up log.
    pub fn redacted(&self) -> Config {
        Config {
            api_token: self.api_token.as_ref().map(|_| "<set>".into()),
            database: redact_url(&self.database),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_in_database_urls_are_redacted() {
        assert_eq!(
            redact_url("postgres://rs:s3cr@t@db.example:5432/rs"),
            "postgres://rs:<redacted>@db.example:5432/rs"
        );
        assert_eq!(redact_url("postgres://rs@db/rs"), "postgres://rs@db/rs");
        assert_eq!(redact_url("sqlite://data/x.sqlite"), "sqlite://data/x.sqlite");
        assert_eq!(redact_url("sqlite:x.sqlite"), "sqlite:x.sqlite");
    }

    #[test]
    fn layers_apply_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("c.toml");
        std::fs::write(&f, "bind = \"127.0.0.1:9000\"\nworkers = 3\nlease_s = 10.0\n").unwrap();
        let env = |k: &str| match k {
            "RHEOSWEEP_WORKERS" => Some("5".to_string()),
            "RHEOSWEEP_DATABASE_URL" => Some("sqlite:///tmp/x.sqlite".to_string()),
            _ => None,
        };
        let c =
            Config::load(Some(&f), env, &Overrides { bind: Some("127.0.0.1:0".into()), ..Default::default() }).unwrap();
        assert_eq!(c.bind, "127.0.0.1:0"); // flag beats file
        assert_eq!(c.workers, Some(5)); // env beats file
        assert_eq!(c.lease_s, 10.0); // file beats default
        assert_eq!(c.database, "sqlite:///tmp/x.sqlite");
        std::fs::write(&f, "bogus = 1\n").unwrap();
        assert!(Config::load(Some(&f), |_| None, &Overrides::default()).is_err());
    }
}
