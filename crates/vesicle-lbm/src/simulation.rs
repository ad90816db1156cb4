//! One simulation end to end: `Simulation::new(params)?.run(&mut observer)`.
//!
//! The run samples the observables every `sample_every` (DESIGN.md §4): η*(t) is the mean wall
//! stress over the sample interval divided by η0γ (so every step counts), θ(t) per vesicle,
//! the vesicle-free layer, area and perimeter drifts, the Mach number and the gaps. Each sample
//! checks the invariants; a violation ends the run with `CoreError::Unstable`, never with a
//! number. Progress and cancellation go through the `Observer`; so do snapshots and checkpoints.
use crate::boundary::Boundary;
use crate::flags::point_in_polygon;
use crate::fluid::{FluidConfig, FluidError};
use crate::membrane::repulsion::{min_gap, Repulsion};
use crate::membrane::{Mechanics, Membrane};
use crate::observables::inclination::inclination_deg;
use crate::observables::regime::{classify, combine, Regime};
use crate::observables::statistics::{
    block_average, dominant_period, mean, mser_truncation, period_average, slope, whole_periods_start, MIN_PERIODS,
};
use crate::params::{Derived, ParamError, Params, Precision, StopMode};
use crate::precision::Real;
use crate::suspension::{Suspension, SuspensionConfig};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::time::Instant;

/// Relative area change that ends a run as unstable.
pub const AREA_DRIFT_MAX: f64 = 0.05;
/// Relative perimeter change that ends a run as unstable.
pub const PERIMETER_DRIFT_MAX: f64 = 0.05;
/// Local Mach number |u|/c_s anywhere in the domain that ends a run as unstable.
pub const MACH_GUARD: f64 = 0.5;
/// Node distance between different vesicles below which they count as crossed.
pub const CROSSED_GAP: f64 = 0.25;
/// Strain always skipped by `stop = converged` before looking for the transient's end.
pub const CONVERGED_MIN_SKIP: f64 = 10.0;

/// Why a run was declared unstable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnstableReason {
    /// A population or node coordinate is NaN or infinite.
    NonFinite,
    /// The local Mach number exceeded `MACH_GUARD`.
    Mach,
    /// A vesicle's area drifted by more than `AREA_DRIFT_MAX`.
    AreaDrift,
    /// A vesicle's perimeter drifted by more than `PERIMETER_DRIFT_MAX`.
    PerimeterDrift,
    /// Two membranes overlap.
    MembranesCrossed,
    /// A membrane node reached a wall plane.
    WallCrossed,
}

impl UnstableReason {
    /// The snake_case code.
    pub fn code(&self) -> &'static str {
        match self {
            UnstableReason::NonFinite => "non_finite",
            UnstableReason::Mach => "mach",
            UnstableReason::AreaDrift => "area_drift",
            UnstableReason::PerimeterDrift => "perimeter_drift",
            UnstableReason::MembranesCrossed => "membranes_crossed",
            UnstableReason::WallCrossed => "wall_crossed",
        }
    }
}

/// Errors of a simulation.
#[derive(Debug, thiserror::Error)]
pub enum CoreError {
    /// Rejected inputs (each names its key).
    #[error("invalid parameters: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Invalid(Vec<ParamError>),
    /// An invariant broke during the run.
    #[error("unstable at step {step} ({}): {message}", reason.code())]
    Unstable {
        /// Which invariant.
        reason: UnstableReason,
        /// Step at which it was detected.
        step: u64,
        /// Details.
        message: String,
    },
    /// The observer asked to stop.
    #[error("cancelled at step {step}")]
    Cancelled {
        /// Step reached.
        step: u64,
    },
    /// A checkpoint does not fit these parameters or this core.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// Fluid construction failed.
    #[error(transparent)]
    Fluid(#[from] FluidError),
}

/// Progress reported at every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Steps done.
    pub step: u64,
    /// Steps of the whole run (the cap for `stop = converged`).
    pub steps_total: u64,
    /// Strain reached γt.
    pub strain: f64,
    /// Strain of the end of the run.
    pub strain_end: f64,
    /// Latest sample of η*/η0.
    pub eta_star: f64,
    /// Mean η over the window so far (None before the window starts or without vesicles).
    pub eta: Option<f64>,
    /// step / steps_total.
    pub fraction: f64,
}

