//! Process metrics for `GET /metrics` (Prometheus text format): lattice updates done by this
//! process's workers and HTTP responses by status. Job counts come from the database.
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Counters shared by the workers and the HTTP layer.
pub struct Metrics {
    lattice_updates: AtomicU64,
    http: Mutex<BTreeMap<u16, u64>>,
    last_scrape: Mutex<(u64, Instant)>,
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics {
            lattice_updates: AtomicU64::new(0),
            http: Mutex::new(BTreeMap::new()),
            last_scrape: Mutex::new((0, Instant::now())),
        }
    }
}

impl Metrics {
    /// Adds lattice updates done by a worker.
    pub fn add_updates(&self, n: u64) {
        self.lattice_updates.fetch_add(n, Ordering::Relaxed);
    }

    /// Counts an HTTP response.
    pub fn count_response(&self, status: u16) {
        *self.http.lock().expect("metrics lock").entry(status).or_default() += 1;
    }

    /// Total lattice updates so far.
    pub fn updates(&self) -> u64 {
        self.lattice_updates.load(Ordering::Relaxed)
    }

    /// Lattice updates per second since the previous call (or since start).
    pub fn updates_rate(&self) -> f64 {
        let now = self.updates();
        let mut last = self.last_scrape.lock().expect("metrics lock");
        let dt = last.1.elapsed().as_secs_f64();
        let rate = if dt > 0.0 { (now - last.0) as f64 / dt } else { 0.0 };
        *last = (now, Instant::now());
        rate
    }

    /// HTTP responses by status so far.
    pub fn responses(&self) -> BTreeMap<u16, u64> {
        self.http.lock().expect("metrics lock").clone()
    }
}
