//! The lattice-Boltzmann fluid: populations, viscosity flags, force field, and one time step
//! (fused pull-stream + collide, `crate::kernel`), with the wall stress measured on the way.
//!
//! All quantities here are in lattice units (Δx = Δt = 1, ρ0 = 1).
use crate::boundary::{Boundary, Link};
use crate::buffer::PopulationBuffer;
use crate::collision::bgk::Bgk;
use crate::collision::equilibrium::{equilibrium_shifted, moments};
use crate::collision::trt::Trt;
use crate::collision::{Collide, CollisionKind, Rates};
use crate::field::{Grid, RowRing};
use crate::forcing::ForceField;
use crate::kernel::{dispatch, dispatch_band, source_runs, KernelPath, RowInputs, RowOut};
use crate::lattice::d2q9::{CX, CY, Q, W};
use crate::precision::Real;
use crate::simd::Pack;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Errors of fluid construction.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FluidError {
    /// A grid dimension is zero, or a channel has fewer than 2 rows.
    #[error("invalid grid {nx}×{ny}: {reason}")]
    InvalidGrid {
        /// Columns.
        nx: usize,
        /// Rows.
        ny: usize,
        /// Why.
        reason: &'static str,
    },
    /// A relaxation time is not above ½ (zero or negative viscosity) or not finite.
    #[error("relaxation time {name} = {value} must be finite and > 0.5")]
    InvalidTau {
        /// Which one (`tau_out`, `tau_in`).
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The TRT magic parameter must be positive and finite.
    #[error("trt_magic = {0} must be finite and > 0")]
    InvalidMagic(f64),
    /// The requested kernel path needs a CPU feature this machine lacks.
    #[error("kernel path {0} is not supported by this CPU")]
    UnsupportedKernel(&'static str),
    /// The job's thread pool could not be built.
    #[error("could not build a thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// The pool builder's message.
        message: String,
    },
}

/// What defines a fluid (lattice units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FluidConfig {
    /// Columns (periodic direction).
    pub nx: usize,
    /// Fluid rows.
    pub ny: usize,
    /// Walls or periodic box.
    pub boundary: Boundary,
    /// BGK or TRT.
    pub collision: CollisionKind,
    /// Relaxation time of the outside (suspending) fluid, ν_out = (τ_out − ½)/3.
    pub tau_out: f64,
    /// Relaxation time at nodes flagged inside.
    pub tau_in: f64,
    /// Uniform body force density (x, y), added to the force field at every node.
    pub lat_body_force: [f64; 2],
    /// Threads for the row-parallel sweep (1 = serial; results are identical either way).
    pub threads: usize,
}

/// Initial state of one node: density, velocity and velocity gradient `grad[a][b] = ∂_a u_b`
/// (for the Chapman–Enskog non-equilibrium part).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeInit {
    /// Density.
    pub rho: f64,
    /// Velocity.
    pub u: [f64; 2],
    /// Velocity gradient ∂_a u_b.
    pub grad: [[f64; 2]; 2],
}

/// Shear stress σ_xy on the fluid at each wall, per unit wall length (lattice units), from the
/// momentum exchanged in the last step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WallStress {
    /// At the bottom wall (y = −½): +ΔP_x/L_x.
    pub bottom: f64,
    /// At the top wall (y = ny − ½): −ΔP_x/L_x.
    pub top: f64,
}

impl WallStress {
    /// The mean over both walls.
    pub fn mean(&self) -> f64 {
        0.5 * (self.bottom + self.top)
    }
}

/// The fluid state and its step.
pub struct Fluid<T: Real> {
    grid: Grid,
    cfg: FluidConfig,
    /// Post-collision populations f*(t) (shifted), row y in slot `ring.slot(y)`, and the
    /// buffer the next step writes.
    f: PopulationBuffer<T>,
    /// Empty while every step sweeps in place (`ensure_second_buffer` allocates it when a
    /// setting needs the two-buffer sweep), so that a one-thread run holds one buffer.
    f_next: PopulationBuffer<T>,
    /// Whether a one-thread fast sweep overwrites `f` in place (`sweep_in_place`; default),
    /// where its rows are (`RowRing`), the saved copy of row 0 it needs in a periodic box,
    /// and which runs of row 0 are read after its slot is reused, so must be saved
    /// (`seam_runs`; none in a channel).
    in_place: bool,
    ring: RowRing,
    row_copies: Vec<T>,
    seam_runs: [bool; Q],
    links: Vec<[Link; Q]>,
    /// Per row, whether every link streams from the rows y − 1, y, y + 1 without a wall or
    /// the periodic seam in y (`streams_within`): such rows can go through the kernel in
    /// bands (`sweep_in_place`).
    streaming_rows: Vec<bool>,
    rates_out: Rates<T>,
    rates_in: Rates<T>,
    inside: Vec<u8>,
    /// First and last row holding any inside flag (None: no flag set). Rows outside this
    /// range take the uniform-τ kernel even when the contrast is on.
    inside_rows: Option<(usize, usize)>,
    /// Per row in `inside_rows`, columns [lo, hi) holding every flag of the row, when
    /// `inside_columns_known` (the filler's `FlagFiller::columns`); else not read.
    inside_columns: Vec<(u32, u32)>,
    inside_columns_known: bool,
    force: ForceField<T>,
    /// Post-stream velocities computed on demand this step (`velocity_memo`), stamped with the
    /// step count they belong to.
    /// (Kept as one array of triples: as three arrays, the reads of the interpolation touch
    /// three cache lines and a crowded step was 14 % slower, though the prefill stores vectors.)
    vel_memo: Vec<(u64, f64, f64)>,
    row_momentum: Vec<f64>,
    pool: Option<rayon::ThreadPool>,
    path: KernelPath,
    steps: u64,
    /// Memo entries a full 4 × 4 interpolation stencil found stale and computed on demand
    /// (`prefill_misses`).
    prefill_misses: u64,
    /// Set by `step_prefilled` for its sweep: prefill the forced rows inside it.
    prefill_in_sweep: bool,
}

