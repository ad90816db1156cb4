//! `rheosweep bench accuracy`: run time against error for one physical case (issue "Speed").
//!
//! One vesicle, Λ = 4, Ca = 10, Δ = 0.8, χ = 0.2, Re = 0.5, the default window, at R0 = 5 …
//! 20, in two families: fixed τ_out = 1 (the Mach number grows as R0 falls, Ma ∝ ν/R0), and
//! fixed Mach (τ_out = ½ + R0/40, i.e. ν ∝ R0, so Ma stays at its R0 = 20, τ = 1 value and
//! steps grow only ∝ R0), each with f64/f32 and TRT/BGK. The error of a run is |η − η_ref|
//! with η_ref the finest run of the reference variant (f64, TRT, fixed τ).
//!
//! Every case writes `<state>/<key>.result.json` when done and a checkpoint every
//! `CHECKPOINT_SECONDS` while running, so the map can be finished over several sittings:
//! rerunning the command skips finished cases and resumes unfinished ones (bit-identically,
//! DESIGN.md §4; the wall time adds up over the sittings).
use crate::output::plot::{write_chart, Chart, Series, Style};
use crate::output::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use vesicle_lbm::params::{Collision, Precision};
use vesicle_lbm::{Checkpoint, Observer, Params, Progress, Simulation};

const CHECKPOINT_SECONDS: f64 = 60.0;

/// Resolution families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// τ_out = 1 at every R0.
    FixedTau,
    /// τ_out = ½ + R0/40 (Mach of R0 = 20, τ = 1).
    FixedMach,
}

impl Family {
    fn tau_out(self, r0: f64) -> f64 {
        match self {
            Family::FixedTau => 1.0,
            Family::FixedMach => 0.5 + r0 / 40.0,
        }
    }
    /// Name in keys and tables.
    pub fn name(self) -> &'static str {
        match self {
            Family::FixedTau => "fixed_tau",
            Family::FixedMach => "fixed_mach",
        }
    }
}

/// One run of the map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Vesicle radius (lattice units).
    pub r0: f64,
    /// Resolution family.
    pub family: Family,
    /// Collision operator.
    pub collision: Collision,
    /// Storage precision.
    pub precision: Precision,
}

/// Short names of the collision operator and the precision (keys, legends, tables).
pub fn scheme_names(c: &Case) -> (&'static str, &'static str) {
    (
        match c.collision {
            Collision::Trt => "trt",
            Collision::Bgk => "bgk",
        },
        match c.precision {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        },
    )
}

impl Case {
    /// File-name key.
    pub fn key(&self) -> String {
        let (coll, prec) = scheme_names(self);
        format!("r0-{}_{}_{coll}_{prec}", self.r0, self.family.name())
    }

    /// The case whose run stands for this one: at R0 = 20 the fixed-Mach case is the fixed-τ
    /// case (τ = 1), run and stored once.
    fn stored_as(&self) -> Case {
        if self.family == Family::FixedMach && self.family.tau_out(self.r0) == Family::FixedTau.tau_out(self.r0) {
            Case { family: Family::FixedTau, ..*self }
        } else {
            *self
        }
    }

    /// The parameters of this case.
    pub fn params(&self, strain_end: Option<f64>) -> Params {
        let mut p = Params {
            lambda: 4.0,
            n_vesicles: Some(1),
            ca: 10.0,
            swelling: 0.8,
            confinement: 0.2,
            r0: self.r0,
            tau_out: self.family.tau_out(self.r0),
            collision: self.collision,
            precision: self.precision,
            ..Params::default()
        };
        if let Some(s) = strain_end {
            p.strain_end = s;
            p.strain_skip = p.strain_skip.min(0.3 * s);
        }
        p
    }
}

/// A finished case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// τ_out used.
    pub tau_out: f64,
    /// Lattice size.
    pub lx: usize,
    /// Lattice size.
    pub ly: usize,
    /// Steps run.
    pub steps: u64,
    /// η over the window.
    pub eta: Option<f64>,
    /// Its standard error.
    pub eta_stderr: Option<f64>,
    /// Mean inclination (degrees) if tank-treading.
    pub theta_mean: Option<f64>,
    /// Regime.
    pub regime: String,
    /// Wall seconds, summed over sittings.
    pub wall_seconds: f64,
    /// Mean MLUPS.
    pub mlups: f64,
    /// Largest Mach seen.
    pub max_mach: f64,
    /// SIMD path.
    pub simd: String,
}

