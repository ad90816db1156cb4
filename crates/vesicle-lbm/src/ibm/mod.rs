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
    stencil_from_weights(grid, boundary, kernel.weights(pos[0]), kernel.weights(pos[1]), out);
}

/// The stencils of the nodes at `pos` into `out` (one per node), the same as [`stencil_into`]
/// node by node. For the Peskin 4-point kernel on a CPU with AVX2 the weights of eight nodes
/// are computed at once (`DeltaKernel::peskin4_batch`, packed floor and sqrt): node by node,
/// the sqrt latency and the floor were 60 % of the spreading (perf, eleventh session).
pub(crate) fn stencils_into(
    kernel: DeltaKernel,
    grid: &Grid,
    boundary: &Boundary,
    pos: &[[f64; 2]],
    out: &mut [(Stencil, Stencil)],
) {
    assert_eq!(pos.len(), out.len());
    #[cfg(target_arch = "x86_64")]
    if kernel == DeltaKernel::Peskin4 && std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was just detected.
        return unsafe { stencils_peskin4_avx2(grid, boundary, pos, out) };
    }
    for (p, o) in pos.iter().zip(out.iter_mut()) {
        stencil_into(kernel, grid, boundary, *p, o);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn stencils_peskin4_avx2(grid: &Grid, boundary: &Boundary, pos: &[[f64; 2]], out: &mut [(Stencil, Stencil)]) {
    let mut chunks = pos.chunks_exact(8).zip(out.chunks_exact_mut(8));
    for (p, o) in &mut chunks {
        let (mut x, mut y) = ([0.0; 8], [0.0; 8]);
        for k in 0..8 {
            (x[k], y[k]) = (p[k][0], p[k][1]);
        }
        let (mut fx, mut fy) = ([0i64; 8], [0i64; 8]);
        let (mut wx, mut wy) = ([[0.0; 8]; 4], [[0.0; 8]; 4]);
        DeltaKernel::peskin4_batch(&x, &mut fx, &mut wx);
        DeltaKernel::peskin4_batch(&y, &mut fy, &mut wy);
        for k in 0..8 {
            let col = |w: &[[f64; 8]; 4]| [w[0][k], w[1][k], w[2][k], w[3][k]];
            stencil_from_weights(grid, boundary, (fx[k], col(&wx), 4), (fy[k], col(&wy), 4), &mut o[k]);
        }
    }
    let n = pos.len() - pos.len() % 8;
    for (p, o) in pos[n..].iter().zip(out[n..].iter_mut()) {
        stencil_into(DeltaKernel::Peskin4, grid, boundary, *p, o);
    }
}

/// [`stencil_into`] from the 1D weights along x and y, as `DeltaKernel::weights` gives them.
#[inline(always)]
fn stencil_from_weights(
    grid: &Grid,
    boundary: &Boundary,
    (x0, wx, n): (i64, [f64; 4], usize),
    (y0, wy, ny): (i64, [f64; 4], usize),
    out: &mut (Stencil, Stencil),
) {
    let sx = &mut out.0;
    sx.n = n;
    // One wrap for the first column, not one per column, and a compare rather than the
    // integer division of `wrap_x` (a `rem_euclid`) when x0 is at most a period off: the same
    // indices.
    let span = grid.nx as i64;
    let first = if (-span..2 * span).contains(&x0) { grid.wrap_x_near(x0) } else { grid.wrap_x(x0) };
    for m in 0..n {
        let i = first + m;
        sx.idx[m] = if i < grid.nx { i } else { i % grid.nx };
        sx.w[m] = wx[m];
    }
    let n = ny;
    let sy = &mut out.1;
    sy.n = 0;
    match boundary {
        Boundary::PeriodicBox => {
            // As for x: one wrap, then a compare per row (the same indices).
            let first = y0.rem_euclid(grid.ny as i64) as usize;
            for m in 0..n {
                let j = first + m;
                sy.idx[m] = if j < grid.ny { j } else { j % grid.ny };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `stencils_into` (eight nodes at a time on AVX2 for the Peskin 4-point kernel) gives the
    /// stencils of `stencil_into` node by node to the bit: positions across the seam, next to
    /// and beyond the walls, on lattice nodes, at −0.0, and a count that leaves a remainder.
    #[test]
    fn batched_stencils_equal_the_node_by_node_ones_to_the_bit() {
        let grid = Grid { nx: 13, ny: 11 };
        // (The last two: coordinates beyond 1e15, where the batch converts ⌊x⌋ with `as`.)
        let mut pos = vec![
            [0.0, 5.0],
            [-0.0, -0.0],
            [12.999_999_999, 0.25],
            [13.0, 10.5],
            [-1.0, 11.2],
            [3.0e15 + 0.5, 4.0],
            [-2.5e15, 3.5],
        ];
        for k in 0..54 {
            let t = k as f64 * 0.731;
            pos.push([6.5 + 8.3 * t.cos(), 5.0 + 6.4 * t.sin()]);
            pos.push([k as f64 * 0.5 - 3.0, (k % 12) as f64 - 0.5]);
        }
        assert_eq!(pos.len() % 8, 3);
        for boundary in [Boundary::PeriodicBox, Boundary::Channel { lat_u_wall: 0.01 }] {
            for kernel in [DeltaKernel::Peskin4, DeltaKernel::Peskin3, DeltaKernel::Cosine4, DeltaKernel::Linear2] {
                let mut batch = vec![(Stencil::EMPTY, Stencil::EMPTY); pos.len()];
                stencils_into(kernel, &grid, &boundary, &pos, &mut batch);
                for (p, (bx, by)) in pos.iter().zip(&batch) {
                    let (sx, sy) = stencil(kernel, &grid, &boundary, *p);
                    for (b, s) in [(bx, &sx), (by, &sy)] {
                        assert_eq!((b.n, b.idx), (s.n, s.idx), "{kernel:?} at {p:?}");
                        let bits = |w: &[f64; 4]| w.map(f64::to_bits);
                        assert_eq!(bits(&b.w), bits(&s.w), "{kernel:?} weights at {p:?}");
                    }
                }
            }
        }
    }
}