impl<T: Real> Fluid<T> {
    /// A fluid at rest (ρ = 1, u = 0) with no flags and no force.
    pub fn new(cfg: FluidConfig) -> Result<Self, FluidError> {
        let (nx, ny) = (cfg.nx, cfg.ny);
        if nx == 0 || ny == 0 {
            return Err(FluidError::InvalidGrid { nx, ny, reason: "dimensions must be positive" });
        }
        if matches!(cfg.boundary, Boundary::Channel { .. }) && ny < 2 {
            return Err(FluidError::InvalidGrid { nx, ny, reason: "a channel needs at least 2 rows" });
        }
        for (name, value) in [("tau_out", cfg.tau_out), ("tau_in", cfg.tau_in)] {
            if !(value.is_finite() && value > 0.5) {
                return Err(FluidError::InvalidTau { name, value });
            }
        }
        if let CollisionKind::Trt { magic } = cfg.collision {
            if !(magic.is_finite() && magic > 0.0) {
                return Err(FluidError::InvalidMagic(magic));
            }
        }
        let pool = if cfg.threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(cfg.threads)
                    .build()
                    .map_err(|e| FluidError::ThreadPool { threads: cfg.threads, message: e.to_string() })?,
            )
        } else {
            None
        };
        let grid = Grid { nx, ny };
        let links: Vec<[Link; Q]> = (0..ny).map(|y| cfg.boundary.row_links(&grid, y)).collect();
        let seam_runs = seam_runs(&links);
        let streaming_rows = links.iter().enumerate().map(|(y, l)| streams_within(l, y)).collect();
        let ring = RowRing::new(&grid, std::mem::size_of::<T>());
        let mut fluid = Fluid {
            grid,
            cfg,
            f: PopulationBuffer::zeros(ring.buffer_len()),
            f_next: PopulationBuffer::zeros(0),
            in_place: true,
            ring,
            row_copies: vec![T::ZERO; grid.row_len()],
            seam_runs,
            links,
            streaming_rows,
            rates_out: Rates::new(cfg.collision, cfg.tau_out),
            rates_in: Rates::new(cfg.collision, cfg.tau_in),
            inside: vec![0; grid.cells()],
            inside_rows: None,
            inside_columns: vec![(0, grid.nx as u32); ny],
            inside_columns_known: false,
            force: ForceField::new(grid),
            vel_memo: vec![(u64::MAX, 0.0, 0.0); grid.cells()],
            row_momentum: vec![0.0; ny],
            pool,
            path: KernelPath::detect(),
            steps: 0,
            prefill_misses: 0,
            prefill_in_sweep: false,
        };
        fluid.ensure_second_buffer();
        Ok(fluid)
    }

    /// The kernel implementation in use (detected at construction: the fastest this CPU has).
    pub fn kernel_path(&self) -> KernelPath {
        self.path
    }

    /// Chooses the kernel implementation (the reference path for equivalence tests, or a
    /// narrower instruction set for benchmarks). Rejects a path this CPU cannot run.
    pub fn set_kernel_path(&mut self, path: KernelPath) -> Result<(), FluidError> {
        let ok = path.supported();
        if !ok {
            return Err(FluidError::UnsupportedKernel(path.name()));
        }
        self.path = path;
        self.ensure_second_buffer();
        Ok(())
    }

    /// Chooses between the one-buffer sweep (`true`, the default; used with one thread and a
    /// fast kernel path) and the two-buffer sweep (`false`): the same bits, for benchmarks
    /// that compare the two.
    pub fn set_in_place(&mut self, on: bool) {
        self.in_place = on;
        self.ensure_second_buffer();
    }

    /// Allocates the second population buffer if the settings need the two-buffer sweep (not
    /// in a step: steps do not allocate).
    fn ensure_second_buffer(&mut self) {
        if !self.sweeps_in_place() && self.f_next.len() != self.f.len() {
            self.f_next = PopulationBuffer::zeros(self.f.len());
        }
    }

    /// Bytes held by the population buffers: one buffer (ny + 2 rows, `RowRing`) when every
    /// step sweeps in place, two once a setting has needed the two-buffer sweep.
    pub fn population_bytes(&self) -> usize {
        (self.f.len() + self.f_next.len()) * std::mem::size_of::<T>()
    }

    /// Whether steps sweep in place (one buffer) with the current settings.
    pub fn in_place(&self) -> bool {
        self.sweeps_in_place()
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The configuration.
    pub fn config(&self) -> &FluidConfig {
        &self.cfg
    }

    /// Steps taken since construction.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The force field (the immersed boundary spreads into it; cleared by the caller).
    pub fn force_mut(&mut self) -> &mut ForceField<T> {
        &mut self.force
    }

    /// The force field.
    pub fn force(&self) -> &ForceField<T> {
        &self.force
    }

    /// Inside flags (1 = τ_in), indexed by `Grid::cell`, for the caller to refill.
    /// Call `flags_changed` afterwards.
    pub fn inside_mut(&mut self) -> &mut [u8] {
        // The flags may change anywhere: the kernel no longer knows their columns.
        self.inside_columns_known = false;
        &mut self.inside
    }

    /// Inside flags.
    pub fn inside(&self) -> &[u8] {
        &self.inside
    }

    /// Declares the rows that may hold inside flags (the filler knows them), without a scan:
    /// the first and last such row, None when no flag is set, and per row the columns
    /// [lo, hi) that hold every flag of the row (`FlagFiller::columns`, indexed by row). A
    /// range wider than the flagged rows or columns is allowed (those rows and packs take
    /// the flagged collision, which gives the same bits); a narrower one is not.
    pub(crate) fn set_inside_rows(&mut self, rows: Option<(usize, usize)>, columns: &[(u32, u32)]) {
        debug_assert!(rows.is_none_or(|(lo, hi)| lo <= hi && hi < self.grid.ny));
        self.inside_rows = rows;
        if let Some((lo, hi)) = rows {
            self.inside_columns[lo..=hi].copy_from_slice(&columns[lo..=hi]);
        }
        self.inside_columns_known = true;
    }

    /// Recomputes which rows need the flagged (two-viscosity) path.
    pub fn flags_changed(&mut self) {
        let nx = self.grid.nx;
        let flagged = |y: &usize| self.inside[y * nx..(y + 1) * nx].iter().any(|&v| v != 0);
        let lo = (0..self.grid.ny).find(flagged);
        self.inside_rows = lo.map(|lo| (lo, (lo..self.grid.ny).rev().find(flagged).unwrap_or(lo)));
    }

    /// Whether the step runs the two-viscosity path (flags set and τ_in ≠ τ_out).
    pub fn contrast_active(&self) -> bool {
        self.inside_rows.is_some() && self.cfg.tau_in != self.cfg.tau_out
    }

    /// The half-force velocity of the current (streamed) populations at a node,
    /// u = (Σ f c + F/2)/ρ with the force field as it is, computed once per node and step.
    pub fn velocity_memo(&mut self, x: usize, y: usize) -> (f64, f64) {
        let c = self.grid.cell(x, y);
        let (stamp, ux, uy) = self.vel_memo[c];
        if stamp == self.steps {
            return (ux, uy);
        }
        let (_, ux, uy) = self.macroscopic(x, y);
        self.vel_memo[c] = (self.steps, ux, uy);
        (ux, uy)
    }

    /// Σ_b Σ_a wx[a]·wy[b]·u(xs[a], ys[b]) over a full 4 × 4 stencil, u from
    /// [`velocity_memo`](Self::velocity_memo): the loops of `ibm::interpolate`'s node sum
    /// (rows outer, the same products and order, so the same bits) with the index checks made
    /// once per node. Memo entries not prefilled (`prefill_forced`) are computed on demand.
    #[inline]
    pub(crate) fn interpolate_block(
        &mut self,
        xs: &[usize; 4],
        wx: &[f64; 4],
        ys: &[usize; 4],
        wy: &[f64; 4],
    ) -> [f64; 2] {
        let nx = self.grid.nx;
        assert!(xs.iter().all(|&x| x < nx) && ys.iter().all(|&y| y < self.grid.ny));
        assert_eq!(self.vel_memo.len(), self.grid.cells());
        let mut u = [0.0; 2];
        for b in 0..4 {
            for a in 0..4 {
                let w = wx[a] * wy[b];
                let c = ys[b] * nx + xs[a];
                // SAFETY: xs[a] < nx and ys[b] < ny (asserted), so c < nx·ny = vel_memo.len().
                let (stamp, ux, uy) = unsafe { *self.vel_memo.get_unchecked(c) };
                let (ux, uy) = if stamp == self.steps { (ux, uy) } else { self.velocity_memo_miss(xs[a], ys[b]) };
                u[0] += w * ux;
                u[1] += w * uy;
            }
        }
        u
    }

    /// [`interpolate_block`](Self::interpolate_block) for two nodes at once, both with full
    /// 4 × 4 stencils, as (columns, x weights, rows, y weights) each: the same products and
    /// the same sequential sums per node, so the same bits, but the two nodes' (u_x, u_y)
    /// pairs side by side in one vector of four, and one chain of dependent additions for
    /// both. Node by node each node's sixteen additions wait on one another (about 80 cycles
    /// a node in a profile, twentieth session). `None` when a memo entry of either stencil
    /// was not prefilled this step (the caller then takes the nodes one by one, which
    /// computes it).
    #[inline(always)]
    pub(crate) fn interpolate_pair(&self, n0: StencilRef<'_>, n1: StencilRef<'_>) -> Option<[[f64; 2]; 2]> {
        let nx = self.grid.nx;
        let ny = self.grid.ny;
        let ok = |n: &StencilRef<'_>| n.0.iter().all(|&x| x < nx) && n.2.iter().all(|&y| y < ny);
        assert!(ok(&n0) && ok(&n1) && self.vel_memo.len() == self.grid.cells());
        let steps = self.steps;
        let mut fresh = true;
        let mut u = [0.0f64; 4];
        for b in 0..4 {
            for a in 0..4 {
                let (w0, w1) = (n0.1[a] * n0.3[b], n1.1[a] * n1.3[b]);
                let (c0, c1) = (n0.2[b] * nx + n0.0[a], n1.2[b] * nx + n1.0[a]);
                // SAFETY: columns < nx and rows < ny (asserted), so c < nx·ny = vel_memo.len().
                let (e0, e1) = unsafe { (*self.vel_memo.get_unchecked(c0), *self.vel_memo.get_unchecked(c1)) };
                fresh &= (e0.0 == steps) & (e1.0 == steps);
                let w = [w0, w0, w1, w1];
                let v = [e0.1, e0.2, e1.1, e1.2];
                for i in 0..4 {
                    u[i] += w[i] * v[i];
                }
            }
        }
        fresh.then_some([[u[0], u[1]], [u[2], u[3]]])
    }

    /// `velocity_memo` out of line, for a node the prefill did not cover (none in the coupled
    /// step; keeps the interpolation loop small).
    #[cold]
    #[inline(never)]
    fn velocity_memo_miss(&mut self, x: usize, y: usize) -> (f64, f64) {
        self.prefill_misses += 1;
        self.velocity_memo(x, y)
    }

    /// How many nodes of full 4 × 4 interpolation stencils were not prefilled, since
    /// construction: computed one by one on demand (the same values, slowly). The coupled
    /// step's prefill of the written blocks leaves none (`tests/vesicle_coupling.rs`).
    pub fn prefill_misses(&self) -> u64 {
        self.prefill_misses
    }

    /// Fills the velocity memo for the box of columns `x0..=x1` and rows `y0..=y1` (both
    /// unwrapped: wrapped here, a box as wide as the grid covers whole rows), with the values
    /// `velocity_memo` would compute: the same expression, node by node, in the same order,
    /// but row by row over contiguous runs, so that the compiler vectorises it (node by node
    /// the gather was 20 % of a crowded step). The Mach guard's `max_speed_memo` fills the
    /// whole grid with it; the coupled step fills only the written force blocks
    /// (`prefill_forced`). Nodes outside still work, computed on demand by `velocity_memo`.
    pub fn prefill_velocity(&mut self, x0: i64, x1: i64, y0: i64, y1: i64) {
        let (nx, ny) = (self.grid.nx as i64, self.grid.ny as i64);
        if x1 < x0 || y1 < y0 {
            return;
        }
        let rows = (y1 - y0 + 1).min(ny);
        let (c0, width) = if x1 - x0 + 1 >= nx { (0, nx) } else { (x0.rem_euclid(nx), x1 - x0 + 1) };
        for j in 0..rows {
            let y = (y0 + j).rem_euclid(ny) as usize;
            // At most two runs: up to the seam and after it.
            let first = width.min(nx - c0);
            let (c0, first) = (c0 as usize, first as usize);
            if first < width as usize {
                self.prefill_spans(y, &[(0, width as usize - first), (c0, c0 + first)]);
            } else {
                self.prefill_spans(y, &[(c0, c0 + first)]);
            }
        }
    }

    /// [`prefill_velocity`](Self::prefill_velocity) over the blocks of columns the force field
    /// was written in since it was last cleared (`ForceField::written_runs`): every node an IBM
    /// stencil of this step reaches, when the forces were spread with the stencils the
    /// interpolation uses (the coupled step). At R0 = 20 that is about 740 nodes where the
    /// vesicle's bounding box has 1600, in runs of whole four-node blocks (runs one block
    /// apart are joined).
    pub fn prefill_forced(&mut self) {
        for y in 0..self.grid.ny {
            if self.force.active[y] {
                let (spans, count) = forced_spans(&self.force, y, self.grid.nx);
                self.prefill_spans(y, &spans[..count]);
            }
        }
    }

    /// One step (`step`) and then `prefill_forced`, with the same memo entries: where the
    /// sweep runs in place, each forced row but the first and the last is prefilled inside
    /// the sweep, as soon as the rows it reads are written (row y − 1 after row y), while
    /// they are still in the near caches; the first and the last row after it (in a periodic
    /// box they read each other). Measured with phase timers, alternating in one binary
    /// (twenty-first session): the coupled step 79.4 against 80.5 µs (five pairs) and 83.7
    /// against 84.3 µs (four); the interpolation then finds the memo farther away (1.62–1.65
    /// against 1.37–1.39 µs), and prefetching the memo back before it gained nothing.
    pub fn step_prefilled(&mut self) -> WallStress {
        if !self.sweeps_in_place() {
            let stress = self.step();
            self.prefill_forced();
            return stress;
        }
        self.prefill_in_sweep = true;
        let stress = self.step();
        self.prefill_in_sweep = false;
        for y in [0, self.grid.ny - 1] {
            if self.force.active[y] {
                let (spans, count) = forced_spans(&self.force, y, self.grid.nx);
                self.prefill_spans(y, &spans[..count]);
            }
        }
        stress
    }

    /// `prefill_velocity` over the column spans [a, b) of row y (ascending, disjoint, within
    /// 0..nx). The row's source runs are set up once, and each span is computed in whole
    /// chunks of `PREFILL_CHUNK` nodes, widened within the interior columns where it is
    /// shorter than a chunk and overlapping its last chunk with the one before: a node
    /// computed twice, or one outside the span, gets the value `velocity_memo` would give
    /// it, and no chunk falls to a scalar remainder loop. Set up run by run, with the
    /// remainder node by node, the prefill of about 50 runs of 15 nodes per step took as long
    /// as 3 500 nodes in whole rows (nineteenth session, docs/performance.md).
    fn prefill_spans(&mut self, y: usize, spans: &[(usize, usize)]) {
        // The memo taken out while `parts` borrows the rest (a swap of the Vec's pointers,
        // no allocation).
        let mut memo = std::mem::take(&mut self.vel_memo);
        prefill_spans_dispatch(self.path, &self.parts(), &mut memo, y, spans);
        self.vel_memo = memo;
    }

    /// Post-collision populations (shifted) in the canonical layout `Grid::idx`, whatever
    /// slots the rows are in (for checkpoints and tests; allocates).
    pub fn populations(&self) -> Vec<T> {
        let mut out = Vec::with_capacity(self.grid.populations_len());
        for y in 0..self.grid.ny {
            for q in 0..Q {
                out.extend_from_slice(self.run(q, y));
            }
        }
        out
    }

    /// Replaces the populations (a checkpoint being restored), given in the canonical layout.
    /// Lengths must match.
    pub fn set_populations(&mut self, f: &[T], steps: u64) {
        let g = self.grid;
        assert_eq!(f.len(), g.populations_len());
        self.ring.shift = 0;
        for y in 0..g.ny {
            for q in 0..Q {
                self.f[self.ring.run(&g, q, y)].copy_from_slice(&f[g.run(q, y)]);
            }
        }
        self.steps = steps;
        // The memo's entries are stamped by step: with the populations replaced, none is
        // current (with the same count of steps, `velocity_memo` would serve the old values).
        for e in self.vel_memo.iter_mut() {
            e.0 = u64::MAX;
        }
    }

    /// The run of direction q in row y, wherever its slot is.
    fn run(&self, q: usize, y: usize) -> &[T] {
        &self.f[self.ring.run(&self.grid, q, self.ring.slot(y))]
    }

    /// Every row's runs.
    fn runs(&self) -> impl Iterator<Item = &[T]> {
        (0..self.grid.ny).flat_map(move |y| (0..Q).map(move |q| self.run(q, y)))
    }

    /// Index in `f` of population q at node (x, y).
    #[inline(always)]
    fn at(&self, q: usize, x: usize, y: usize) -> usize {
        self.ring.idx(&self.grid, q, x, self.ring.slot(y))
    }

    /// Sets every node from `init` (equilibrium plus the Chapman–Enskog non-equilibrium part
    /// f_neq = −τ⁺ w ρ/c_s² Q:∇u, Q = cc − c_s² I), then collides once so the buffer holds
    /// post-collision populations (the state the kernel streams from).
    pub fn init_with(&mut self, init: impl Fn(usize, usize) -> NodeInit) {
        let g = self.grid;
        for y in 0..g.ny {
            for x in 0..g.nx {
                let n = init(x, y);
                let tau = self.tau_at(x, y);
                let h = pre_collision_state(&n, tau);
                for (q, hq) in h.iter().enumerate() {
                    let i = self.at(q, x, y);
                    self.f[i] = T::from_f64(*hq);
                }
            }
        }
        self.collide_in_place();
    }

    /// At rest, ρ = 1 (h = 0 is also post-collision when there is no force).
    pub fn init_rest(&mut self) {
        self.init_with(|_, _| NodeInit { rho: 1.0, u: [0.0, 0.0], grad: [[0.0; 2]; 2] });
    }

    /// The linear Couette profile u_x = u_wall (y + ½)/ny of the channel (DESIGN.md §2,
    /// `init = shear`); a fluid at rest in a periodic box.
    pub fn init_shear(&mut self) {
        let Boundary::Channel { lat_u_wall } = self.cfg.boundary else {
            return self.init_rest();
        };
        let ny = self.grid.ny as f64;
        let gamma = lat_u_wall / ny;
        self.init_with(|_, y| NodeInit {
            rho: 1.0,
            u: [gamma * (y as f64 + 0.5), 0.0],
            grad: [[0.0, 0.0], [gamma, 0.0]],
        });
    }

    fn tau_at(&self, x: usize, y: usize) -> f64 {
        if self.inside[self.grid.cell(x, y)] != 0 {
            self.cfg.tau_in
        } else {
            self.cfg.tau_out
        }
    }

    /// One collision of the stored (pre-collision) populations, without streaming.
    fn collide_in_place(&mut self) {
        match self.cfg.collision {
            CollisionKind::Trt { .. } => self.collide_in_place_with::<Trt>(),
            CollisionKind::Bgk => self.collide_in_place_with::<Bgk>(),
        }
    }

    fn collide_in_place_with<C: Collide>(&mut self) {
        let g = self.grid;
        let (bx, by) = (self.cfg.lat_body_force[0], self.cfg.lat_body_force[1]);
        for y in 0..g.ny {
            for x in 0..g.nx {
                let mut h: [T; Q] = std::array::from_fn(|q| self.f[self.at(q, x, y)]);
                let (fx, fy) = self.force.get(x, y);
                let r = if self.inside[g.cell(x, y)] != 0 { &self.rates_in } else { &self.rates_out };
                C::collide::<T, true>(&mut h, T::from_f64(fx + bx), T::from_f64(fy + by), r);
                for (q, hq) in h.iter().enumerate() {
                    let i = self.at(q, x, y);
                    self.f[i] = *hq;
                }
            }
        }
    }

    /// One time step: stream + collide every row, measure the wall stress.
    pub fn step(&mut self) -> WallStress {
        let contrast = self.contrast_active();
        match (self.cfg.collision, contrast) {
            (CollisionKind::Trt { .. }, false) => self.sweep::<Trt, false>(),
            (CollisionKind::Trt { .. }, true) => self.sweep::<Trt, true>(),
            (CollisionKind::Bgk, false) => self.sweep::<Bgk, false>(),
            (CollisionKind::Bgk, true) => self.sweep::<Bgk, true>(),
        }
        self.steps += 1;
        self.wall_stress()
    }

    /// Whether this step overwrites `f` row by row (`sweep_in_place`) instead of writing
    /// `f_next`: one thread and a fast kernel path.
    fn sweeps_in_place(&self) -> bool {
        self.in_place && self.pool.is_none() && self.path != KernelPath::Reference
    }

    fn sweep<C: Collide, const CONTRAST: bool>(&mut self) {
        let in_place = self.sweeps_in_place();
        let (ctx, bufs) = self.split_for_sweep();
        if in_place {
            return sweep_in_place::<T, C, CONTRAST>(&ctx, bufs);
        }
        let g = ctx.grid;
        assert_eq!(bufs.f_next.len(), bufs.f.len(), "the second buffer is allocated with the setting that needs it");
        let mut ring = *bufs.ring;
        if ring.shift != 0 {
            // The first two-buffer step after one-buffer steps (a setting changed): rows back
            // to slots 0 … ny − 1, which the two-buffer sweep reads and writes. A rotation of
            // each direction plane in place, no allocation.
            for q in 0..Q {
                let plane = ring.idx(&g, q, 0, 0);
                bufs.f[plane..plane + ring.slots * g.nx].rotate_left(ring.shift * g.nx);
            }
            ring.shift = 0;
            *bufs.ring = ring;
        }
        let src = &bufs.f[..];
        let dst = SlotWriter::new(bufs.f_next, ring, g);
        let row = |y: usize| -> f64 {
            let mut inp = ctx.row_inputs(y, &src[..0]);
            inp.runs = source_runs(&ring, g, src, &ctx.links[y]);
            // SAFETY: each row takes its own slot's runs, once; nothing else touches f_next.
            let mut out = unsafe { dst.runs(y) };
            ctx.row::<C, CONTRAST>(y, &inp, &mut out)
        };
        match bufs.pool {
            None => {
                for (y, p) in bufs.row_momentum.iter_mut().enumerate() {
                    *p = row(y);
                }
            }
            Some(pool) => pool.install(|| {
                bufs.row_momentum.par_iter_mut().enumerate().for_each(|(y, p)| *p = row(y));
            }),
        }
        std::mem::swap(bufs.f, bufs.f_next);
    }

    /// The fields a sweep reads (`SweepContext`) and the ones it writes, borrowed apart.
    fn split_for_sweep(&mut self) -> (SweepContext<'_, T>, SweepBuffers<'_, T>) {
        let Fluid {
            grid,
            cfg,
            f,
            f_next,
            ring,
            row_copies,
            seam_runs,
            links,
            streaming_rows,
            rates_out,
            rates_in,
            inside,
            inside_rows,
            inside_columns,
            inside_columns_known,
            force,
            row_momentum,
            pool,
            path,
            vel_memo,
            steps,
            prefill_in_sweep,
            ..
        } = self;
        let prefill = prefill_in_sweep.then(|| SweepPrefill {
            memo: &mut vel_memo[..],
            body: cfg.lat_body_force,
            stamp: *steps + 1,
        });
        (
            SweepContext {
                grid: *grid,
                links,
                streaming_rows,
                inside,
                force,
                flag_rows: inside_rows.unwrap_or((1, 0)),
                flag_columns: inside_columns_known.then_some(&inside_columns[..]),
                rates_out,
                rates_in,
                path: *path,
                body: (T::from_f64(cfg.lat_body_force[0]), T::from_f64(cfg.lat_body_force[1])),
                has_body: cfg.lat_body_force != [0.0, 0.0],
            },
            SweepBuffers { f, f_next, ring, row_copies, seam_runs, row_momentum, pool: pool.as_ref(), prefill },
        )
    }

    /// The wall stress of the last step (zero in a periodic box).
    pub fn wall_stress(&self) -> WallStress {
        match self.cfg.boundary {
            Boundary::PeriodicBox => WallStress::default(),
            Boundary::Channel { .. } => {
                let nx = self.grid.nx as f64;
                WallStress { bottom: self.row_momentum[0] / nx, top: -self.row_momentum[self.grid.ny - 1] / nx }
            }
        }
    }

    /// The pre-collision populations f(t+1) − w at node (x, y), gathered along the same links
    /// the kernel uses (f64).
    pub fn pre_collision(&self, x: usize, y: usize) -> [f64; Q] {
        self.parts().pre_collision(x, y)
    }

    /// Total force (field + body) at a node.
    fn total_force(&self, x: usize, y: usize) -> (f64, f64) {
        self.parts().total_force(x, y)
    }

    /// (ρ, u_x, u_y) at a node, with the half-force velocity u = (Σ f c + F/2)/ρ.
    pub fn macroscopic(&self, x: usize, y: usize) -> (f64, f64, f64) {
        self.parts().macroscopic(x, y)
    }

    /// What the node quantities and the velocity prefill read, borrowed from this fluid.
    fn parts(&self) -> PrefillParts<'_, T> {
        PrefillParts {
            f: &self.f,
            ring: self.ring,
            grid: self.grid,
            links: &self.links,
            force: &self.force,
            body: self.cfg.lat_body_force,
            stamp: self.steps,
        }
    }

    /// The deviatoric stress σ'_xy of row `y`, averaged over x (numerics.md §4b):
    /// σ'_xy = −(1 − 1/(2τ⁺)) Σ f^neq c_x c_y − ½ (1 − 1/(2τ⁺)) (F_x u_y + F_y u_x),
    /// with f^neq = f − f^eq(ρ, u) of the pre-collision populations and the half-force u.
    pub fn row_shear_stress(&self, y: usize) -> f64 {
        let mut s = 0.0;
        for x in 0..self.grid.nx {
            let h = self.pre_collision(x, y);
            let (rho, ux, uy) = self.macroscopic(x, y);
            let drho = rho - 1.0;
            let pxy: f64 = (0..Q).map(|q| (h[q] - equilibrium_shifted(q, drho, ux, uy)) * (CX[q] * CY[q]) as f64).sum();
            let (fx, fy) = self.total_force(x, y);
            let k = 1.0 - 0.5 / self.tau_at(x, y);
            s += -k * pxy - 0.5 * k * (fx * uy + fy * ux);
        }
        s / self.grid.nx as f64
    }

    /// Total mass Σ ρ (post-collision and pre-collision totals are equal: collision conserves
    /// mass and streaming with bounce-back only moves it).
    pub fn total_mass(&self) -> f64 {
        // Rows in ascending y, as in the canonical layout: the same sum to the bit wherever
        // the rows are stored.
        self.cells_f64() + self.runs().flat_map(|r| r.iter()).map(|v| v.to_f64()).sum::<f64>()
    }

    fn cells_f64(&self) -> f64 {
        self.grid.cells() as f64
    }

    /// Density and velocity fields (ρ, u_x, u_y), indexed by `Grid::cell`. Allocates: for
    /// snapshots and tests, not for the time step.
    pub fn fields(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let g = self.grid;
        let mut rho = vec![0.0; g.cells()];
        let mut ux = vec![0.0; g.cells()];
        let mut uy = vec![0.0; g.cells()];
        for y in 0..g.ny {
            for x in 0..g.nx {
                let c = g.cell(x, y);
                (rho[c], ux[c], uy[c]) = self.macroscopic(x, y);
            }
        }
        (rho, ux, uy)
    }

    /// Largest |u| over the domain (for the Mach guard).
    pub fn max_speed(&self) -> f64 {
        let g = self.grid;
        let mut m: f64 = 0.0;
        for y in 0..g.ny {
            for x in 0..g.nx {
                let (_, ux, uy) = self.macroscopic(x, y);
                m = m.max((ux * ux + uy * uy).sqrt());
            }
        }
        m
    }

    /// [`max_speed`](Self::max_speed) through the velocity memo: the whole grid prefilled row
    /// by row (vectorised, `prefill_velocity`), then the largest u². The same value to the
    /// bit: the memo holds the same velocities, and √ is monotone, so the largest √ is the √ of
    /// the largest. The scalar sweep of `max_speed`, once per sample for the Mach guard, was
    /// 1 % of a coupled f32 run (perf, docs/performance.md).
    pub fn max_speed_memo(&mut self) -> f64 {
        let (nx, ny) = (self.grid.nx as i64, self.grid.ny as i64);
        self.prefill_velocity(0, nx - 1, 0, ny - 1);
        // Four running maxima by compares (a NaN is skipped, as `f64::max` skips it), then
        // the largest of them: the same value as one `f64::max` fold, since the largest of
        // a set does not depend on the order it is taken in, but four independent chains of
        // one `maxsd` each instead of one chain of `f64::max`'s three dependent instructions.
        let mut m = [0.0f64; 4];
        let chunks = self.vel_memo.chunks_exact(4);
        let rest = chunks.remainder();
        for c in chunks {
            for k in 0..4 {
                let v = c[k].1 * c[k].1 + c[k].2 * c[k].2;
                m[k] = if v > m[k] { v } else { m[k] };
            }
        }
        for e in rest {
            let v = e.1 * e.1 + e.2 * e.2;
            m[0] = if v > m[0] { v } else { m[0] };
        }
        let m2 = m.iter().fold(0.0f64, |a, &b| if b > a { b } else { a });
        m2.sqrt()
    }

    /// Whether every stored population is finite.
    ///
    /// Run by run, each run's values folded without stopping at the first non-finite one, so
    /// that the compiler vectorises the test: value by value, with a branch each, one check of
    /// a 200² f64 grid took 174 µs, a third of a µs per step at one sample every 480 steps,
    /// which the bare box of `bench coupled` does not pay; folded, 84–100 µs, about the time
    /// to read its 2.9 MB (compiled for AVX2 it was no faster; twenty-first session).
    pub fn all_finite(&self) -> bool {
        self.runs().all(|r| r.iter().fold(true, |ok, v| ok & v.is_finite()))
    }
}

