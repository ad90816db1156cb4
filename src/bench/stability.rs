//! `rheosweep bench stability`: the numerical stability map of issue "Robustness".
//!
//! A grid over Λ, Ca, Re, τ_out, φ and the IBM kernel at R0 = 10, each case capped at 30
//! strain units or 2·10⁵ steps, whichever comes first. Every case ends in exactly one of:
//! `rejected` (the parameter checks refuse it before it runs, with their reason), `completed`
//! (the run's guards held to the end: finite populations, Mach, area and perimeter drift,
//! membranes neither crossed nor through a wall) or `unstable` (a guard fired, with its code).
//! The cap bounds every case, so none can hang.
use serde::{Deserialize, Serialize};
use vesicle_lbm::simulation::CoreError;
use vesicle_lbm::{DeltaKernel, Params, Simulation};

/// Strain cap of a case.
pub const STRAIN_CAP: f64 = 30.0;
/// Step cap of a case.
pub const STEP_CAP: u64 = 200_000;

/// One point of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StabilityCase {
    /// Viscosity contrast.
    pub lambda: f64,
    /// Capillary number.
    pub ca: f64,
    /// Reynolds number.
    pub re: f64,
    /// Outer relaxation time.
    pub tau_out: f64,
    /// Area fraction.
    pub phi: f64,
    /// IBM kernel.
    pub kernel: DeltaKernel,
}

/// How a case ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Verdict {
    /// Refused by the parameter checks.
    Rejected {
        /// The checks' messages.
        reason: String,
    },
    /// Ran to the cap with every guard holding.
    Completed {
        /// Steps run.
        steps: u64,
        /// η*/η0 over the window (finite by the guards).
        eta_star: f64,
        /// Largest relative area change.
        area_drift: f64,
        /// Largest Mach number seen.
        max_mach: f64,
    },
    /// A guard fired.
    Unstable {
        /// Guard code (`non_finite`, `mach`, `area_drift`, …).
        reason: String,
        /// Step it fired at.
        step: u64,
    },
}

impl Verdict {
    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            Verdict::Rejected { .. } => "rejected",
            Verdict::Completed { .. } => "completed",
            Verdict::Unstable { .. } => "unstable",
        }
    }
}

/// The full grid of the issue: Λ × Ca × Re × τ_out × φ × kernel (1800 cases).
pub fn full_grid() -> Vec<StabilityCase> {
    let mut v = Vec::new();
    for kernel in [DeltaKernel::Peskin4, DeltaKernel::Linear2] {
        for phi in [0.025, 0.15, 0.30] {
            for tau_out in [0.51, 0.6, 1.0, 2.0] {
                for re in [0.05, 0.5, 5.0] {
                    for ca in [0.05, 0.5, 10.0, 100.0, 1000.0] {
                        for lambda in [0.1, 1.0, 20.0, 50.0, 100.0] {
                            v.push(StabilityCase { lambda, ca, re, tau_out, phi, kernel });
                        }
                    }
                }
            }
        }
    }
    v
}

/// The parameters of a case, with the strain cap applied. `Err` carries the rejection.
pub fn params(c: &StabilityCase) -> Result<Params, String> {
    let mut p = Params {
        lambda: c.lambda,
        ca: c.ca,
        re: c.re,
        tau_out: c.tau_out,
        phi: Some(c.phi),
        kernel: c.kernel,
        r0: 10.0,
        strain_end: STRAIN_CAP,
        strain_skip: STRAIN_CAP / 3.0,
        min_window: 1.0,
        ..Params::default()
    };
    // κ_P is not an axis of the grid; its default (3) is above linear2's limit (1), which
    // would reject every linear2 case for that alone. Use the kernel's limit when lower.
    p.kappa_p = p.kappa_p.min(vesicle_lbm::params::stiffness_limits(c.kernel).1);
    let d = p.derive().map_err(|e| e.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))?;
    if d.steps_total > STEP_CAP {
        // γ per step in lattice units is the strain per step.
        p.strain_end = STEP_CAP as f64 * d.lat_shear_rate;
        p.strain_skip = p.strain_end / 3.0;
        p.derive().map_err(|e| e.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))?;
    }
    Ok(p)
}

