//! Spreading node forces to the lattice: F(x) = Σ_k F_k W(x − X_k) (numerics.md §2.2). With
//! Δx = 1 this is the force per cell, which Guo's scheme takes as the force density.
use super::{stencil, stencils_into, DeltaKernel, Stencil};
use crate::boundary::Boundary;
use crate::field::Grid;
use crate::forcing::ForceField;
use crate::membrane::Membrane;
use crate::precision::Real;

/// Adds the forces of `m` to `field` (which the caller cleared).
pub fn spread<T: Real>(m: &Membrane, kernel: DeltaKernel, grid: &Grid, boundary: &Boundary, field: &mut ForceField<T>) {
    for (p, f) in m.pos.iter().zip(&m.force) {
        let (sx, sy) = stencil(kernel, grid, boundary, *p);
        spread_node(&sx, &sy, f, field);
    }
}

/// [`spread`], keeping each node's stencil in `kept` (one per node) for
/// [`super::interpolate::interpolate_kept`]: the nodes do not move between spreading and
/// interpolating, so the coupled step need not compute the stencils twice.
pub(crate) fn spread_keep<T: Real>(
    m: &Membrane,
    kernel: DeltaKernel,
    grid: &Grid,
    boundary: &Boundary,
    field: &mut ForceField<T>,
    kept: &mut [(Stencil, Stencil)],
) {
    // All stencils first (eight nodes at a time where the CPU allows, `stencils_into`), then
    // the forces: 1.2 % faster coupled step than node by node (in one process, eleventh
    // session; docs/performance.md).
    stencils_into(kernel, grid, boundary, &m.pos, kept);
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was just detected.
        return unsafe { add_kept_avx2(&m.force, kept, field) };
    }
    add_kept(&m.force, kept, field)
}

/// The node forces `force` added to `field` through their stencils `kept`.
#[inline(always)]
fn add_kept<T: Real>(force: &[[f64; 2]], kept: &[(Stencil, Stencil)], field: &mut ForceField<T>) {
    for (f, k) in force.iter().zip(kept.iter()) {
        let (sx, sy) = (&k.0, &k.1);
        if sx.n == 4 && sy.n == 4 {
            // The 4-point kernels away from the walls: fixed loops, checks hoisted.
            field.add_block(&sx.idx, &sx.w, &sy.idx, &sy.w, f);
        } else {
            spread_node(sx, sy, f, field);
        }
    }
}

/// [`add_kept`] with AVX2: a stencil row's four cells in one vector of f64 (the same bits,
/// no fused operations).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn add_kept_avx2<T: Real>(force: &[[f64; 2]], kept: &[(Stencil, Stencil)], field: &mut ForceField<T>) {
    add_kept(force, kept, field)
}

#[inline]
fn spread_node<T: Real>(sx: &Stencil, sy: &Stencil, f: &[f64; 2], field: &mut ForceField<T>) {
    for b in 0..sy.n {
        for a in 0..sx.n {
            let w = sx.w[a] * sy.w[b];
            field.add(sx.idx[a], sy.idx[b], w * f[0], w * f[1]);
        }
    }
}