/// Pre-collision shifted populations of a node: equilibrium plus the Chapman–Enskog first-order
/// part f_neq,i = −3 τ w_i ρ (c_ia c_ib − δ_ab/3) ∂_a u_b.
fn pre_collision_state(n: &NodeInit, tau: f64) -> [f64; Q] {
    let drho = n.rho - 1.0;
    std::array::from_fn(|q| {
        let c = [CX[q] as f64, CY[q] as f64];
        let mut qg = 0.0;
        for a in 0..2 {
            for b in 0..2 {
                let delta = if a == b { 1.0 / 3.0 } else { 0.0 };
                qg += (c[a] * c[b] - delta) * n.grad[a][b];
            }
        }
        equilibrium_shifted(q, drho, n.u[0], n.u[1]) - 3.0 * tau * W[q] * n.rho * qg
    })
}

/// The column spans [a, b) of the velocity prefill in row y: the runs of written force
/// blocks (`ForceField::written_runs`), runs one block apart joined (computing that block's
/// nodes costs less than another run: cachegrind, eleventh session); with more runs than
/// eight, the last span reaches the end of the row (a few nodes more, the same values).
fn forced_spans<T: Real>(force: &ForceField<T>, y: usize, nx: usize) -> ([(usize, usize); 8], usize) {
    let mut spans = [(0usize, 0usize); 8];
    let mut count = 0;
    let mut overflow = false;
    force.written_runs(y, |a, len| {
        if count > 0 && a <= spans[count - 1].1 + crate::forcing::BLOCK {
            spans[count - 1].1 = a + len;
        } else if count < spans.len() {
            spans[count] = (a, a + len);
            count += 1;
        } else {
            overflow = true;
        }
    });
    if overflow {
        spans[count - 1].1 = nx;
    }
    (spans, count)
}