/// Runs one case.
pub fn run(c: &StabilityCase) -> Verdict {
    let p = match params(c) {
        Ok(p) => p,
        Err(reason) => return Verdict::Rejected { reason },
    };
    let out = Simulation::new(p).and_then(|mut s| s.run(&mut ()));
    match out {
        Ok(o) => Verdict::Completed {
            steps: o.result.steps,
            eta_star: o.result.eta_star,
            area_drift: o.result.area_drift,
            max_mach: o.result.max_mach,
        },
        Err(CoreError::Unstable { reason, step, .. }) => Verdict::Unstable { reason: reason.code().to_string(), step },
        Err(CoreError::Invalid(e)) => {
            Verdict::Rejected { reason: e.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; ") }
        }
        // Neither cancellation nor checkpoints happen here; report rather than panic.
        Err(e) => Verdict::Unstable { reason: format!("other: {e}"), step: 0 },
    }
}

/// The short version for CI: 20 chosen cases that reach the strain cap in few steps while
/// still touching every axis's extremes (both kernels, φ up to 30 %, Λ 0.1 … 100, Ca 0.05 …
/// 1000, τ_out 0.51 … 2), and rejections for Mach and stiffness.
pub fn quick_grid() -> Vec<StabilityCase> {
    use DeltaKernel::{Linear2 as L2, Peskin4 as P4};
    let c = |lambda, ca, re, tau_out, phi, kernel| StabilityCase { lambda, ca, re, tau_out, phi, kernel };
    // At R0 = 10 and χ = 0.2, Ma = √3·Re·ν and the cap is 3000/(Re·ν) steps (ν = (τ − ½)/3):
    // Re = 5 with τ = 0.6 reaches γt = 30 in 18 000 steps at Ma = 0.29.
    vec![
        c(1.0, 10.0, 0.5, 1.0, 0.025, P4),
        c(0.1, 10.0, 5.0, 0.6, 0.025, P4),
        c(100.0, 10.0, 5.0, 0.6, 0.025, P4),
        c(20.0, 0.05, 5.0, 0.6, 0.025, P4),
        c(50.0, 1000.0, 5.0, 0.6, 0.025, P4),
        c(1.0, 10.0, 5.0, 0.6, 0.15, P4),
        c(100.0, 0.5, 5.0, 0.6, 0.15, P4),
        c(1.0, 10.0, 5.0, 0.6, 0.30, P4),
        c(20.0, 1000.0, 5.0, 0.6, 0.30, P4),
        c(1.0, 100.0, 0.5, 1.0, 0.30, P4),
        c(20.0, 10.0, 5.0, 0.51, 0.025, P4),
        c(1.0, 10.0, 0.5, 1.0, 0.025, L2),
        c(0.1, 0.5, 5.0, 0.6, 0.025, L2),
        c(100.0, 1000.0, 5.0, 0.6, 0.025, L2),
        c(1.0, 10.0, 5.0, 0.6, 0.15, L2),
        c(50.0, 100.0, 5.0, 0.6, 0.30, L2),
        // Known to blow up (the full map: linear2 at τ_in = ½ + Λ(τ_out − ½) = 0.501): must end
        // `unstable` with a named guard, not NaN or a hang.
        c(0.1, 0.5, 0.5, 0.51, 0.025, L2),
        // Rejected before running: κ above linear2's limit; Mach above 0.3 (three ways).
        c(20.0, 0.05, 5.0, 0.6, 0.025, L2),
        c(1.0, 10.0, 5.0, 2.0, 0.15, P4),
        c(1.0, 10.0, 0.5, 2.0, 0.30, L2),
        c(1.0, 10.0, 5.0, 1.0, 0.025, P4),
    ]
}

/// Estimated work of a case in lattice-node updates, weighted for the membranes (0 when it is
/// rejected), to run the cheap cases first: a long map fills in quickly and its expensive tail
/// can be finished over several sittings.
pub fn estimated_cost(c: &StabilityCase) -> f64 {
    let Ok(p) = params(c) else { return 0.0 };
    let Ok(d) = p.derive() else { return 0.0 };
    // One membrane costs about 5 % of a 100 × 200 fluid step (docs/performance.md profile).
    d.steps_total as f64 * (d.lx * d.ly) as f64 * (1.0 + 0.05 * d.n_vesicles as f64)
}

/// One finished case as kept in the state file (one JSON object per line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The case.
    pub case: StabilityCase,
    /// How it ended.
    pub verdict: Verdict,
    /// Wall seconds.
    pub seconds: f64,
}

/// The records of a state file; lines that do not parse (a write cut short by a crash) are
/// skipped, so that case simply runs again.
pub fn load_state(path: &std::path::Path) -> std::io::Result<Vec<Record>> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_a_torn_last_line_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.jsonl");
        let c = quick_grid()[0];
        let r = Record { case: c, verdict: Verdict::Unstable { reason: "mach".into(), step: 7 }, seconds: 1.5 };
        let line = serde_json::to_string(&r).unwrap();
        std::fs::write(&path, format!("{line}\n{}", &line[..line.len() / 2])).unwrap();
        assert_eq!(load_state(&path).unwrap(), vec![r]);
    }

    #[test]
    fn rejected_cases_cost_nothing_and_longer_runs_cost_more() {
        let grid = full_grid();
        assert_eq!(grid.len(), 1800);
        let base =
            StabilityCase { lambda: 1.0, ca: 10.0, re: 0.5, tau_out: 1.0, phi: 0.025, kernel: DeltaKernel::Peskin4 };
        // Lower Re at fixed τ: a smaller shear rate, more steps to the same strain.
        assert!(estimated_cost(&StabilityCase { re: 0.05, ..base }) > estimated_cost(&base));
        assert!(estimated_cost(&StabilityCase { phi: 0.30, ..base }) > estimated_cost(&base));
        // Re = 5 at τ = 1 is above the Mach limit: rejected, so free.
        assert_eq!(estimated_cost(&StabilityCase { re: 5.0, ..base }), 0.0);
    }
}
