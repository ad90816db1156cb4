//! Interpolating the half-force lattice velocity to the membrane nodes:
//! U_k = Σ_x u(x) W(x − X_k) (numerics.md §2.2). It reads the velocity the fluid step stored in
//! the rows that carried a force — exactly the rows the same stencils spread into.
use super::{stencil, DeltaKernel};
use crate::boundary::Boundary;
use crate::field::Grid;
use crate::membrane::Membrane;
use crate::precision::Real;

/// Sets `m.vel` from the velocity fields `ux`, `uy` (indexed by `Grid::cell`).
pub fn interpolate<T: Real>(m: &mut Membrane, kernel: DeltaKernel, grid: &Grid, boundary: &Boundary, ux: &[T], uy: &[T]) {
    for (p, v) in m.pos.iter().zip(m.vel.iter_mut()) {
        let (sx, sy) = stencil(kernel, grid, boundary, *p);
        let mut u = [0.0; 2];
        for b in 0..sy.n {
            for a in 0..sx.n {
                let w = sx.w[a] * sy.w[b];
                let c = grid.cell(sx.idx[a], sy.idx[b]);
                u[0] += w * ux[c].to_f64();
                u[1] += w * uy[c].to_f64();
            }
        }
        *v = u;
    }
}