/// What the node quantities (`Fluid::macroscopic` and the like) and the velocity prefill
/// read: the populations (`f`, rows where `ring` says), the links and the force, and the
/// stamp the prefill writes. Borrowed from a `Fluid` (`Fluid::parts`), or inside its sweep
/// (`sweep_in_place`), with the ring the sweep will leave.
struct PrefillParts<'a, T> {
    f: &'a [T],
    ring: RowRing,
    grid: Grid,
    links: &'a [[Link; Q]],
    force: &'a ForceField<T>,
    body: [f64; 2],
    stamp: u64,
}

impl<T: Real> PrefillParts<'_, T> {
    /// `Fluid::pre_collision`.
    fn pre_collision(&self, x: usize, y: usize) -> [f64; Q] {
        // A plain loop with the near wrap (|dx| ≤ 1): the `from_fn` closure with a
        // `rem_euclid` per direction was 8 % of a coupled step (IBM interpolation calls this
        // for every stencil node).
        let links = &self.links[y];
        // Ladd's term in rows next to a moving wall only, as the kernel applies it (elsewhere
        // adding its zeros changed at most the sign of a zero).
        let wall = links.iter().any(|l| l.add != 0.0);
        let mut h = [0.0; Q];
        for q in 0..Q {
            let l = links[q];
            let xs = self.grid.wrap_x_near(x as i64 - l.dx as i64);
            let v = self.f[self.ring.idx(&self.grid, l.src_q, xs, self.ring.slot(l.src_y))].to_f64();
            h[q] = if wall { v + T::from_f64(l.add).to_f64() } else { v };
        }
        h
    }

    /// `Fluid::total_force`.
    fn total_force(&self, x: usize, y: usize) -> (f64, f64) {
        let (fx, fy) = self.force.get(x, y);
        (fx + self.body[0], fy + self.body[1])
    }

    /// `Fluid::macroscopic`.
    fn macroscopic(&self, x: usize, y: usize) -> (f64, f64, f64) {
        let h = self.pre_collision(x, y);
        let (drho, jx, jy) = moments(&h);
        let (fx, fy) = self.total_force(x, y);
        let rho = 1.0 + drho;
        (rho, (jx + 0.5 * fx) / rho, (jy + 0.5 * fy) / rho)
    }
}

