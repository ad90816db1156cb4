//! The time series as CSV: strain, eta_star, eta, theta_0 … theta_{N−1} (degrees).
use std::fmt::Write;
use vesicle_lbm::simulation::Series;

/// The CSV text.
pub fn series(s: &Series) -> String {
    let nv = s.theta.first().map_or(0, |t| t.len());
    let mut out = String::from("strain,eta_star,eta");
    for i in 0..nv {
        let _ = write!(out, ",theta_{i}");
    }
    out.push('\n');
    for (i, t) in s.strain.iter().enumerate() {
        let eta = s.eta.as_ref().map_or(String::new(), |e| format!("{}", e[i]));
        let _ = write!(out, "{t},{},{eta}", s.eta_star[i]);
        for th in &s.theta[i] {
            let _ = write!(out, ",{th}");
        }
        out.push('\n');
    }
    out
}
