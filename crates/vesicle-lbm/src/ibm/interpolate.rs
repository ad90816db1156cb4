//! Interpolating the half-force lattice velocity to the membrane nodes:
//! U_k = Σ_x u(x) W(x − X_k) (numerics.md §2.2). The velocity comes from a function of the
//! lattice node, so the caller decides how it is computed (the coupled step gathers the
//! post-stream velocity on demand, `Fluid::velocity_memo`).
use super::{stencil, DeltaKernel, Stencil};
use crate::boundary::Boundary;
use crate::field::Grid;
use crate::fluid::Fluid;
use crate::membrane::Membrane;
use crate::precision::Real;

/// Sets `m.vel` from the lattice velocity `u(x, y)`.
pub fn interpolate(
    m: &mut Membrane,
    kernel: DeltaKernel,
    grid: &Grid,
    boundary: &Boundary,
    mut u_at: impl FnMut(usize, usize) -> (f64, f64),
) {
    for (p, v) in m.pos.iter().zip(m.vel.iter_mut()) {
        let (sx, sy) = stencil(kernel, grid, boundary, *p);
        *v = interpolate_node(&sx, &sy, &mut u_at);
    }
}

/// [`interpolate`] from `fluid.velocity_memo` with the stencils
/// [`super::spread::spread_keep`] kept for these very positions (the same numbers, without
/// computing the stencils again). Full 4 × 4 stencils take `Fluid::interpolate_block`, the
/// same sums in the same order with the index checks hoisted.
pub(crate) fn interpolate_kept<T: Real>(m: &mut Membrane, kept: &[(Stencil, Stencil)], fluid: &mut Fluid<T>) {
    for (v, k) in m.vel.iter_mut().zip(kept) {
        let (sx, sy) = (&k.0, &k.1);
        *v = if sx.n == 4 && sy.n == 4 {
            fluid.interpolate_block(&sx.idx, &sx.w, &sy.idx, &sy.w)
        } else {
            interpolate_node(sx, sy, &mut |x, y| fluid.velocity_memo(x, y))
        };
    }
}

#[inline]
fn interpolate_node(sx: &Stencil, sy: &Stencil, u_at: &mut impl FnMut(usize, usize) -> (f64, f64)) -> [f64; 2] {
    let mut u = [0.0; 2];
    for b in 0..sy.n {
        for a in 0..sx.n {
            let w = sx.w[a] * sy.w[b];
            let (ux, uy) = u_at(sx.idx[a], sy.idx[b]);
            u[0] += w * ux;
            u[1] += w * uy;
        }
    }
    u
}