/// `Fluid::prefill_spans` on its parts: the edge columns and rows narrower than a chunk node
/// by node (`PrefillParts::macroscopic`), the rest in chunks (`prefill_row`).
#[inline(always)]
fn prefill_spans_with<T: Real>(
    p: &PrefillParts<'_, T>,
    vel_memo: &mut [(u64, f64, f64)],
    y: usize,
    spans: &[(usize, usize)],
) {
    let nx = p.grid.nx;
    let one = |memo: &mut [(u64, f64, f64)], x: usize| {
        let c = p.grid.cell(x, y);
        if memo[c].0 != p.stamp {
            let (_, ux, uy) = p.macroscopic(x, y);
            memo[c] = (p.stamp, ux, uy);
        }
    };
    // Edge columns wrap their reads: the scalar path.
    for &(a, b) in spans {
        if a == 0 {
            one(vel_memo, 0);
        }
        if b == nx {
            one(vel_memo, nx - 1);
        }
    }
    if nx < PREFILL_CHUNK + 2 {
        // Fewer interior columns than a chunk: node by node.
        for &(a, b) in spans {
            for x in a.max(1)..b.min(nx - 1) {
                one(vel_memo, x);
            }
        }
        return;
    }
    // Chunk starts (first, last), as interior indices i = x − 1: chunks at first,
    // first + CHUNK, … and last, which ends at the span's end.
    let mut chunks = [(0usize, 0usize); 8];
    assert!(spans.len() <= chunks.len(), "at most eight spans per row");
    let mut count = 0;
    for &(a, b) in spans {
        let (lo, hi) = (a.max(1), b.min(nx - 1));
        if hi <= lo {
            continue;
        }
        let first = lo.min(nx - 1 - PREFILL_CHUNK);
        let last = hi.saturating_sub(PREFILL_CHUNK).max(first);
        chunks[count] = (first - 1, last - 1);
        count += 1;
    }
    let links = &p.links[y];
    let n = nx - 2;
    let mut src: [&[T]; Q] = [&[]; Q];
    let mut adds = [0.0; Q];
    for q in 0..Q {
        // Direction q of node x reads column x − dx of run (src_y, src_q): contiguous for
        // the interior columns, whose reads never wrap. Index i is column 1 + i.
        let l = links[q];
        let start = p.ring.idx(&p.grid, l.src_q, 1, p.ring.slot(l.src_y)) as isize - l.dx as isize;
        src[q] = &p.f[start as usize..][..n];
        adds[q] = T::from_f64(l.add).to_f64();
    }
    let c = p.grid.cell(1, y);
    let row =
        PrefillRow { src, adds, fx: &p.force.fx[c..c + n], fy: &p.force.fy[c..c + n], body: p.body, stamp: p.stamp };
    prefill_row(&row, &chunks[..count], &mut vel_memo[c..c + n]);
}

/// [`prefill_spans_with`] in the widest instruction set of `path` for the prefill: of
/// `Fluid::prefill_spans` and of the one inside the sweep.
fn prefill_spans_dispatch<T: Real>(
    path: KernelPath,
    p: &PrefillParts<'_, T>,
    vel_memo: &mut [(u64, f64, f64)],
    y: usize,
    spans: &[(usize, usize)],
) {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn avx512<T: Real>(p: &PrefillParts<'_, T>, m: &mut [(u64, f64, f64)], y: usize, s: &[(usize, usize)]) {
        prefill_spans_with(p, m, y, s)
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn avx2<T: Real>(p: &PrefillParts<'_, T>, m: &mut [(u64, f64, f64)], y: usize, s: &[(usize, usize)]) {
        prefill_spans_with(p, m, y, s)
    }
    match path {
        // AVX-512 for f64 only: in one process (tenth session) it made the coupled f64 step
        // 1.5–2 % faster than AVX2, but a coupled f32 step 1–7 % slower (the sixth session
        // had found 6–10 % for f32, though it ran fewer instructions; docs/performance.md).
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the AVX-512 path is only chosen where `KernelPath::supported` holds.
        KernelPath::Avx512 if std::mem::size_of::<T>() == 8 => unsafe { avx512(p, vel_memo, y, spans) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 is checked here (a cached flag).
        KernelPath::Avx512 | KernelPath::Avx2 if std::is_x86_feature_detected!("avx2") => unsafe {
            avx2(p, vel_memo, y, spans)
        },
        _ => prefill_spans_with(p, vel_memo, y, spans),
    }
}

/// Nodes per chunk of the velocity prefill: one AVX-512 vector of f64 (two of AVX2).
const PREFILL_CHUNK: usize = 8;

/// The interior columns 1 … nx − 2 of one row for `Fluid::prefill_spans`, index i for column
/// 1 + i: the nine source runs of their pre-collision populations (`adds`: the wall terms),
/// their force and the stamp to write.
struct PrefillRow<'a, T> {
    src: [&'a [T]; Q],
    adds: [f64; Q],
    fx: &'a [T],
    fy: &'a [T],
    body: [f64; 2],
    stamp: u64,
}

/// The memo entries of the chunks (first, last) of a row: `pre_collision`, `moments`,
/// `total_force` and `macroscopic` written out, the same operations in the same order as
/// `Fluid::velocity_memo`, so the same bits. Compiled for AVX2 and, for f64, AVX-512 too
/// (inlined into `prefill_spans_dispatch`'s functions): in the baseline instruction set it
/// ran two lanes wide, and it was 4 % of a coupled f32 step (docs/performance.md).
#[inline(always)]
fn prefill_row<T: Real>(p: &PrefillRow<'_, T>, chunks: &[(usize, usize)], memo: &mut [(u64, f64, f64)]) {
    // Rows away from the walls skip the nine additions of zero, as `Fluid::pre_collision`
    // does: with run-time wall terms the loop kept nine broadcast vectors on the stack and
    // added each once per vector (its hottest instructions in a profile, fourteenth session).
    // A row next to a moving wall has some add ≠ 0: only then are the adds added.
    if p.adds.iter().any(|a| *a != 0.0) {
        prefill_row_with::<T, true>(p, chunks, memo)
    } else {
        prefill_row_with::<T, false>(p, chunks, memo)
    }
}

#[inline(always)]
fn prefill_row_with<T: Real, const WALL: bool>(
    p: &PrefillRow<'_, T>,
    chunks: &[(usize, usize)],
    memo: &mut [(u64, f64, f64)],
) {
    for &(first, last) in chunks {
        let mut i = first;
        loop {
            let i0 = i.min(last);
            let out: &mut [(u64, f64, f64); PREFILL_CHUNK] =
                (&mut memo[i0..i0 + PREFILL_CHUNK]).try_into().expect("a chunk");
            prefill_chunk::<T, WALL>(p, i0, out);
            if i0 == last {
                break;
            }
            i += PREFILL_CHUNK;
        }
    }
}

/// A full 4 × 4 stencil as `Fluid::interpolate_pair` takes it: columns, x weights, rows,
/// y weights.
pub(crate) type StencilRef<'a> = (&'a [usize; 4], &'a [f64; 4], &'a [usize; 4], &'a [f64; 4]);

/// The `PREFILL_CHUNK` nodes from interior index i (a loop the compiler vectorises whole).
/// Each run is read as one pack and widened (`Pack::widen`): converted value by value, the
/// f32 chunk took a scalar load, a conversion and a shuffle per value, and the prefill was 5 %
/// of the paper-size f32 run (perf, twenty-sixth session). With the packs widened, that run
/// was 1.020× as fast in one process (`benches/ab/ab.sh 7c2df05`, Zen 3), the coupled f64
/// step at Λ = 8 1.00× (same bits). Fully in packs instead (moments and velocities too), the
/// compiler paired the x and y velocities for the memo's stores and divided two lanes at a
/// time: 0.975×.
#[inline(always)]
fn prefill_chunk<T: Real, const WALL: bool>(
    p: &PrefillRow<'_, T>,
    i: usize,
    memo: &mut [(u64, f64, f64); PREFILL_CHUNK],
) {
    const C: usize = PREFILL_CHUNK;
    let mut h = [[0.0f64; C]; Q];
    for q in 0..Q {
        let s = Pack::<T, C>::load(&p.src[q][i..]).widen();
        h[q] = if WALL { (s + Pack::splat(p.adds[q])).0 } else { s.0 };
    }
    let fx = Pack::<T, C>::load(&p.fx[i..]).widen().0;
    let fy = Pack::<T, C>::load(&p.fy[i..]).widen().0;
    let [bx, by] = p.body;
    for k in 0..C {
        let hk = [h[0][k], h[1][k], h[2][k], h[3][k], h[4][k], h[5][k], h[6][k], h[7][k], h[8][k]];
        let (drho, jx, jy) = moments(&hk);
        let (fxi, fyi) = (fx[k] + bx, fy[k] + by);
        let rho = 1.0 + drho;
        memo[k] = (p.stamp, (jx + 0.5 * fxi) / rho, (jy + 0.5 * fyi) / rho);
    }
}

/// Hands out the destination runs of one slot of a population buffer: the 9 runs of a slot
/// lie in 9 direction planes (`RowRing::idx`), so rows written from several threads are not
/// disjoint chunks of the buffer, but disjoint sets of its runs.
struct SlotWriter<'a, T> {
    base: *mut T,
    ring: RowRing,
    grid: Grid,
    /// The buffer stays borrowed mutably while the writer lives.
    buf: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: a `SlotWriter` is a `&mut` to its buffer split by slot (`runs`' contract).
unsafe impl<T: Send> Send for SlotWriter<'_, T> {}
// SAFETY: as above; each slot's runs go to one holder at a time.
unsafe impl<T: Send> Sync for SlotWriter<'_, T> {}

impl<'a, T> SlotWriter<'a, T> {
    fn new(buf: &'a mut [T], ring: RowRing, grid: Grid) -> Self {
        assert!(buf.len() >= ring.buffer_len());
        SlotWriter { base: buf.as_mut_ptr(), ring, grid, buf: std::marker::PhantomData }
    }

    /// The 9 runs of slot `slot`, direction q at [q].
    ///
    /// # Safety
    /// While they live, no other `runs(slot)` of the same slot may be alive, and nothing else
    /// may read or write those runs.
    // `&self` handing out `&mut`: the point of the writer (rows on several threads), made
    // sound by the contract above.
    #[allow(clippy::mut_from_ref)]
    unsafe fn runs(&self, slot: usize) -> [&mut [T]; Q] {
        assert!(slot < self.ring.slots);
        let mut out: [&mut [T]; Q] = Default::default();
        for (q, o) in out.iter_mut().enumerate() {
            let r = self.ring.run(&self.grid, q, slot);
            // SAFETY: inside the buffer: with slot < slots the run ends within plane q, and the
            // buffer holds all Q planes (asserted in `new`); exclusive by the caller's contract.
            *o = unsafe { std::slice::from_raw_parts_mut(self.base.add(r.start), self.grid.nx) };
        }
        out
    }
}

/// What every row update of one sweep reads.
struct SweepContext<'a, T: Real> {
    grid: Grid,
    links: &'a [[Link; Q]],
    /// `Fluid::streaming_rows`.
    streaming_rows: &'a [bool],
    inside: &'a [u8],
    force: &'a ForceField<T>,
    /// First and last row with an inside flag ((1, 0): none).
    flag_rows: (usize, usize),
    /// Per row, the columns holding its flags (`Fluid::set_inside_rows`), if known.
    flag_columns: Option<&'a [(u32, u32)]>,
    rates_out: &'a Rates<T>,
    rates_in: &'a Rates<T>,
    path: KernelPath,
    body: (T, T),
    has_body: bool,
}

/// What one sweep writes.
struct SweepBuffers<'a, T: Real> {
    f: &'a mut PopulationBuffer<T>,
    f_next: &'a mut PopulationBuffer<T>,
    ring: &'a mut RowRing,
    row_copies: &'a mut [T],
    seam_runs: &'a [bool; Q],
    row_momentum: &'a mut [f64],
    pool: Option<&'a rayon::ThreadPool>,
    /// Set when the in-place sweep prefills the forced rows (`Fluid::step_prefilled`).
    prefill: Option<SweepPrefill<'a>>,
}

/// What the in-place sweep's prefill writes: the velocity memo, with the stamp of the step
/// being taken, and the body force it adds.
struct SweepPrefill<'a> {
    memo: &'a mut [(u64, f64, f64)],
    body: [f64; 2],
    stamp: u64,
}