/// Receives progress, snapshots and checkpoints; can cancel the run.
pub trait Observer {
    /// Called after every sample; `Break` cancels the run.
    fn on_sample(&mut self, _p: &Progress) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// A snapshot was taken.
    fn on_snapshot(&mut self, _s: &Snapshot) {}
    /// Whether a checkpoint should be written now (asked at every sample).
    fn checkpoint_due(&mut self, _p: &Progress) -> bool {
        false
    }
    /// A checkpoint, when `checkpoint_due` said so.
    fn on_checkpoint(&mut self, _c: &Checkpoint) {}
}

impl Observer for () {}

/// What a result was computed with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Version of vesicle-lbm (part of every job's identity).
    pub core_version: String,
    /// Git commit of the build.
    pub git_commit: String,
    /// Vector code path of the fluid kernel.
    pub simd: String,
    /// `trt` or `bgk`.
    pub collision: String,
    /// IBM kernel.
    pub kernel: String,
    /// `f64` or `f32`.
    pub precision: String,
}

/// The result of a run (DESIGN.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Intrinsic viscosity η = (η* − η0)/(η0 φ) averaged over the window (null when φ = 0).
    pub eta: Option<f64>,
    /// Its standard error (block averaging).
    pub eta_stderr: Option<f64>,
    /// η*/η0 averaged over the window.
    pub eta_star: f64,
    /// Its standard error.
    pub eta_star_stderr: Option<f64>,
    /// Realised area fraction.
    pub phi: f64,
    /// Regime of the run.
    pub regime: Regime,
    /// Regime of each vesicle.
    pub vesicle_regimes: Vec<Regime>,
    /// Mean θ of the tank-treading vesicles (degrees), null if none.
    pub theta_mean: Option<f64>,
    /// Fraction of vesicles that tumbled (null with no vesicles).
    pub tumbling_fraction: Option<f64>,
    /// Vesicle-free layer δ/R0 (null with no vesicles).
    pub free_layer: Option<f64>,
    /// Largest relative area change of any vesicle.
    pub area_drift: f64,
    /// Largest relative perimeter change of any vesicle.
    pub perimeter_drift: f64,
    /// Largest local Mach number |u|/c_s seen at the samples.
    pub max_mach: f64,
    /// Smallest node distance between different vesicles seen (null with fewer than two).
    pub min_gap: Option<f64>,
    /// Averaging window actually used [start, end], strain units.
    pub window: [f64; 2],
    /// Period of η(t) used to size blocks and trim the window (strain units), if any.
    pub period: Option<f64>,
    /// Steps run.
    pub steps: u64,
    /// Strain reached.
    pub strain_reached: f64,
    /// Whether `stop = converged` ended the run before strain_end.
    pub stopped_early: bool,
    /// Wall-clock seconds (not part of the determinism promise).
    pub wall_seconds: f64,
    /// Million lattice updates per second (not part of the determinism promise).
    pub mlups: f64,
    /// Allowed but doubtful.
    pub warnings: Vec<String>,
    /// What computed it.
    pub provenance: Provenance,
    /// The lattice values.
    pub derived: Derived,
}

/// The time series (one entry per sample).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Series {
    /// Strain γt at each sample.
    pub strain: Vec<f64>,
    /// η*/η0 over each sample interval.
    pub eta_star: Vec<f64>,
    /// η(t) = (η* − η0)/(η0 φ) (null when φ = 0).
    pub eta: Option<Vec<f64>>,
    /// θ of each vesicle (degrees, (−90°, 90°]) at each sample.
    pub theta: Vec<Vec<f64>>,
}

/// A scalar lattice field, `data[y·nx + x]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Field2 {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Values, row by row.
    pub data: Vec<f64>,
}

/// A vector lattice field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VectorField2 {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// x components, row by row.
    pub x: Vec<f64>,
    /// y components, row by row.
    pub y: Vec<f64>,
}

/// Lattice fields of a snapshot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fields {
    /// Pressure deviation p − p0 = c_s²(ρ − 1) (lattice units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pressure: Option<Field2>,
    /// Velocity (lattice units).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity: Option<VectorField2>,
}