/// A checkpoint and the wall time spent before it.
#[derive(Serialize, Deserialize)]
struct Saved {
    wall_before: f64,
    checkpoint: Checkpoint,
}

struct Saver<'a> {
    path: &'a Path,
    wall_before: f64,
    started: Instant,
    last: Instant,
    log: &'a Mutex<()>,
    label: String,
}

impl Observer for Saver<'_> {
    fn checkpoint_due(&mut self, _p: &Progress) -> bool {
        self.last.elapsed().as_secs_f64() >= CHECKPOINT_SECONDS
    }
    fn on_checkpoint(&mut self, c: &Checkpoint) {
        self.last = Instant::now();
        let saved =
            Saved { wall_before: self.wall_before + self.started.elapsed().as_secs_f64(), checkpoint: c.clone() };
        if let Err(e) = write_atomic(self.path, &serde_json::to_vec(&saved).unwrap_or_default()) {
            eprintln!("warning: checkpoint {} not written: {e}", self.path.display());
        }
        let _g = self.log.lock();
        eprintln!("  {}: checkpoint at step {}", self.label, c.state.step);
    }
}

/// A finished case from the state directory, without running anything.
pub fn load_case(case: &Case, state: &Path) -> Option<CaseResult> {
    let b = std::fs::read(state.join(format!("{}.result.json", case.stored_as().key()))).ok()?;
    let mut r: CaseResult = serde_json::from_slice(&b).ok()?;
    r.case = *case;
    Some(r)
}

/// Runs (or resumes, or loads) one case.
pub fn run_case(case: &Case, state: &Path, strain_end: Option<f64>, log: &Mutex<()>) -> anyhow::Result<CaseResult> {
    let key = case.key();
    let done = state.join(format!("{key}.result.json"));
    if let Ok(b) = std::fs::read(&done) {
        return Ok(serde_json::from_slice(&b)?);
    }
    if case.stored_as() != *case {
        let mut r = run_case(&case.stored_as(), state, strain_end, log)?;
        r.case = *case;
        return Ok(r);
    }
    let ck = state.join(format!("{key}.checkpoint.json"));
    let params = case.params(strain_end);
    let (mut sim, wall_before) = match std::fs::read(&ck).ok().and_then(|b| serde_json::from_slice::<Saved>(&b).ok()) {
        Some(s) if s.checkpoint.params == params => (Simulation::resume(&s.checkpoint)?, s.wall_before),
        _ => (Simulation::new(params)?, 0.0),
    };
    {
        let _g = log.lock();
        eprintln!("  {key}: {}", if wall_before > 0.0 { "resuming" } else { "starting" });
    }
    let d = sim.derived().clone();
    let t = Instant::now();
    let mut obs = Saver { path: &ck, wall_before, started: t, last: t, log, label: key.clone() };
    let out = sim.run(&mut obs)?;
    let r = out.result;
    let res = CaseResult {
        case: *case,
        tau_out: case.family.tau_out(case.r0),
        lx: d.lx,
        ly: d.ly,
        steps: r.steps,
        eta: r.eta,
        eta_stderr: r.eta_stderr,
        theta_mean: r.theta_mean,
        regime: format!("{:?}", r.regime).to_lowercase(),
        wall_seconds: wall_before + t.elapsed().as_secs_f64(),
        mlups: r.mlups,
        max_mach: r.max_mach,
        simd: r.provenance.simd.clone(),
    };
    write_atomic(&done, &serde_json::to_vec_pretty(&res)?)?;
    let _ = std::fs::remove_file(&ck);
    {
        let _g = log.lock();
        eprintln!("  {key}: done in {:.1} s, η = {:?}", res.wall_seconds, res.eta);
    }
    Ok(res)
}