impl<T: Real> SweepContext<'_, T> {
    /// How many rows from `y` on form a band for `kernel::update_band` in the one-buffer
    /// sweep with `ring` (0 or 1: row by row): rows that stream within y − 1 … y + 1
    /// (`Fluid::streaming_rows`), take the plain kernel (no force, no flag, no body force),
    /// are longer than 32 nodes, and whose source slots (of the old rows y − 1 … y + 1) and
    /// destination slot (that of the old row y − 2) each go up by one from row to row,
    /// without wrapping around the ring.
    fn band_from<const CONTRAST: bool>(&self, ring: &RowRing, y: usize) -> usize {
        let ny = self.grid.ny;
        // As `row`'s choice of the plain instance.
        let plain = |y: usize| {
            let flagged = CONTRAST && (self.flag_rows.0..=self.flag_rows.1).contains(&y);
            self.streaming_rows[y] && !self.has_body && !self.force.active[y] && !flagged
        };
        // Rows of more than two packs of the widest path (16 f32 lanes on AVX-512), which
        // `update_band` asks for.
        if self.path == KernelPath::Reference || self.grid.nx <= 32 || !plain(y) {
            return 0;
        }
        // Slots s of rows y − 1 (the lowest source) and of the new row y, and the highest
        // source row y + 1: the band ends before any of them would pass the last slot.
        let (lo, hi, d) = (ring.slot(y - 1), ring.slot(y + 1), ring.slot_of_new(y));
        let room = (ring.slots - lo).min(ring.slots - hi).min(ring.slots - d).min(ring.slots - ring.slot(y));
        let mut n = 1;
        while n < room && y + n < ny && plain(y + n) {
            n += 1;
        }
        n
    }

    /// The inputs of row y, with empty source runs for the caller to fill in place (a filled
    /// array moved into the struct was a `memcpy` call per row, 0.9 % of a coupled f32 step).
    #[inline(always)]
    fn row_inputs<'b>(&'b self, y: usize, empty: &'b [T]) -> RowInputs<'b, T> {
        let g = self.grid;
        let cells = g.cell(0, y)..g.cell(0, y) + g.nx;
        RowInputs {
            grid: g,
            runs: [empty; Q],
            links: &self.links[y],
            inside: &self.inside[cells.clone()],
            fx: &self.force.fx[cells.clone()],
            fy: &self.force.fy[cells],
            force_mask: self.force.row_mask(y).unwrap_or(u64::MAX),
            flag_columns: self.flag_columns.map_or((0, g.nx), |c| (c[y].0 as usize, c[y].1 as usize)),
            body: self.body,
            rates_out: self.rates_out,
            rates_in: self.rates_in,
        }
    }

    /// Row y through the kernel, from `inp` (`row_inputs` with the source runs filled in) into
    /// `out` (its 9 destination runs), with the per-row fast paths; returns the row's wall
    /// momentum.
    #[inline(always)]
    fn row<C: Collide, const CONTRAST: bool>(&self, y: usize, inp: &RowInputs<'_, T>, out: &mut RowOut<'_, T>) -> f64 {
        // Rows without a flag take the uniform-τ kernel: with no flag set the flagged one
        // selects the outside rates everywhere, so the bits are the same, but the hoisted
        // rates make it faster (the flagged kernel was 70 % of a one-vesicle step's time,
        // run on every row).
        // The reference path runs every row with the general kernel (forced, and flagged
        // when the contrast is on), so that `tests/kernel_equivalence.rs` checks these
        // per-row fast paths (DESIGN.md §6) too.
        let (forced, flagged) = if self.path == KernelPath::Reference {
            (true, CONTRAST)
        } else {
            (self.has_body || self.force.active[y], CONTRAST && (self.flag_rows.0..=self.flag_rows.1).contains(&y))
        };
        let path = self.path;
        match (forced, flagged) {
            (true, true) => dispatch::<T, C, true, true>(path, inp, out),
            (true, false) => dispatch::<T, C, true, false>(path, inp, out),
            (false, true) => dispatch::<T, C, false, true>(path, inp, out),
            (false, false) => dispatch::<T, C, false, false>(path, inp, out),
        }
    }
}

/// Whether row `y`, with these links, streams every population from the rows y − 1, y,
/// y + 1 (direction q from row y − c_qy, column x − c_qx), without a wall and without crossing
/// the periodic seam in y: the rows `sweep_in_place` may put in a band.
fn streams_within(links: &[Link; Q], y: usize) -> bool {
    links.iter().enumerate().all(|(q, l)| {
        let dy = CY[q] as i64;
        l.src_q == q && l.src_y as i64 == y as i64 - dy && l.dx == CX[q] && l.add == 0.0 && !l.wall
    })
}

/// Which runs the one-buffer sweep must save before a row's slot is overwritten (by the new
/// row two above it, `RowRing`): those read by a row two or more rows above. Only the last row
/// of a periodic box reads so far (row 0, across the seam, its c_y = −1 runs 4, 7, 8); every
/// other link pulls from the rows y − 1, y, y + 1. So the runs returned are row 0's.
fn seam_runs(links: &[[Link; Q]]) -> [bool; Q] {
    let mut save = [false; Q];
    for (y, row) in links.iter().enumerate() {
        for l in row {
            if l.src_y + RowRing::SPARE <= y {
                assert_eq!(l.src_y, 0, "only row 0 is read after its slot is reused");
                save[l.src_q] = true;
            }
        }
    }
    save
}

/// The step with one population buffer, rows in ascending y. A row pulls from the old rows
/// y − 1, y and y + 1 only (and across the seam of a periodic box). The new row y goes into
/// the slot of the old row y − 2 (`RowRing::slot_of_new`; rows 0 and 1 into the two spare
/// slots), which every row still to be swept has done reading: the row y − 1 was the last to
/// read it. So no row is copied, except in a periodic box the runs of row 0 that the last
/// row pulls across the seam (`seam_runs`, copied once per step into `first`, since row 2
/// overwrites row 0's slot). The kernel reads the same values as from the other buffer, so
/// the bits are the same (`tests/kernel_equivalence.rs`, where the reference path sweeps
/// with two buffers). Why one buffer: the working set halves, so an f32 200² grid fits a
/// 2 MiB L2 cache; why the ring: the earlier one-buffer sweep wrote each row over its own old
/// values and first copied the runs still to be read into row buffers, and those copies were
/// 22 % of a coupled f64 step's samples (docs/performance.md, ninth session).
///
/// Runs of plain rows whose slots follow each other go through the kernel as one band
/// (`SweepContext::band_from`, `kernel::update_band`): the row set-up, the sweep's and the
/// kernel's, is done once per band. In a 200² f32 box it had been about 1000 instructions per
/// row next to 3500 for the row's 25 packs; with bands the box runs 1.08× as fast, the
/// coupled f64 step at Λ = 8 1.05× (in one process, twenty-seventh session). The forced rows'
/// prefill runs after the band that holds the row above them (the same values: those rows
/// are final).
fn sweep_in_place<T: Real, C: Collide, const CONTRAST: bool>(ctx: &SweepContext<'_, T>, bufs: SweepBuffers<'_, T>) {
    let g = ctx.grid;
    let (ny, nx, rl) = (g.ny, g.nx, g.row_len());
    let ring = *bufs.ring;
    let f = &mut bufs.f[..];
    let first = &mut bufs.row_copies[..rl];
    if bufs.seam_runs.contains(&true) {
        for q in (0..Q).filter(|&q| bufs.seam_runs[q]) {
            first[q * nx..(q + 1) * nx].copy_from_slice(&f[ring.run(&g, q, ring.slot(0))]);
        }
    }
    let first = &*first;
    assert_eq!(f.len(), ring.buffer_len());
    let base = f.as_mut_ptr();
    let len = f.len();
    // The ring as the sweep leaves it: the new row y in `slot_of_new(y)`.
    let mut new_ring = ring;
    new_ring.advance();
    let mut prefill = bufs.prefill;
    let mut y = 0;
    while y < ny {
        // A band of plain rows through the kernel at once (`kernel::update_band`): rows that
        // stream every link within y − 1 … y + 1, hold no force and no flag, and whose source
        // and destination slots follow each other in the buffer.
        let rows = ctx.band_from::<CONTRAST>(&ring, y);
        if rows >= 2 {
            let row0 = ctx.row_inputs(y, &first[..0]);
            let mut src = [std::ptr::null::<T>(); Q];
            let mut dst = [std::ptr::null_mut::<T>(); Q];
            let d = ring.slot_of_new(y);
            for q in 0..Q {
                let s = ring.slot(ctx.links[y][q].src_y);
                // Row y + r reads slot s + r and writes slot d + r (`band_from`): inside `f`.
                assert!(s + rows <= ring.slots && d + rows <= ring.slots);
                src[q] = base.wrapping_add(ring.idx(&g, q, 0, s)) as *const T;
                dst[q] = base.wrapping_add(ring.idx(&g, q, 0, d));
            }
            // SAFETY: rows y … y + rows − 1 read the slots of the old rows y − 1 … y + rows and
            // write those of the old rows y − 2 … y + rows − 3, runs of `nx` values inside `f`
            // (asserted above). A row never writes a slot that it or a later row reads (the
            // new row y takes the slot of the old row y − 2, `RowRing::slot_of_new`).
            unsafe { dispatch_band::<T, C>(ctx.path, &row0, &src, &dst, rows) };
            for r in y..y + rows {
                bufs.row_momentum[r] = 0.0;
                sweep_prefill(ctx, &mut prefill, new_ring, base, len, r);
            }
            y += rows;
            continue;
        }
        let d = ring.slot_of_new(y);
        assert!(d < ring.slots);
        // The row's destination runs live in this block only: the prefill below reads them.
        {
            let mut out: RowOut<'_, T> = Default::default();
            for (q, o) in out.iter_mut().enumerate() {
                // SAFETY: run q of slot d is inside `f` (d < slots); the source runs below are
                // other slots (asserted), so `out` aliases none of them. Raw pointers rather than
                // `split_at_mut` and a branch per run: the row set-up was 3 % of a coupled f32 step.
                *o = unsafe { std::slice::from_raw_parts_mut(base.add(ring.idx(&g, q, 0, d)), nx) };
            }
            let mut inp = ctx.row_inputs(y, &first[..0]);
            for (run, l) in inp.runs.iter_mut().zip(&ctx.links[y]) {
                *run = if l.src_y + RowRing::SPARE <= y {
                    // Row 0 for the last row of a periodic box: its slot holds the new row 2.
                    &first[l.src_q * nx..(l.src_q + 1) * nx]
                } else {
                    let s = ring.slot(l.src_y);
                    assert!(s != d && s < ring.slots, "a row still to be read is never overwritten");
                    // SAFETY: run src_q of slot s lies inside `f` and outside slot d.
                    unsafe { std::slice::from_raw_parts(base.add(ring.idx(&g, l.src_q, 0, s)), nx) }
                };
            }
            bufs.row_momentum[y] = ctx.row::<C, CONTRAST>(y, &inp, &mut out);
        }
        sweep_prefill(ctx, &mut prefill, new_ring, base, len, y);
        y += 1;
    }
    bufs.ring.advance();
}

