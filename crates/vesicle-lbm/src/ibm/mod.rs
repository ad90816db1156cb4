//! Immersed-boundary coupling: discrete delta kernels, spreading node forces to the lattice and
//! interpolating the lattice velocity to the nodes (Peskin, Acta Numerica 2002; numerics.md §2).
//!
//! Walls: lattice rows exist only for y = 0 … ny−1 (walls at y = −½ and ny − ½). Kernel weights
//! on rows outside the fluid are dropped and the remaining y weights renormalised to sum to 1
//! (HemoCell's treatment, numerics.md §2.5), so spreading still conserves the total force and
//! a uniform flow is still interpolated exactly. The wall repulsion keeps nodes ≥ 2 lu from the
//! wall planes, so in practice this only matters for a node pushed against a wall.
pub mod interpolate;
pub mod kernel;
pub mod spread;

pub use kernel::DeltaKernel;

use crate::boundary::Boundary;
use crate::field::Grid;

/// Up to 4 lattice indices and weights along one axis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stencil {
    pub idx: [usize; 4],
    pub w: [f64; 4],
    pub n: usize,
}

impl Stencil {
    /// No nodes (a placeholder in kept-stencil buffers).
    pub const EMPTY: Stencil = Stencil { idx: [0; 4], w: [0.0; 4], n: 0 };
}

/// The 2D stencil of a node at `pos`: x periodic, y wrapped (periodic box) or clipped and
/// renormalised (channel).
pub(crate) fn stencil(kernel: DeltaKernel, grid: &Grid, boundary: &Boundary, pos: [f64; 2]) -> (Stencil, Stencil) {
    let mut st = (Stencil::EMPTY, Stencil::EMPTY);
    stencil_into(kernel, grid, boundary, pos, &mut st);
    st
}

/// [`stencil`] written field by field into `out` (the coupled step's kept stencils). Returned
/// by value, the pair was assembled on the stack field by field and then copied out with wider
/// loads, which stalled on store forwarding: 40 % of the function's samples, 4 % of a coupled
/// f32 step (perf, ninth session).
#[inline(always)]
pub(crate) fn stencil_into(
    kernel: DeltaKernel,
    grid: &Grid,
    boundary: &Boundary,
    pos: [f64; 2],
    out: &mut (Stencil, Stencil),
) {
    let (x0, wx, n) = kernel.weights(pos[0]);
    let sx = &mut out.0;
    sx.n = n;
    // One integer division for the first column, not one per column (`wrap_x` is a
    // `rem_euclid`): the same indices.
    let first = grid.wrap_x(x0);
    for m in 0..n {
        let i = first + m;
        sx.idx[m] = if i < grid.nx { i } else { i % grid.nx };
        sx.w[m] = wx[m];
    }
    let (y0, wy, n) = kernel.weights(pos[1]);
    let sy = &mut out.1;
    sy.n = 0;
    match boundary {
        Boundary::PeriodicBox => {
            for m in 0..n {
                sy.idx[m] = (y0 + m as i64).rem_euclid(grid.ny as i64) as usize;
                sy.w[m] = wy[m];
            }
            sy.n = n;
        }
        Boundary::Channel { .. } => {
            let mut total = 0.0;
            for m in 0..n {
                let y = y0 + m as i64;
                if y >= 0 && y < grid.ny as i64 && wy[m] != 0.0 {
                    sy.idx[sy.n] = y as usize;
                    sy.w[sy.n] = wy[m];
                    total += wy[m];
                    sy.n += 1;
                }
            }
            if total > 0.0 && total != 1.0 {
                for w in &mut sy.w[..sy.n] {
                    *w /= total;
                }
            }
        }
    }
}
