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
/// computing the stencils again). Full 4 × 4 stencils take `Fluid::interpolate_pair` two
/// nodes at a time (AVX2 where present), or `Fluid::interpolate_block`: the same sums in the
/// same order with the index checks hoisted.
pub(crate) fn interpolate_kept<T: Real>(m: &mut Membrane, kept: &[(Stencil, Stencil)], fluid: &mut Fluid<T>) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was just detected.
        return unsafe { interpolate_kept_avx2(&mut m.vel, kept, fluid) };
    }
    interpolate_kept_with(&mut m.vel, kept, fluid)
}

#[inline(always)]
fn interpolate_kept_with<T: Real>(vel: &mut [[f64; 2]], kept: &[(Stencil, Stencil)], fluid: &mut Fluid<T>) {
    let full = |k: &(Stencil, Stencil)| k.0.n == 4 && k.1.n == 4;
    let n = vel.len().min(kept.len());
    let mut i = 0;
    while i < n {
        if i + 1 < n && full(&kept[i]) && full(&kept[i + 1]) {
            let (k0, k1) = (&kept[i], &kept[i + 1]);
            let pair = fluid
                .interpolate_pair((&k0.0.idx, &k0.0.w, &k0.1.idx, &k0.1.w), (&k1.0.idx, &k1.0.w, &k1.1.idx, &k1.1.w));
            if let Some([u0, u1]) = pair {
                (vel[i], vel[i + 1]) = (u0, u1);
                i += 2;
                continue;
            }
        }
        let (sx, sy) = (&kept[i].0, &kept[i].1);
        vel[i] = if full(&kept[i]) {
            fluid.interpolate_block(&sx.idx, &sx.w, &sy.idx, &sy.w)
        } else {
            interpolate_node(sx, sy, &mut |x, y| fluid.velocity_memo(x, y))
        };
        i += 1;
    }
}

/// [`interpolate_kept_with`] with AVX2: the pair's four sums in one vector (no fused
/// operations, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn interpolate_kept_avx2<T: Real>(vel: &mut [[f64; 2]], kept: &[(Stencil, Stencil)], fluid: &mut Fluid<T>) {
    interpolate_kept_with(vel, kept, fluid)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::FluidConfig;
    use crate::ibm::spread::spread_keep;

    /// `interpolate_kept`, which takes full stencils two nodes at a time, gives each node the
    /// bits of the reference `interpolate` (a node at a time, stencils computed afresh):
    /// with the velocities prefilled; with none prefilled, where every pair misses and its
    /// nodes are computed one by one on demand; and with one node's stencil alone left
    /// unfilled, so that the pair it belongs to misses while the others do not. Nodes near
    /// the wall have clipped stencils (not full), so pairs, single full nodes and clipped
    /// ones follow each other; the membrane has an odd number of nodes, so the last one is
    /// alone.
    #[test]
    fn kept_stencils_interpolate_to_the_reference_bits_in_pairs_and_alone() {
        let cfg = FluidConfig::test_channel(40, 24, 0.02, 1);
        let grid = Grid { nx: cfg.nx, ny: cfg.ny };
        let boundary = cfg.boundary;
        let kernel = DeltaKernel::Peskin4;
        // 21 nodes on a circle whose lowest nodes come within a cell of the bottom wall.
        let nodes: Vec<[f64; 2]> = (0..21)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 21.0;
                [20.3 + 7.0 * a.cos(), 7.6 + 7.2 * a.sin()]
            })
            .collect();
        let mut m = Membrane::from_nodes(nodes);
        for (k, f) in m.force.iter_mut().enumerate() {
            *f = [1e-4 * (k as f64).sin(), -1e-4 * (k as f64).cos()];
        }
        let kept_for = |fluid: &mut Fluid<f64>, m: &Membrane| {
            let mut kept = vec![(Stencil::EMPTY, Stencil::EMPTY); m.len()];
            let field = fluid.force_mut();
            field.clear();
            spread_keep(m, kernel, &grid, &boundary, field, &mut kept);
            kept
        };
        let full = |k: &(Stencil, Stencil)| k.0.n == 4 && k.1.n == 4;
        for case in ["prefilled", "none prefilled", "one node unfilled"] {
            let mut fluid = Fluid::<f64>::new(cfg).unwrap();
            fluid.init_shear();
            let kept = kept_for(&mut fluid, &m);
            assert!(kept.iter().any(|k| !full(k)) && kept.iter().filter(|k| full(k)).count() > 4);
            fluid.step();
            match case {
                "prefilled" => fluid.prefill_forced(),
                "none prefilled" => {}
                _ => {
                    // Every node's stencil cells computed except node 5's (not shared with
                    // another node's stencil).
                    let cells = |k: &(Stencil, Stencil)| -> Vec<(usize, usize)> {
                        k.1.idx[..k.1.n].iter().flat_map(|&y| k.0.idx[..k.0.n].iter().map(move |&x| (x, y))).collect()
                    };
                    let mine = cells(&kept[5]);
                    for (i, k) in kept.iter().enumerate() {
                        for c in cells(k) {
                            if i != 5 && !mine.contains(&c) {
                                fluid.velocity_memo(c.0, c.1);
                            }
                        }
                    }
                    // Nodes 0 … 5 full: pairs (0, 1), (2, 3), (4, 5), so node 5's pair misses.
                    assert!(kept[..6].iter().all(full), "node 5 pairs with node 4");
                }
            }
            let mut fast = m.clone();
            interpolate_kept(&mut fast, &kept, &mut fluid);
            let mut slow = m.clone();
            interpolate(&mut slow, kernel, &grid, &boundary, |x, y| fluid.velocity_memo(x, y));
            for (k, (a, b)) in fast.vel.iter().zip(&slow.vel).enumerate() {
                assert!(a[0] != 0.0 || a[1] != 0.0, "{case}: node {k} has no velocity");
                assert_eq!([a[0].to_bits(), a[1].to_bits()], [b[0].to_bits(), b[1].to_bits()], "{case}: node {k}");
            }
        }
    }
}