/// After the new row `y` of the one-buffer sweep: the prefill of row r = y − 1 if it is
/// forced. Row r reads the new rows r − 1, r and r + 1 = y, all written now and none
/// overwritten later in this sweep (each new row takes the slot of an old one). The first and
/// the last row are left to the caller (in a periodic box they read each other).
#[inline(always)]
fn sweep_prefill<T: Real>(
    ctx: &SweepContext<'_, T>,
    prefill: &mut Option<SweepPrefill<'_>>,
    new_ring: RowRing,
    base: *mut T,
    len: usize,
    y: usize,
) {
    if let (Some(SweepPrefill { memo, body, stamp }), true) = (prefill.as_mut(), y >= 2) {
        let r = y - 1;
        if ctx.force.active[r] {
            // SAFETY: no mutable borrow of `f` is alive here (the row's `out` was dropped, the
            // source runs are shared), and this shared one ends with the call.
            let f = unsafe { std::slice::from_raw_parts(base as *const T, len) };
            let parts = PrefillParts {
                f,
                ring: new_ring,
                grid: ctx.grid,
                links: ctx.links,
                force: ctx.force,
                body: *body,
                stamp: *stamp,
            };
            let (spans, count) = forced_spans(ctx.force, r, ctx.grid.nx);
            prefill_spans_dispatch(ctx.path, &parts, memo, r, &spans[..count]);
        }
    }
}