/// The table and plot of a finished map.
pub struct Report {
    /// Rows with their error against the reference.
    pub rows: Vec<(CaseResult, Option<f64>)>,
    /// The reference η (finest f64 TRT fixed-τ run).
    pub eta_ref: Option<f64>,
}

/// Errors against the finest reference-variant run.
pub fn report(results: &[CaseResult]) -> Report {
    let reference = results
        .iter()
        .filter(|r| {
            r.case.family == Family::FixedTau
                && r.case.collision == Collision::Trt
                && r.case.precision == Precision::F64
        })
        .max_by(|a, b| a.case.r0.total_cmp(&b.case.r0));
    let eta_ref = reference.and_then(|r| r.eta);
    let mut rows: Vec<(CaseResult, Option<f64>)> =
        results.iter().map(|r| (r.clone(), r.eta.zip(eta_ref).map(|(e, f)| (e - f).abs()))).collect();
    // By variant, then R0 ascending (a string sort would put R0 = 10 before 5).
    rows.sort_by(|a, b| variant(&a.0.case).cmp(&variant(&b.0.case)).then(a.0.case.r0.total_cmp(&b.0.case.r0)));
    Report { rows, eta_ref }
}

/// Indices of the Pareto-optimal rows (no other row is both faster and more accurate).
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> =
        (0..points.len()).filter(|&i| points[i].0.is_finite() && points[i].1.is_finite()).collect();
    idx.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            out.push(i);
        }
    }
    out
}

/// Writes the plot (error against wall time, one series per variant, and the Pareto front).
pub fn plot(rep: &Report, stem: &Path) -> anyhow::Result<()> {
    let mut series = Vec::new();
    let mut variants: Vec<String> = Vec::new();
    for (r, _) in &rep.rows {
        let v = variant(&r.case);
        if !variants.contains(&v) {
            variants.push(v);
        }
    }
    // The finest reference run has zero error by construction: leave it out of a log plot.
    let all: Vec<(f64, f64)> =
        rep.rows.iter().map(|(r, e)| (r.wall_seconds, e.filter(|e| *e > 0.0).unwrap_or(f64::NAN))).collect();
    for v in &variants {
        let mut pts: Vec<(f64, f64)> =
            rep.rows.iter().zip(&all).filter(|((r, _), _)| &variant(&r.case) == v).map(|(_, p)| *p).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series::new(v.clone(), pts, Style::LineMarkers));
    }
    let front: Vec<(f64, f64)> = pareto(&all).into_iter().map(|i| all[i]).collect();
    let mut front = Series::new("Pareto front", front, Style::Line);
    front.colour = Some("#999999");
    series.push(front);
    let chart = Chart {
        title: "bench accuracy: |η − η_ref| against wall time (one vesicle, Λ = 4)".into(),
        x_label: "wall time per run (s)".into(),
        y_label: "|η − η_ref|".into(),
        log_x: true,
        log_y: true,
        series,
        vlines: Vec::new(),
    };
    write_chart(&chart, stem)
}

fn variant(c: &Case) -> String {
    let (coll, prec) = scheme_names(c);
    format!("{} {} {prec}", c.family.name().replace('_', " "), coll.to_uppercase())
}

/// The state directory's default.
pub fn default_state() -> PathBuf {
    PathBuf::from("bench-accuracy")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pareto_front_keeps_only_undominated_points() {
        let p = [(1.0, 0.5), (2.0, 0.6), (3.0, 0.1), (0.5, 0.9), (4.0, f64::NAN)];
        assert_eq!(pareto(&p), vec![3, 0, 2]);
    }

    #[test]
    fn fixed_mach_holds_the_mach_number_of_r0_20() {
        // Ma ∝ γ Ly = Re ν / R0² · R0/χ ∝ ν / R0 with ν = (τ − ½)/3.
        let ma = |r0: f64| (Family::FixedMach.tau_out(r0) - 0.5) / r0;
        for r0 in [5.0, 7.5, 10.0, 15.0] {
            assert!((ma(r0) / ma(20.0) - 1.0).abs() < 1e-12);
        }
        assert_eq!(Family::FixedMach.tau_out(20.0), 1.0);
    }
}