/// One membrane outline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outline {
    /// Node x coordinates, shifted by a multiple of Lx so the centroid lies in [0, Lx).
    pub x: Vec<f64>,
    /// Node y coordinates.
    pub y: Vec<f64>,
}

/// The state at one strain, for pictures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Strain γt.
    pub strain: f64,
    /// Step.
    pub step: u64,
    /// Columns.
    pub lx: usize,
    /// Rows.
    pub ly: usize,
    /// Membrane outlines.
    pub vesicles: Vec<Outline>,
    /// Fields (when asked for; always for the final snapshot).
    pub fields: Option<Fields>,
}

/// Everything a run returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The result.
    pub result: RunResult,
    /// The time series.
    pub series: Series,
    /// Snapshots taken (the last is the final state).
    pub snapshots: Vec<Snapshot>,
}

/// Sampled history and counters: the part of the state that is not fluid or membranes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunState {
    /// Steps done.
    pub step: u64,
    /// Strain at each sample.
    pub strain: Vec<f64>,
    /// η*/η0 over each sample interval.
    pub eta_star: Vec<f64>,
    /// θ per vesicle per sample (degrees).
    pub theta: Vec<Vec<f64>>,
    /// Unwrapped θ per vesicle per sample (degrees).
    pub theta_unwrapped: Vec<Vec<f64>>,
    /// Vesicle-free layer δ/R0 per sample.
    pub free_layer: Vec<f64>,
    /// Largest relative area drift so far.
    pub area_drift: f64,
    /// Largest relative perimeter drift so far.
    pub perimeter_drift: f64,
    /// Largest local Mach number so far.
    pub max_mach: f64,
    /// Smallest inter-vesicle node distance so far.
    pub min_gap: Option<f64>,
    /// Snapshots taken so far (of the sorted `snapshots` strains).
    pub snapshots_taken: usize,
    /// Snapshots delivered so far (kept in the outcome).
    pub snapshots: Vec<Snapshot>,
    /// Wall seconds of earlier sessions of this run.
    pub wall_seconds: f64,
    /// Sample index where `stop = converged` found its window.
    pub converged_start: Option<usize>,
}

/// A resumable state of a run. Resuming continues bit-identically (DESIGN.md §4).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Core version that wrote it (must match to resume).
    pub core_version: String,
    /// The run's parameters.
    pub params: Params,
    /// Post-collision populations (shifted), `Grid::idx` order; f32 values widened exactly.
    pub populations: Vec<f64>,
    /// Membranes.
    pub membranes: Vec<Membrane>,
    /// History and counters.
    pub state: RunState,
}

/// The version of this core (part of job identities).
pub const CORE_VERSION: &str = env!("CARGO_PKG_VERSION");

enum Inner {
    F64(Box<Sim<f64>>),
    F32(Box<Sim<f32>>),
}

/// A simulation, ready to run.
pub struct Simulation {
    inner: Inner,
}

impl Simulation {
    /// Validates the parameters, places the vesicles and initialises the fluid.
    pub fn new(params: Params) -> Result<Self, CoreError> {
        let derived = params.derive().map_err(CoreError::Invalid)?;
        let membranes = crate::placement::place(&params, &derived).map_err(|e| CoreError::Invalid(vec![e]))?;
        let inner = match params.precision {
            Precision::F64 => Inner::F64(Box::new(Sim::new(params, derived, membranes)?)),
            Precision::F32 => Inner::F32(Box::new(Sim::new(params, derived, membranes)?)),
        };
        Ok(Simulation { inner })
    }

    /// Rebuilds a simulation from a checkpoint.
    pub fn resume(cp: &Checkpoint) -> Result<Self, CoreError> {
        if cp.core_version != CORE_VERSION {
            return Err(CoreError::Checkpoint(format!(
                "written by core {} but this is core {CORE_VERSION}",
                cp.core_version
            )));
        }
        let mut s = Simulation::new(cp.params.clone())?;
        match &mut s.inner {
            Inner::F64(x) => x.restore(cp)?,
            Inner::F32(x) => x.restore(cp)?,
        }
        Ok(s)
    }

    /// Runs to the end (or until converged, cancelled or unstable).
    pub fn run(&mut self, obs: &mut impl Observer) -> Result<Outcome, CoreError> {
        match &mut self.inner {
            Inner::F64(x) => x.run(obs),
            Inner::F32(x) => x.run(obs),
        }
    }

