//! `rheosweep bench coupled`: the coupled step (walls, forcing, flags, IBM) against the bare
//! fluid kernel, interleaved in one process.
//!
//! Two separate commands (`bench run`, `bench kernel`) minutes apart measured ratios from 0.73
//! to 0.90 on this shared VM, whose speed drifts by ±20 % between runs. Here the simulation
//! runs as usual, and after every sample (a block of a few hundred steps) the observer steps a
//! fluid-only periodic box of the same size for as many steps. Each block pair gives one ratio
//! under nearly the same host conditions; the median over the rounds is the figure reported.
use serde::Serialize;
use std::ops::ControlFlow;
use std::time::Instant;
use vesicle_lbm::params::Precision;
use vesicle_lbm::precision::Real;
use vesicle_lbm::{CollisionKind, CoreError, Fluid, Observer, Params, Progress, Simulation};

/// What the interleaved run measured.
#[derive(Debug, Clone, Serialize)]
pub struct CoupledReport {
    /// Lattice columns and rows (both runs).
    pub lx: usize,
    pub ly: usize,
    /// `f64` or `f32`.
    pub precision: String,
    /// Kernel path of both.
    pub simd: String,
    /// Block pairs timed (the first, with the set-up, is dropped).
    pub rounds: usize,
    /// Steps per block.
    pub block_steps: u64,
    /// Median MLUPS of the coupled blocks and of the kernel blocks.
    pub coupled_mlups: f64,
    pub kernel_mlups: f64,
    /// Median, lowest and highest of coupled/kernel over the block pairs.
    pub ratio: f64,
    pub ratio_min: f64,
    pub ratio_max: f64,
    /// The fastest coupled block's MLUPS over the fastest kernel block's: each side at its
    /// least disturbed, a second estimator next to the median of the pairs. On this shared
    /// host it scattered between runs about as much as the median (0.806–0.843 in four runs,
    /// eleventh session).
    pub ratio_best: f64,
}

/// Steps a fluid-only periodic box (the reference the ratio is taken against).
trait KernelBox {
    fn steps(&mut self, n: u64);
    fn path(&self) -> &'static str;
}

impl<T: Real> KernelBox for Fluid<T> {
    fn steps(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }
    fn path(&self) -> &'static str {
        self.kernel_path().name()
    }
}

fn kernel_box<T: Real>(lx: usize, ly: usize, collision: CollisionKind) -> Result<Box<dyn KernelBox>, CoreError> {
    // The same fluid as `bench kernel`.
    Ok(Box::new(crate::bench::kernel::periodic_box::<T>(lx, ly, collision, 1)?))
}

struct Interleave {
    kernel: Box<dyn KernelBox>,
    cells: f64,
    rounds: usize,
    mark: Instant,
    last_step: u64,
    seen: usize,
    block_steps: u64,
    coupled: Vec<f64>,
    bare: Vec<f64>,
}

impl Observer for Interleave {
    fn on_sample(&mut self, p: &Progress) -> ControlFlow<()> {
        let coupled_dt = self.mark.elapsed().as_secs_f64();
        let n = p.step - self.last_step;
        let t = Instant::now();
        self.kernel.steps(n);
        let kernel_dt = t.elapsed().as_secs_f64();
        // The first block holds the set-up and the first flags and stencils: dropped.
        if self.seen > 0 && n > 0 {
            self.coupled.push(n as f64 * self.cells / coupled_dt / 1e6);
            self.bare.push(n as f64 * self.cells / kernel_dt / 1e6);
            self.block_steps = n;
        }
        self.seen += 1;
        self.last_step = p.step;
        self.mark = Instant::now();
        if self.coupled.len() >= self.rounds {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `params` for `rounds` sample blocks, each followed by as many kernel steps.
pub fn measure(params: Params, rounds: usize) -> anyhow::Result<CoupledReport> {
    anyhow::ensure!(rounds >= 1, "--rounds must be at least 1");
    let mut sim = Simulation::new(params.clone())?;
    let d = sim.derived().clone();
    let kernel = match params.precision {
        Precision::F64 => kernel_box::<f64>(d.lx, d.ly, params.collision_kind())?,
        Precision::F32 => kernel_box::<f32>(d.lx, d.ly, params.collision_kind())?,
    };
    let mut obs = Interleave {
        kernel,
        cells: (d.lx * d.ly) as f64,
        rounds,
        mark: Instant::now(),
        last_step: 0,
        seen: 0,
        block_steps: 0,
        coupled: Vec::with_capacity(rounds),
        bare: Vec::with_capacity(rounds),
    };
    let simd = match sim.run(&mut obs) {
        Ok(out) => out.result.provenance.simd,
        Err(CoreError::Cancelled { .. }) => obs.kernel.path().to_string(),
        Err(e) => return Err(e.into()),
    };
    anyhow::ensure!(
        !obs.coupled.is_empty(),
        "the run ended before a second sample: raise strain_end or lower --rounds"
    );
    let best = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let ratio_best = best(&obs.coupled) / best(&obs.bare);
    let mut ratios: Vec<f64> = obs.coupled.iter().zip(&obs.bare).map(|(c, k)| c / k).collect();
    let ratio = median(&mut ratios);
    Ok(CoupledReport {
        lx: d.lx,
        ly: d.ly,
        precision: params.precision.name().to_string(),
        simd,
        rounds: ratios.len(),
        block_steps: obs.block_steps,
        coupled_mlups: median(&mut obs.coupled),
        kernel_mlups: median(&mut obs.bare),
        ratio,
        ratio_min: ratios[0],
        ratio_max: ratios[ratios.len() - 1],
        ratio_best,
    })
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
