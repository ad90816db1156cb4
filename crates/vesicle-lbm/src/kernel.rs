//! The fused pull-stream + collide sweep of one row (the hot loop).
//!
//! The buffer `src` holds the post-collision populations f*(t) of every node. For each node of
//! row y the kernel gathers the pre-collision populations f(t+1) along the links of
//! `crate::boundary` (streaming, periodic x, halfway bounce-back with Ladd's term), collides
//! them (BGK or TRT, Guo forcing, τ from the inside/outside flag) and writes f*(t+1) into the
//! row's chunk of the other buffer. Rows are independent, so they can be split across threads
//! without changing a single bit of the result.
//!
//! Fast paths (DESIGN.md §6) are compile-time variants: `FORCED = false` skips the Guo terms
//! for rows without force, `CONTRAST = false` skips the flag read when τ is uniform. The
//! interior columns 1 … nx−2 run over pre-cut slices of equal length, so the loop body has no
//! bounds checks and no modulo; the two edge columns take the wrapped path.
use crate::boundary::Link;
use crate::collision::{Collide, Rates};
use crate::field::Grid;
use crate::lattice::d2q9::{CX, Q};
use crate::precision::Real;

/// The vector code path of this build's kernel (reported in provenance): the portable loop the
/// compiler auto-vectorises for the build target.
pub const SIMD_PATH: &str = "portable";

/// Everything one row update reads.
pub(crate) struct RowInputs<'a, T> {
    pub grid: Grid,
    /// Post-collision populations of the previous step (whole buffer).
    pub src: &'a [T],
    /// Sources of the 9 directions of this row.
    pub links: &'a [Link; Q],
    /// Inside flags of this row (read when `CONTRAST`).
    pub inside: &'a [u8],
    /// Force field of this row (read when `FORCED`).
    pub fx: &'a [T],
    pub fy: &'a [T],
    /// Uniform body force added to the field (read when `FORCED`).
    pub body: (T, T),
    pub rates_out: &'a Rates<T>,
    pub rates_in: &'a Rates<T>,
}

/// Updates one row into `out` (its 9·nx chunk). Returns the x-momentum given to a wall by this
/// row's wall links (0 elsewhere).
#[inline(always)]
pub(crate) fn update_row<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    let nx = inp.grid.nx;
    let links = inp.links;
    let runs: [&[T]; Q] = std::array::from_fn(|q| &inp.src[inp.grid.run(links[q].src_q, links[q].src_y)]);
    let add: [T; Q] = std::array::from_fn(|q| T::from_f64(links[q].add));
    let mut chunks = out.chunks_exact_mut(nx);
    let mut outs: [&mut [T]; Q] = std::array::from_fn(|_| chunks.next().expect("row chunk has 9 runs"));

    let node = |h: &mut [T; Q], inside: u8, fx: T, fy: T| {
        let r = if CONTRAST && inside != 0 { inp.rates_in } else { inp.rates_out };
        if FORCED {
            C::collide::<T, true>(h, fx + inp.body.0, fy + inp.body.1, r);
        } else {
            C::collide::<T, false>(h, T::ZERO, T::ZERO, r);
        }
    };

    // Interior columns: slices cut so that element k is column x = k + 1.
    if nx >= 3 {
        let m = nx - 2;
        let sub: [&[T]; Q] = std::array::from_fn(|q| &runs[q][(1 - links[q].dx) as usize..][..m]);
        let mut osub = outs.iter_mut().map(|o| &mut o[1..1 + m]);
        let osub: [&mut [T]; Q] = std::array::from_fn(|_| osub.next().expect("9 runs"));
        let flags = &inp.inside[1..1 + m];
        let (fxs, fys) = (&inp.fx[1..1 + m], &inp.fy[1..1 + m]);
        for k in 0..m {
            let mut h: [T; Q] = std::array::from_fn(|q| sub[q][k] + add[q]);
            let (fx, fy) = if FORCED { (fxs[k], fys[k]) } else { (T::ZERO, T::ZERO) };
            let flag = if CONTRAST { flags[k] } else { 0 };
            node(&mut h, flag, fx, fy);
            for q in 0..Q {
                osub[q][k] = h[q];
            }
        }
    }
    // Edge columns (periodic wrap).
    let edges: &[usize] = if nx == 1 { &[0] } else { &[0, nx - 1] };
    for &x in edges {
        let mut h: [T; Q] = std::array::from_fn(|q| {
            let xs = inp.grid.wrap_x(x as i64 - links[q].dx as i64);
            runs[q][xs] + add[q]
        });
        let (fx, fy) = if FORCED { (inp.fx[x], inp.fy[x]) } else { (T::ZERO, T::ZERO) };
        let flag = if CONTRAST { inp.inside[x] } else { 0 };
        node(&mut h, flag, fx, fy);
        for q in 0..Q {
            outs[q][x] = h[q];
        }
    }
    wall_momentum(&runs, links, nx)
}

/// Momentum exchange with the walls (numerics.md §4a): for every reflected link, the wall takes
/// c_o (f_o* + f_q(t+1)) with o the outgoing direction and q = opp(o) the incoming one. In
/// shifted populations the w parts cancel over the three links, so
/// ΔP_x = Σ_x Σ_links c_ox (2 h_o* + add). Summed in f64, x ascending (deterministic).
fn wall_momentum<T: Real>(runs: &[&[T]; Q], links: &[Link; Q], nx: usize) -> f64 {
    let mut p = 0.0;
    for q in 0..Q {
        let l = &links[q];
        if !l.wall || CX[l.src_q] == 0 {
            continue;
        }
        let c = CX[l.src_q] as f64;
        // The term actually applied, rounded to the storage precision.
        let add = T::from_f64(l.add).to_f64();
        let mut s = 0.0;
        for v in &runs[q][..nx] {
            s += 2.0 * v.to_f64() + add;
        }
        p += c * s;
    }
    p
}
