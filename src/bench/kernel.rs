//! `rheosweep bench kernel`: fluid-only MLUPS in a periodic box (no walls, no force, uniform τ).
use serde::Serialize;
use std::time::Instant;
use vesicle_lbm::precision::Real;
use vesicle_lbm::{Boundary, CollisionKind, Fluid, FluidConfig};

/// One measured case.
#[derive(Debug, Clone, Serialize)]
pub struct KernelResult {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// `trt` or `bgk`.
    pub collision: String,
    /// `f64` or `f32`.
    pub precision: String,
    /// Threads of the row-parallel sweep.
    pub threads: usize,
    /// Steps timed (after a warm-up).
    pub steps: u64,
    /// Wall time of the timed steps.
    pub wall_seconds: f64,
    /// Million lattice updates per second.
    pub mlups: f64,
    /// Kernel path measured.
    pub simd: String,
    /// `one_buffer` (the in-place sweep of one thread) or `two_buffers` (several threads).
    pub sweep: String,
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct KernelCase {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// Collision operator.
    pub collision: CollisionKind,
    /// `f64` or `f32`.
    pub precision: String,
    /// Threads.
    pub threads: usize,
    /// Minimum timed wall time in seconds (steps are added until it is reached).
    pub min_seconds: f64,
    /// Kernel path (None: the fastest this CPU has).
    pub path: Option<vesicle_lbm::KernelPath>,
}

/// Times one case: warm-up, then batches of steps until `min_seconds` have passed.
pub fn measure(case: &KernelCase) -> anyhow::Result<KernelResult> {
    match case.precision.as_str() {
        "f64" => measure_typed::<f64>(case),
        "f32" => measure_typed::<f32>(case),
        other => anyhow::bail!("precision must be f64 or f32, not {other:?}"),
    }
}

/// The measured fluid: a periodic box, no walls, no force, uniform τ, a gentle initial flow.
pub fn periodic_box<T: Real>(
    nx: usize,
    ny: usize,
    collision: CollisionKind,
    threads: usize,
) -> Result<Fluid<T>, vesicle_lbm::FluidError> {
    let cfg = FluidConfig {
        nx,
        ny,
        boundary: Boundary::PeriodicBox,
        collision,
        tau_out: 0.8,
        tau_in: 0.8,
        lat_body_force: [0.0, 0.0],
        threads,
    };
    let mut fluid = Fluid::<T>::new(cfg)?;
    fluid.init_with(|x, y| vesicle_lbm::NodeInit {
        rho: 1.0,
        u: [0.01 * ((y as f64) * 0.1).sin(), 0.01 * ((x as f64) * 0.1).cos()],
        grad: [[0.0; 2]; 2],
    });
    Ok(fluid)
}

fn measure_typed<T: Real>(case: &KernelCase) -> anyhow::Result<KernelResult> {
    let mut fluid = periodic_box::<T>(case.nx, case.ny, case.collision, case.threads)?;
    if let Some(p) = case.path {
        fluid.set_kernel_path(p)?;
    }
    let cells = (case.nx * case.ny) as f64;
    // Warm-up: at least 5 steps and ~0.2 s, to fault in pages and settle frequency.
    let batch = ((2e7 / cells) as u64).max(1);
    let warm = Instant::now();
    while warm.elapsed().as_secs_f64() < 0.2 {
        for _ in 0..batch.min(5) {
            fluid.step();
        }
    }
    let start = Instant::now();
    let mut steps = 0u64;
    while start.elapsed().as_secs_f64() < case.min_seconds {
        for _ in 0..batch {
            fluid.step();
        }
        steps += batch;
    }
    let wall = start.elapsed().as_secs_f64();
    anyhow::ensure!(fluid.all_finite(), "benchmark state went non-finite");
    Ok(KernelResult {
        nx: case.nx,
        ny: case.ny,
        collision: case.collision.name().to_string(),
        precision: T::NAME.to_string(),
        threads: case.threads,
        steps,
        wall_seconds: wall,
        mlups: cells * steps as f64 / wall / 1e6,
        simd: fluid.kernel_path().name().to_string(),
        sweep: if fluid.in_place() { "one_buffer" } else { "two_buffers" }.to_string(),
    })
}