#[cfg(test)]
impl FluidConfig {
    /// A TRT channel (magic 3/16) of nx × ny nodes, its top wall moving at `lat_u_wall`, τ = 1
    /// inside and out, no body force: the tests' plain fluid.
    pub(crate) fn test_channel(nx: usize, ny: usize, lat_u_wall: f64, threads: usize) -> Self {
        FluidConfig {
            nx,
            ny,
            boundary: Boundary::Channel { lat_u_wall },
            collision: CollisionKind::Trt { magic: 0.1875 },
            tau_out: 1.0,
            tau_in: 1.0,
            lat_body_force: [0.0, 0.0],
            threads,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saved(boundary: Boundary, ny: usize) -> Vec<usize> {
        let grid = Grid { nx: 12, ny };
        let links: Vec<[Link; Q]> = (0..grid.ny).map(|y| boundary.row_links(&grid, y)).collect();
        (0..Q).filter(|q| seam_runs(&links)[*q]).collect()
    }

    fn channel(threads: usize) -> Fluid<f64> {
        let cfg = FluidConfig::test_channel(20, 10, 0.01, threads);
        Fluid::new(cfg).unwrap()
    }

    /// The one-buffer sweep's bands (`SweepContext::band_from`, `kernel::update_band`) hold
    /// plain rows only (streaming within y − 1 … y + 1, no force, no flag), and their source and
    /// destination slots go up by one from row to row without passing the ring's last slot,
    /// whatever the ring's shift: checked over as many steps as the ring has slots, so that
    /// the wrap falls on every row. Most rows go in bands: the ring's wrap leaves three rows
    /// to go one by one (where the highest source, the middle and then the lowest source
    /// slot or the destination slot is the last one), and a plain row left alone between
    /// them and a forced or flagged one goes alone too, so at least 5 of the 10 plain rows.
    /// The bits of the band sweep are `tests/kernel_equivalence.rs`'s.
    #[test]
    fn bands_hold_plain_rows_whose_slots_follow_each_other() {
        let cfg = FluidConfig { boundary: Boundary::PeriodicBox, ..FluidConfig::test_channel(40, 14, 0.0, 1) };
        let mut f = Fluid::<f64>::new(cfg).unwrap();
        f.init_shear();
        if f.kernel_path() == KernelPath::Reference {
            return;
        }
        let ny = f.grid().ny;
        for step in 0..ny + 2 {
            // Row 6 forced and row 9 flagged: neither may be in a band.
            f.force_mut().clear();
            f.force_mut().add(3, 6, 1e-6, 0.0);
            let g = f.grid();
            f.inside_mut().fill(0);
            f.inside_mut()[g.cell(5, 9)] = 1;
            f.flags_changed();
            let (ctx, bufs) = f.split_for_sweep();
            let ring = *bufs.ring;
            let (mut y, mut banded, mut bands) = (0, 0, 0);
            while y < ny {
                let n = ctx.band_from::<true>(&ring, y);
                if n >= 2 {
                    for r in y..y + n {
                        assert!(r >= 1 && r + 1 < ny && r != 6 && r != 9, "step {step}: row {r} in a band");
                        for k in [r - 1, r, r + 1] {
                            assert_eq!(ring.slot(k), ring.slot(k - (r - y)) + (r - y), "step {step}: source row {k}");
                        }
                        assert_eq!(ring.slot_of_new(r), ring.slot_of_new(y) + (r - y), "step {step}: new row {r}");
                    }
                    banded += n;
                    bands += 1;
                }
                y += n.max(1);
            }
            // Rows 1 … 12 less rows 6 and 9: 10 plain rows.
            assert!(bands >= 1 && banded >= 5, "step {step}: {banded} rows in {bands} bands");
            f.step();
        }
    }

    /// One thread holds one population buffer; the second is allocated by the settings that
    /// sweep with two (several threads, the reference path, `set_in_place(false)`), before any
    /// step, and each of them then steps.
    #[test]
    fn a_one_thread_fluid_holds_one_population_buffer() {
        // 10 rows and the ring's 2 spare slots (`RowRing`), in planes padded by `plane_pad`.
        let one = 9 * (20 * (10 + 2) + crate::field::plane_pad(20, 12, 8)) * 8;
        let mut f = channel(1);
        assert_eq!((f.population_bytes(), f.in_place()), (one, true));
        f.step();
        assert_eq!(f.population_bytes(), one);
        f.set_in_place(false);
        assert_eq!((f.population_bytes(), f.in_place()), (2 * one, false));
        f.step();
        let mut r = channel(1);
        r.set_kernel_path(KernelPath::Reference).unwrap();
        assert_eq!((r.population_bytes(), r.in_place()), (2 * one, false));
        r.step();
        let mut t = channel(2);
        assert_eq!((t.population_bytes(), t.in_place()), (2 * one, false));
        t.step();
        assert!(f.all_finite() && r.all_finite() && t.all_finite());
    }

    /// In forced and flagged rows, the packs outside the columns that hold their force and
    /// flags take the plain collision (`kernel::general_columns`), and the populations and
    /// the wall stress stay those of the reference path to the bit: flags declared through
    /// `set_inside_rows` with their exact columns (a pack's first and last lane, one column,
    /// across the x seam), forces in a few blocks (also on the wall rows), f64 and f32, on
    /// the detected, the AVX2 and the portable path. Halfway, a flag is set through `inside_mut` outside
    /// the declared columns (in a declared row, so no `flags_changed` is needed): from then on
    /// the columns are unknown, and that flag's pack must take the flagged collision too.
    #[test]
    fn packs_outside_the_force_and_flag_columns_collide_to_the_reference_bits() {
        fn run<T: Real>(path: KernelPath) -> (Vec<T>, Vec<u64>) {
            let cfg = FluidConfig { tau_in: 4.0, ..FluidConfig::test_channel(72, 10, 0.04, 1) };
            let mut f = Fluid::<T>::new(cfg).unwrap();
            f.set_kernel_path(path).unwrap();
            f.init_shear();
            let g = f.grid();
            let mut columns = vec![(g.nx as u32, 0u32); g.ny];
            // Row, then flagged column runs [a, b). Row 3's first flag, column 31, is the last
            // lane of a pack of 4, 8 or 16 lanes; its last, column 40, the first lane of a pack
            // of 4 or 8 (f64).
            let flagged: [(usize, &[(usize, usize)]); 4] =
                [(3, &[(31, 41)]), (4, &[(17, 40)]), (5, &[(0, 3), (69, 72)]), (6, &[(8, 9)])];
            for (y, runs) in flagged {
                for &(a, b) in runs {
                    f.inside[g.cell(a, y)..g.cell(b - 1, y) + 1].fill(1);
                    columns[y] = (columns[y].0.min(a as u32), columns[y].1.max(b as u32));
                }
            }
            f.set_inside_rows(Some((3, 6)), &columns);
            let mut stress = Vec::new();
            for step in 0..12 {
                f.force_mut().clear();
                for (x, y) in [(30, 0), (20, 2), (34, 3), (44, 4), (70, 5), (9, 7), (50, 9)] {
                    f.force_mut().add(x, y, 1e-5 * (step + 1) as f64, -2e-5);
                }
                if step == 6 {
                    f.inside_mut()[g.cell(60, 4)] = 1;
                }
                let w = f.step();
                stress.extend([w.bottom.to_bits(), w.top.to_bits()]);
            }
            (f.populations(), stress)
        }
        fn check<T: Real>(path: KernelPath) {
            let (fast, fast_stress) = run::<T>(path);
            let (slow, slow_stress) = run::<T>(KernelPath::Reference);
            assert_eq!(fast_stress, slow_stress, "{} {:?}: wall stress", T::NAME, path);
            for (i, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert_eq!(a.to_f64().to_bits(), b.to_f64().to_bits(), "{} {:?}: population {i}", T::NAME, path);
            }
        }
        // AVX2 too where the CPU has it: its f64 packs are two registers wide, not one.
        for path in [KernelPath::detect(), KernelPath::Avx2, KernelPath::Portable].into_iter().filter(|p| p.supported())
        {
            check::<f64>(path);
            check::<f32>(path);
        }
    }

    /// `step_prefilled` (the forced rows prefilled inside the sweep, the first and last row
    /// after it) leaves the same populations and the same memo entries, bit for bit and stamp
    /// for stamp, as `step` and then `prefill_forced`: forces written in blocks on every row
    /// (so also rows 0, 1, ny − 2 and ny − 1, and across the x seam), in a moving-wall
    /// channel and a periodic box, f64 and f32, on the detected and the portable path, over
    /// several steps.
    #[test]
    fn the_prefill_inside_the_sweep_equals_the_prefill_after_it() {
        fn check<T: Real>(boundary: Boundary, path: KernelPath) {
            let cfg = FluidConfig { boundary, ..FluidConfig::test_channel(37, 11, 0.04, 1) };
            let make = || {
                let mut f = Fluid::<T>::new(cfg).unwrap();
                f.set_kernel_path(path).unwrap();
                f.init_shear();
                f
            };
            let (mut a, mut b) = (make(), make());
            assert!(a.sweeps_in_place() || path == KernelPath::Reference);
            for step in 0..4usize {
                for f in [&mut a, &mut b] {
                    let field = f.force_mut();
                    field.clear();
                    for y in 0..11 {
                        // Two runs per row, one of them across the seam in x, moving per step.
                        for x in [(3 * y + step) % 37, (3 * y + step + 17) % 37, 36, 0] {
                            field.add(x, y, 1e-4 * (x as f64 - 18.0), -2e-4 * (y as f64 - 5.0));
                        }
                    }
                }
                let sa = a.step_prefilled();
                let sb = b.step();
                b.prefill_forced();
                assert_eq!((sa.bottom.to_bits(), sa.top.to_bits()), (sb.bottom.to_bits(), sb.top.to_bits()));
                assert!(a
                    .populations()
                    .iter()
                    .zip(b.populations())
                    .all(|(x, y)| x.to_f64().to_bits() == y.to_f64().to_bits()));
                let stamped = a.vel_memo.iter().filter(|e| e.0 == a.steps).count();
                assert!(stamped > 11 * 8, "step {step}: {stamped} nodes prefilled");
                for (c, (ea, eb)) in a.vel_memo.iter().zip(&b.vel_memo).enumerate() {
                    assert_eq!(
                        (ea.0, ea.1.to_bits(), ea.2.to_bits()),
                        (eb.0, eb.1.to_bits(), eb.2.to_bits()),
                        "{} {:?} step {step}: node {c}",
                        T::NAME,
                        path
                    );
                }
            }
        }
        for boundary in [Boundary::Channel { lat_u_wall: 0.04 }, Boundary::PeriodicBox] {
            for path in [KernelPath::detect(), KernelPath::Portable] {
                check::<f64>(boundary, path);
                check::<f32>(boundary, path);
            }
        }
    }

    /// `all_finite` finds a single NaN or infinite population wherever it lies (every
    /// direction, both wall rows, the first and last column, f64 and f32), and passes a
    /// finite state; `max_speed_memo` equals the largest `macroscopic` speed to the bit, also
    /// for a grid whose node count is no multiple of its four running maxima.
    #[test]
    fn all_finite_finds_any_non_finite_population_and_the_max_speed_is_the_scalar_one() {
        fn check<T: Real>(nx: usize, ny: usize) {
            let mut f = Fluid::<T>::new(FluidConfig::test_channel(nx, ny, 0.05, 1)).unwrap();
            f.init_shear();
            for _ in 0..3 {
                f.step();
            }
            assert!(f.all_finite());
            let g = f.grid();
            let mut scalar = 0.0f64;
            for y in 0..g.ny {
                for x in 0..g.nx {
                    let (_, ux, uy) = f.macroscopic(x, y);
                    scalar = scalar.max((ux * ux + uy * uy).sqrt());
                }
            }
            assert!(scalar > 0.0);
            assert_eq!(f.max_speed_memo().to_bits(), scalar.to_bits());
            let good = f.populations();
            let steps = f.steps;
            for (k, bad) in [(0, f64::NAN), (good.len() - 1, f64::INFINITY), (good.len() / 2 + 7, f64::NEG_INFINITY)] {
                for q in [k, (k + 5 * g.nx) % good.len()] {
                    let mut p = good.clone();
                    p[q] = T::from_f64(bad);
                    f.set_populations(&p, steps);
                    assert!(!f.all_finite(), "{bad} at {q} of {} ({}×{})", p.len(), nx, ny);
                }
            }
            f.set_populations(&good, steps);
            assert!(f.all_finite());
            // The fastest node last in the memo (the remainder of the four maxima when the
            // node count is no multiple of four): a +x population pulled into (nx − 1, ny − 1).
            let q = (0..Q).find(|&q| CX[q] == 1 && CY[q] == 0).unwrap();
            let mut p = good.clone();
            let at = ((ny - 1) * Q + q) * nx + nx - 2;
            p[at] = T::from_f64(p[at].to_f64() + 0.3);
            f.set_populations(&p, steps);
            let (_, ux, uy) = f.macroscopic(nx - 1, ny - 1);
            let fastest = (ux * ux + uy * uy).sqrt();
            assert!(fastest > 2.0 * scalar);
            assert_eq!(f.max_speed_memo().to_bits(), fastest.to_bits());
        }
        check::<f64>(13, 7);
        check::<f32>(13, 7);
        check::<f64>(16, 9);
    }

    /// `prefill_velocity` fills the velocity memo in chunks of eight nodes, vectorised, adding
    /// Ladd's term in the rows next to a moving wall only; `macroscopic` computes one node, the
    /// reference it must equal to the bit. Every node of a sheared channel (both wall rows) and
    /// of a periodic box (the seams), under a force field, f64 and f32; then boxes of columns
    /// narrower than a chunk, across the seam and along it, where the chunks are widened and
    /// every node they reach must still hold its own value; and rows too narrow for a chunk.
    #[test]
    fn the_prefilled_velocities_equal_the_node_by_node_ones_to_the_bit() {
        fn check<T: Real>(boundary: Boundary, nx: usize) {
            let cfg = FluidConfig {
                nx,
                ny: 9,
                boundary,
                collision: CollisionKind::Trt { magic: 0.1875 },
                tau_out: 1.0,
                tau_in: 1.0,
                lat_body_force: [1e-6, 0.0],
                threads: 1,
            };
            let mut f = Fluid::<T>::new(cfg).unwrap();
            f.init_shear();
            let g = f.grid();
            // A column box [x0, x1] (unwrapped) is prefilled: its nodes are stamped, and every
            // stamped node (also those a widened chunk reached) holds `macroscopic`'s value.
            let check_box = |f: &mut Fluid<T>, x0: i64, x1: i64| {
                f.prefill_velocity(x0, x1, 0, g.ny as i64 - 1);
                for y in 0..g.ny {
                    for x in 0..g.nx {
                        let (stamp, mx, my) = f.vel_memo[g.cell(x, y)];
                        let inside = (x0..=x1).any(|c| c.rem_euclid(g.nx as i64) == x as i64);
                        assert!(!inside || stamp == f.steps, "nx {nx}: node ({x}, {y}) of [{x0}, {x1}] not prefilled");
                        if stamp == f.steps {
                            let (_, ux, uy) = f.macroscopic(x, y);
                            assert_eq!(
                                (mx.to_bits(), my.to_bits()),
                                (ux.to_bits(), uy.to_bits()),
                                "nx {nx}: node ({x}, {y})"
                            );
                        }
                    }
                }
            };
            let boxes = [(0, g.nx as i64 - 1), (3, 5), (-2, 1), (g.nx as i64 - 3, g.nx as i64 - 1), (1, 1)];
            for (step, (x0, x1)) in boxes.into_iter().enumerate() {
                for (x, y) in [(0, 0), (3, 4), (nx - 1, 8), (10 % nx, 1)] {
                    f.force_mut().add(x, y, 1e-4 * (step + 1) as f64, -2e-4);
                }
                // A new step each time, so that no stamp is left from the box before.
                f.step();
                check_box(&mut f, x0, x1);
            }
        }
        for nx in [21, 6, 10, 11] {
            check::<f64>(Boundary::Channel { lat_u_wall: 0.01 }, nx);
            check::<f64>(Boundary::PeriodicBox, nx);
        }
        check::<f32>(Boundary::Channel { lat_u_wall: 0.01 }, 21);
    }

    /// The one-buffer sweep saves exactly the runs read after the new row two above took their
    /// row's slot: in a periodic box of 3 or more rows the c_y = −1 runs 4, 7, 8 of row 0, which
    /// the last row pulls across the seam (`seam_runs` asserts no other row is read so late);
    /// nothing in a box of 1 or 2 rows (row 0's slot is not reused before the last row) and
    /// nothing in a channel (whose bounce-back links read the wall row itself). D2Q9 numbering
    /// of `lattice::d2q9`.
    #[test]
    fn the_in_place_sweep_saves_the_runs_read_after_they_are_overwritten() {
        assert_eq!((CY[4], CY[7], CY[8]), (-1, -1, -1), "numbering assumed above");
        let periodic = Boundary::PeriodicBox;
        let channel = Boundary::Channel { lat_u_wall: 0.01 };
        for ny in [3, 4, 7] {
            assert_eq!(saved(periodic, ny), [4, 7, 8], "periodic, {ny} rows");
        }
        for ny in [1, 2] {
            assert_eq!(saved(periodic, ny), [] as [usize; 0], "periodic, {ny} rows");
        }
        for ny in [2, 3, 7] {
            assert_eq!(saved(channel, ny), [] as [usize; 0], "channel, {ny} rows");
        }
    }
}