    /// The current state as a checkpoint.
    pub fn checkpoint(&self) -> Checkpoint {
        match &self.inner {
            Inner::F64(x) => x.checkpoint(),
            Inner::F32(x) => x.checkpoint(),
        }
    }

    /// The derived lattice values.
    pub fn derived(&self) -> &Derived {
        match &self.inner {
            Inner::F64(x) => &x.derived,
            Inner::F32(x) => &x.derived,
        }
    }

    /// Warnings known before the run.
    pub fn warnings(&self) -> &[String] {
        match &self.inner {
            Inner::F64(x) => &x.warnings,
            Inner::F32(x) => &x.warnings,
        }
    }
}

struct Sim<T: Real> {
    params: Params,
    derived: Derived,
    warnings: Vec<String>,
    susp: Suspension<T>,
    state: RunState,
    snapshot_strains: Vec<f64>,
}

/// The lattice suspension a run of `params` steps (its derived lattice values, `Params::derive`):
/// a sheared channel with the run's collision, delta kernel, membrane moduli and repulsion.
pub fn suspension_config(params: &Params, d: &Derived) -> SuspensionConfig {
    SuspensionConfig {
        fluid: FluidConfig {
            nx: d.lx,
            ny: d.ly,
            boundary: Boundary::Channel { lat_u_wall: d.lat_u_wall },
            collision: params.collision_kind(),
            tau_out: d.tau_out,
            tau_in: d.tau_in,
            lat_body_force: [0.0, 0.0],
            threads: params.threads as usize,
        },
        kernel: params.kernel,
        mechanics: Mechanics { kappa: d.lat_kappa, kappa_p: d.lat_kappa_p, kappa_a: d.lat_kappa_a },
        repulsion: Repulsion {
            strength: d.lat_repulsion_strength,
            cutoff: d.lat_repulsion_cutoff,
            wall_strength: d.lat_repulsion_strength,
            wall_cutoff: d.lat_repulsion_cutoff,
        },
    }
}

impl<T: Real> Sim<T> {
    fn new(params: Params, derived: Derived, membranes: Vec<Membrane>) -> Result<Self, CoreError> {
        let cfg = suspension_config(&params, &derived);
        let n = membranes.len();
        let susp = Suspension::new(cfg, membranes, params.init)?;
        let mut snapshot_strains = params.snapshots.clone();
        snapshot_strains.sort_by(|a, b| a.total_cmp(b));
        let warnings = params.warnings(&derived);
        let state = RunState { theta_unwrapped: vec![Vec::new(); n], ..RunState::default() };
        Ok(Sim { params, derived, warnings, susp, state, snapshot_strains })
    }

    fn restore(&mut self, cp: &Checkpoint) -> Result<(), CoreError> {
        let expect = self.susp.fluid().populations().len();
        if cp.populations.len() != expect {
            return Err(CoreError::Checkpoint(format!("{} populations, expected {expect}", cp.populations.len())));
        }
        let f: Vec<T> = cp.populations.iter().map(|&v| T::from_f64(v)).collect();
        self.susp.fluid_mut().set_populations(&f, cp.state.step);
        self.susp.set_membranes(cp.membranes.clone());
        self.state = cp.state.clone();
        Ok(())
    }

    fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            core_version: CORE_VERSION.to_string(),
            params: self.params.clone(),
            populations: self.susp.fluid().populations().iter().map(|v| v.to_f64()).collect(),
            membranes: self.susp.membranes().to_vec(),
            state: self.state.clone(),
        }
    }

    fn gamma(&self) -> f64 {
        self.derived.lat_shear_rate
    }

    fn progress(&self) -> Progress {
        let strain = self.state.step as f64 * self.gamma();
        let eta = if self.derived.phi > 0.0 {
            let start = self.state.strain.iter().position(|&s| s > self.params.strain_skip);
            start.map(|i| (mean(&self.state.eta_star[i..]) - 1.0) / self.derived.phi)
        } else {
            None
        };
        Progress {
            step: self.state.step,
            steps_total: self.derived.steps_total,
            strain,
            strain_end: self.derived.steps_total as f64 * self.gamma(),
            eta_star: self.state.eta_star.last().copied().unwrap_or(1.0),
            eta,
            fraction: self.state.step as f64 / self.derived.steps_total.max(1) as f64,
        }
    }

    fn run(&mut self, obs: &mut impl Observer) -> Result<Outcome, CoreError> {
        let started = Instant::now();
        let first_step = self.state.step;
        let total = self.derived.steps_total;
        let k = self.derived.sample_every_steps;
        let eta_scale = 1.0 / (self.derived.lat_eta0 * self.gamma());
        let mut stopped_early = false;
        // Checking convergence about once per strain unit.
        let check_every = ((1.0 / (k as f64 * self.gamma())).round() as usize).max(1);
        while self.state.step < total {
            let steps = k.min(total - self.state.step);
            let mut stress = 0.0;
            for _ in 0..steps {
                stress += self.susp.step().mean();
                self.state.step += 1;
                self.take_due_snapshots(obs);
            }
            self.sample(stress / steps as f64 * eta_scale)?;
            let p = self.progress();
            if obs.on_sample(&p).is_break() {
                return Err(CoreError::Cancelled { step: self.state.step });
            }
            if self.params.stop == StopMode::Converged
                && self.state.strain.len().is_multiple_of(check_every)
                && self.converged()
            {
                stopped_early = self.state.step < total;
                break;
            }
            if obs.checkpoint_due(&p) {
                self.state.wall_seconds += started.elapsed().as_secs_f64();
                let cp = self.checkpoint();
                self.state.wall_seconds -= started.elapsed().as_secs_f64();
                obs.on_checkpoint(&cp);
            }
        }
        let elapsed = started.elapsed().as_secs_f64();
        let cells = (self.derived.lx * self.derived.ly) as f64;
        let mlups = if elapsed > 0.0 { cells * (self.state.step - first_step) as f64 / elapsed / 1e6 } else { 0.0 };
        self.state.wall_seconds += elapsed;
        let final_snap = self.snapshot(true);
        obs.on_snapshot(&final_snap);
        self.state.snapshots.push(final_snap);
        let result = self.result(stopped_early, mlups);
        Ok(Outcome { result, series: self.series(), snapshots: self.state.snapshots.clone() })
    }

    fn take_due_snapshots(&mut self, obs: &mut impl Observer) {
        let strain = self.state.step as f64 * self.gamma();
        while self.state.snapshots_taken < self.snapshot_strains.len()
            && strain >= self.snapshot_strains[self.state.snapshots_taken]
        {
            let s = self.snapshot(true);
            obs.on_snapshot(&s);
            self.state.snapshots.push(s);
            self.state.snapshots_taken += 1;
        }
    }

    fn unstable(&self, reason: UnstableReason, message: String) -> CoreError {
        CoreError::Unstable { reason, step: self.state.step, message }
    }

    /// Records one sample and checks the invariants of DESIGN.md §4.
    fn sample(&mut self, eta_star: f64) -> Result<(), CoreError> {
        let strain = self.state.step as f64 * self.gamma();
        // Computed here (it needs the fluid mutably, for its velocity memo), checked below.
        let max_speed = self.susp.fluid_mut().max_speed_memo();
        let fluid = self.susp.fluid();
        if !eta_star.is_finite() || !fluid.all_finite() {
            return Err(
                self.unstable(UnstableReason::NonFinite, format!("non-finite populations at strain {strain:.3}"))
            );
        }
        let ms = self.susp.membranes();
        if ms.iter().any(|m| m.pos.iter().any(|p| !p[0].is_finite() || !p[1].is_finite())) {
            return Err(
                self.unstable(UnstableReason::NonFinite, format!("non-finite membrane node at strain {strain:.3}"))
            );
        }
        let top = self.derived.ly as f64 - 0.5;
        for (i, m) in ms.iter().enumerate() {
            if m.pos.iter().any(|p| p[1] <= -0.5 || p[1] >= top) {
                return Err(self.unstable(
                    UnstableReason::WallCrossed,
                    format!("vesicle {i} reached a wall at strain {strain:.3}"),
                ));
            }
            let da = (m.area() / m.area0 - 1.0).abs();
            let dp = (m.perimeter() / m.perimeter0 - 1.0).abs();
            self.state.area_drift = self.state.area_drift.max(da);
            self.state.perimeter_drift = self.state.perimeter_drift.max(dp);
            if da > AREA_DRIFT_MAX {
                return Err(self
                    .unstable(UnstableReason::AreaDrift, format!("vesicle {i}: area changed by {:.1} %", 100.0 * da)));
            }
            if dp > PERIMETER_DRIFT_MAX {
                return Err(self.unstable(
                    UnstableReason::PerimeterDrift,
                    format!("vesicle {i}: perimeter changed by {:.1} %", 100.0 * dp),
                ));
            }
        }
        if ms.len() > 1 {
            let lx = self.derived.lx as f64;
            let gap = min_gap(ms, lx, 2.0 * self.derived.lat_repulsion_cutoff);
            if gap.is_finite() {
                self.state.min_gap = Some(self.state.min_gap.map_or(gap, |g| g.min(gap)));
            }
            if gap < CROSSED_GAP || overlapping(ms, lx) {
                return Err(self.unstable(
                    UnstableReason::MembranesCrossed,
                    format!("membranes overlap at strain {strain:.3} (min node gap {gap:.3})"),
                ));
            }
        }
        let mach = max_speed * 3f64.sqrt();
        self.state.max_mach = self.state.max_mach.max(mach);
        if mach > MACH_GUARD {
            return Err(self.unstable(UnstableReason::Mach, format!("local Mach number {mach:.3} > {MACH_GUARD}")));
        }
        // Observables.
        let mut thetas = Vec::with_capacity(ms.len());
        for (i, m) in ms.iter().enumerate() {
            let th = inclination_deg(&m.pos);
            let hist = &mut self.state.theta_unwrapped[i];
            let unwrapped = match hist.last() {
                Some(&prev) => th + 180.0 * ((prev - th) / 180.0).round(),
                None => th,
            };
            hist.push(unwrapped);
            thetas.push(th);
        }
        if !ms.is_empty() {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for m in ms {
                let b = m.bounds();
                lo = lo.min(b[2]);
                hi = hi.max(b[3]);
            }
            let delta = 0.5 * ((lo + 0.5) + (top - hi));
            self.state.free_layer.push(delta / self.derived.lat_r0);
        }
        self.state.strain.push(strain);
        self.state.eta_star.push(eta_star);
        self.state.theta.push(thetas);
        Ok(())
    }

    fn snapshot(&self, with_fields: bool) -> Snapshot {
        let (lx, ly) = (self.derived.lx, self.derived.ly);
        let vesicles = self
            .susp
            .membranes()
            .iter()
            .map(|m| {
                let c = m.centroid();
                let shift = lx as f64 * (c[0] / lx as f64).floor();
                Outline { x: m.pos.iter().map(|p| p[0] - shift).collect(), y: m.pos.iter().map(|p| p[1]).collect() }
            })
            .collect();
        let fields = with_fields.then(|| {
            let (rho, ux, uy) = self.susp.fluid().fields();
            Fields {
                pressure: Some(Field2 { nx: lx, ny: ly, data: rho.iter().map(|r| (r - 1.0) / 3.0).collect() }),
                velocity: Some(VectorField2 { nx: lx, ny: ly, x: ux, y: uy }),
            }
        });
        Snapshot { strain: self.state.step as f64 * self.gamma(), step: self.state.step, lx, ly, vesicles, fields }
    }

    fn series(&self) -> Series {
        let phi = self.derived.phi;
        Series {
            strain: self.state.strain.clone(),
            eta_star: self.state.eta_star.clone(),
            eta: (phi > 0.0).then(|| self.state.eta_star.iter().map(|e| (e - 1.0) / phi).collect()),
            theta: self.state.theta.clone(),
        }
    }

    /// The averaging window as sample indices [start, len).
    fn window_start(&self) -> usize {
        if self.params.stop == StopMode::Converged {
            if let Some(s) = self.state.converged_start {
                return s;
            }
            return self.detected_start();
        }
        let s = self.state.strain.iter().position(|&t| t > self.params.strain_skip + 1e-9);
        s.unwrap_or(self.state.strain.len().saturating_sub(1))
    }

    /// Start of the stationary part detected from the data (≥ CONVERGED_MIN_SKIP), by MSER-5.
    fn detected_start(&self) -> usize {
        let st = &self.state;
        let i0 = st.strain.iter().position(|&t| t > CONVERGED_MIN_SKIP).unwrap_or(st.strain.len());
        i0 + mser_truncation(&st.eta_star[i0..])
    }

    /// Dominant period of η(t) over samples [start..]: from the drift of θ for a single
    /// tumbling vesicle (η oscillates once per half-turn), otherwise from the periodogram.
    fn period(&self, start: usize) -> Option<f64> {
        let st = &self.state;
        let strain = &st.strain[start..];
        if st.theta_unwrapped.len() == 1 {
            let th = &st.theta_unwrapped[0][start..];
            if classify(th) == Regime::Tumbling {
                let rate = slope(strain, th);
                if rate < 0.0 {
                    return Some(180.0 / -rate);
                }
            }
        }
        let dt = self.derived.sample_every_steps as f64 * self.gamma();
        dominant_period(&st.eta_star[start..], dt)
    }

    /// Mean and error of η* over samples [start..], trimmed to a whole number of periods.
    ///
    /// A periodic η(t) (a tumbling vesicle, or a clear periodogram peak) is averaged over its
    /// last whole periods, and its error comes from the scatter of the per-period means
    /// ([`period_average`]); with fewer than [`MIN_PERIODS`] periods there is no error
    /// estimate. Block averaging with blocks shorter than a period, as this once fell back
    /// to, mistakes the oscillation for noise: it gave 3 % where two blocks of two periods
    /// gave 0.1 % a sample later, and `stop = converged` stopped on the lucky one.
    ///
    /// Otherwise the error is the block-averaging standard error. Either way it is combined in
    /// quadrature with the drift over the window, |b|·W/√12 (b the least-squares slope): a
    /// slow drift (e.g. a vesicle creeping off the centreline) is invisible to blocking but is
    /// not noise, and a mean over a drifting window is only known that well.
    fn estimate(&self, start: usize) -> (usize, Option<f64>, f64, Option<f64>) {
        let st = &self.state;
        let dt = self.derived.sample_every_steps as f64 * self.gamma();
        let period = self.period(start);
        if let Some(p) = period {
            let x = &st.eta_star[start..];
            let spp = p / dt;
            let from = start + whole_periods_start(x.len(), spp);
            return match period_average(x, spp) {
                Some((e, drift)) => (from, period, e.mean, Some(e.stderr.hypot(drift))),
                None => (from, period, mean(&st.eta_star[from..]), None),
            };
        }
        let x = &st.eta_star[start..];
        let t = &st.strain[start..];
        let est = block_average(x, 1);
        let w = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
        let trend = slope(t, x).abs() * w / 12f64.sqrt();
        (start, period, est.map_or(mean(x), |e| e.mean), est.map(|e| e.stderr.hypot(trend)))
    }

    /// `stop = converged`: window ≥ min_window after the detected transient, standard error of
    /// η below tolerance·|η|, and the two halves of the window agreeing within twice that error.
    fn converged(&mut self) -> bool {
        let st = &self.state;
        let now = match st.strain.last() {
            Some(&t) => t,
            None => return false,
        };
        if now < CONVERGED_MIN_SKIP + self.params.min_window {
            return false;
        }
        let start = self.detected_start();
        if start >= st.strain.len() || now - st.strain[start] < self.params.min_window {
            return false;
        }
        let detected = start;
        let (start, period, m, se) = self.estimate(detected);
        let Some(se) = se else { return false };
        let phi = self.derived.phi;
        // On η when there are vesicles (its error is that of η* over φ), else on η*.
        let (value, err) = if phi > 0.0 { ((m - 1.0) / phi, se / phi) } else { (m, se) };
        let x = &self.state.eta_star[start..];
        // Halves of whole periods when η(t) is periodic, so that neither half is lopsided.
        let half = match period {
            Some(p) => {
                let spp = p / (self.derived.sample_every_steps as f64 * self.gamma());
                (((x.len() as f64 / spp).floor() / 2.0).floor() * spp).round() as usize
            }
            None => x.len() / 2,
        }
        .clamp(1, x.len().saturating_sub(1).max(1));
        let (m1, m2) = (mean(&x[..half]), mean(&x[half..]));
        let halves = if phi > 0.0 { (m1 - m2).abs() / phi } else { (m1 - m2).abs() };
        if err < self.params.tolerance * value.abs() && halves <= 2.0 * err {
            // The start before the trim to whole periods, so that the result repeats exactly
            // this estimate (a trimmed start would re-detect the period on a shorter window).
            self.state.converged_start = Some(detected);
            true
        } else {
            false
        }
    }

    fn result(&self, stopped_early: bool, mlups: f64) -> RunResult {
        let st = &self.state;
        let d = &self.derived;
        let mut warnings = self.warnings.clone();
        let n = st.strain.len();
        let start0 = self.window_start().min(n.saturating_sub(1));
        let (start, period, m, se) = if n > 0 { self.estimate(start0) } else { (0, None, 1.0, None) };
        if self.params.stop == StopMode::Converged && !stopped_early {
            warnings.push(
                "stop = converged: the tolerance was not reached by strain_end; the result uses the whole run".into(),
            );
        }
        if se.is_none() {
            warnings.push(match period {
                Some(p) => format!(
                    "η(t) is periodic (period γt = {p:.1}) and the averaging window holds fewer than \
                     {MIN_PERIODS} periods: no standard error"
                ),
                None => "the averaging window is too short for a standard error".into(),
            });
        }
        let regimes: Vec<Regime> = st.theta_unwrapped.iter().map(|th| classify(&th[start.min(th.len())..])).collect();
        let tt: Vec<f64> = regimes
            .iter()
            .zip(&st.theta_unwrapped)
            .filter(|(r, _)| **r == Regime::TankTreading)
            .map(|(_, th)| wrap_deg(mean(&th[start..])))
            .collect();
        let nv = regimes.len();
        let phi = d.phi;
        RunResult {
            eta: (phi > 0.0).then(|| (m - 1.0) / phi),
            eta_stderr: if phi > 0.0 { se.map(|s| s / phi) } else { None },
            eta_star: m,
            eta_star_stderr: se,
            phi,
            regime: combine(&regimes),
            theta_mean: (!tt.is_empty()).then(|| mean(&tt)),
            tumbling_fraction: (nv > 0)
                .then(|| regimes.iter().filter(|r| **r == Regime::Tumbling).count() as f64 / nv as f64),
            free_layer: (nv > 0 && !st.free_layer.is_empty()).then(|| mean(&st.free_layer[start..])),
            vesicle_regimes: regimes,
            area_drift: st.area_drift,
            perimeter_drift: st.perimeter_drift,
            max_mach: st.max_mach,
            min_gap: st.min_gap,
            window: [st.strain.get(start).copied().unwrap_or(0.0), st.strain.last().copied().unwrap_or(0.0)],
            period,
            steps: st.step,
            strain_reached: st.step as f64 * self.gamma(),
            stopped_early,
            wall_seconds: st.wall_seconds,
            mlups,
            warnings,
            provenance: Provenance {
                core_version: CORE_VERSION.to_string(),
                git_commit: env!("VESICLE_LBM_GIT_COMMIT").to_string(),
                simd: self.susp.fluid().kernel_path().name().to_string(),
                collision: self.params.collision_kind().name().to_string(),
                kernel: self.params.kernel.name().to_string(),
                precision: self.params.precision.name().to_string(),
            },
            derived: self.derived.clone(),
        }
    }
}

/// An angle in degrees wrapped into (−90°, 90°].
fn wrap_deg(t: f64) -> f64 {
    let w = t - 180.0 * (t / 180.0).round();
    if w <= -90.0 {
        w + 180.0
    } else {
        w
    }
}

/// Whether a node of one vesicle lies inside another (periodic in x), for vesicle pairs whose
/// bounding boxes overlap.
fn overlapping(ms: &[Membrane], lx: f64) -> bool {
    for i in 0..ms.len() {
        for j in 0..ms.len() {
            if i == j {
                continue;
            }
            let (bi, bj) = (ms[i].bounds(), ms[j].bounds());
            if bi[3] < bj[2] || bj[3] < bi[2] {
                continue;
            }
            let cj = 0.5 * (bj[0] + bj[1]);
            for p in &ms[i].pos {
                let x = p[0] - lx * ((p[0] - cj) / lx).round();
                if x >= bj[0] && x <= bj[1] && point_in_polygon([x, p[1]], &ms[j].pos) {
                    return true;
                }
            }
        }
    }
    false
}
