//! The fused pull-stream + collide sweep of one row (the hot loop).
//!
//! The buffer `src` holds the post-collision populations f*(t) of every node. For each node of
//! row y the kernel gathers the pre-collision populations f(t+1) along the links of
//! `crate::boundary` (streaming, periodic x, halfway bounce-back with Ladd's term), collides
//! them (BGK or TRT, Guo forcing, τ from the inside/outside flag) and writes f*(t+1) into the
//! row's chunk of the other buffer. Rows are independent, so they can be split across threads
//! without changing a single bit of the result.
//!
//! Two implementations of the same update:
//! - `update_row_reference`: one node at a time, every index wrapped — obviously right;
//! - `update_row`: the interior columns in chunks of `CHUNK`: gather into a stack buffer, then
//!   collide from it straight into the destination runs. The compute loop reads only a local
//!   array, so the compiler can prove its stores do not alias its loads and vectorises across x;
//!   with 18 heap slices in the loop it could not (44 MLUPS scalar before, docs/performance.md).
//!   The two edge columns take the wrapped path.
//!
//! Both are equal to the last bit (no fused multiply-add is generated without fast-math), which
//! `tests/kernel_equivalence.rs` checks cell by cell. `dispatch` picks AVX-512, AVX2 or the
//! baseline instruction set at run time for the same source.
//!
//! Fast paths (DESIGN.md §6) are compile-time variants: `FORCED = false` skips the Guo terms
//! for rows without force, `CONTRAST = false` skips the flag read when τ is uniform.
use crate::boundary::Link;
use crate::collision::{Collide, Rates};
use crate::field::Grid;
use crate::lattice::d2q9::{CX, Q};
use crate::precision::Real;

/// Nodes per chunk of the fast path (9 × 32 × 8 B = 2.3 kB per staging buffer: stays in L1;
/// 16, 32 and 64 measured within noise of each other).
const CHUNK: usize = 32;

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

/// Collides one node's gathered populations in place.
#[inline(always)]
fn node<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    h: &mut [T; Q],
    inside: u8,
    fx: T,
    fy: T,
) {
    // Select the rates by value (a blend in vector code), not by reference.
    let r = if CONTRAST && inside != 0 { *inp.rates_in } else { *inp.rates_out };
    if FORCED {
        C::collide::<T, true>(h, fx + inp.body.0, fy + inp.body.1, &r);
    } else {
        C::collide::<T, false>(h, T::ZERO, T::ZERO, &r);
    }
}

fn runs<'a, T: Real>(inp: &RowInputs<'a, T>) -> [&'a [T]; Q] {
    std::array::from_fn(|q| &inp.src[inp.grid.run(inp.links[q].src_q, inp.links[q].src_y)])
}

/// Updates column `x` of the row with wrapped indices (edges, and the reference path).
#[inline(always)]
fn update_column<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    runs: &[&[T]; Q],
    add: &[T; Q],
    x: usize,
    out: &mut [T],
) {
    let nx = inp.grid.nx;
    let wall = inp.links.iter().any(|l| l.add != 0.0);
    let mut h: [T; Q] = std::array::from_fn(|q| {
        let xs = inp.grid.wrap_x_near(x as i64 - inp.links[q].dx as i64);
        if wall {
            runs[q][xs] + add[q]
        } else {
            runs[q][xs]
        }
    });
    let (fx, fy) = if FORCED { (inp.fx[x], inp.fy[x]) } else { (T::ZERO, T::ZERO) };
    let flag = if CONTRAST { inp.inside[x] } else { 0 };
    node::<T, C, FORCED, CONTRAST>(inp, &mut h, flag, fx, fy);
    for q in 0..Q {
        out[q * nx + x] = h[q];
    }
}

/// The reference update of one row: node by node, every index wrapped.
pub(crate) fn update_row_reference<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    let runs = runs(inp);
    let add: [T; Q] = std::array::from_fn(|q| T::from_f64(inp.links[q].add));
    for x in 0..inp.grid.nx {
        update_column::<T, C, FORCED, CONTRAST>(inp, &runs, &add, x, out);
    }
    wall_momentum(&runs, inp.links, inp.grid.nx)
}

/// The fast update of one row (see the module doc). Returns the x-momentum given to a wall by
/// this row's wall links (0 elsewhere).
#[inline(always)]
pub(crate) fn update_row<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    let nx = inp.grid.nx;
    let links = inp.links;
    let runs = runs(inp);
    let add: [T; Q] = std::array::from_fn(|q| T::from_f64(links[q].add));
    // Rows next to a moving wall add Ladd's term; elsewhere the populations are copied as they
    // are (the reference path follows the same rule, so the bits agree).
    let wall = links.iter().any(|l| l.add != 0.0);
    // Separate input and output chunks, and a fixed trip count (the tail chunk is padded with
    // the previous values, which are finite states): the compute loop is then a clean
    // vectorisable map from `inb` to `outb`.
    let mut inb = [[T::ZERO; CHUNK]; Q];
    let mut outb = [[T::ZERO; CHUNK]; Q];
    let mut flags = [0u8; CHUNK];
    let mut fxb = [T::ZERO; CHUNK];
    let mut fyb = [T::ZERO; CHUNK];
    let mut start = 1;
    while start + 1 < nx {
        let n = CHUNK.min(nx - 1 - start);
        // Gather: column x of direction q comes from column x − dx of its source run, plus the
        // link's constant (0 off the walls; the reference path adds it too, so the bits agree).
        // Full chunks use fixed-size copies, which the compiler inlines as vector moves instead
        // of calling memmove (half the run time when it did, docs/performance.md).
        for q in 0..Q {
            let from = (start as i64 - links[q].dx as i64) as usize;
            if n == CHUNK && !wall {
                let src: &[T; CHUNK] = runs[q][from..from + CHUNK].try_into().expect("chunk");
                inb[q] = *src;
            } else if n == CHUNK {
                let src: &[T; CHUNK] = runs[q][from..from + CHUNK].try_into().expect("chunk");
                for k in 0..CHUNK {
                    inb[q][k] = src[k] + add[q];
                }
            } else {
                for (d, v) in inb[q][..n].iter_mut().zip(&runs[q][from..from + n]) {
                    *d = if wall { *v + add[q] } else { *v };
                }
            }
        }
        if CONTRAST {
            flags[..n].copy_from_slice(&inp.inside[start..start + n]);
        }
        if FORCED {
            fxb[..n].copy_from_slice(&inp.fx[start..start + n]);
            fyb[..n].copy_from_slice(&inp.fy[start..start + n]);
        }
        if n == CHUNK {
            // Full chunk: collide straight into the destination runs. The loop reads only the
            // local `inb`, so its stores cannot alias its loads and it vectorises.
            let mut runs_out = out.chunks_exact_mut(nx);
            let mut dst: [&mut [T; CHUNK]; Q] = std::array::from_fn(|_| {
                let run = runs_out.next().expect("9 runs");
                (&mut run[start..start + CHUNK]).try_into().expect("chunk")
            });
            collide_chunk::<T, C, FORCED, CONTRAST>(inp, &inb, &mut dst, &flags, &fxb, &fyb);
        } else {
            {
                let mut dst: [&mut [T; CHUNK]; Q] = {
                    let mut it = outb.iter_mut();
                    std::array::from_fn(|_| it.next().expect("9 buffers"))
                };
                collide_chunk::<T, C, FORCED, CONTRAST>(inp, &inb, &mut dst, &flags, &fxb, &fyb);
            }
            for q in 0..Q {
                let at = q * nx + start;
                out[at..at + n].copy_from_slice(&outb[q][..n]);
            }
        }
        start += n;
    }
    let edges: &[usize] = if nx == 1 { &[0] } else { &[0, nx - 1] };
    for &x in edges {
        update_column::<T, C, FORCED, CONTRAST>(inp, &runs, &add, x, out);
    }
    wall_momentum(&runs, links, nx)
}

/// Collides a full chunk from `inb` into `outb` (local arrays only).
#[inline(always)]
fn collide_chunk<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    inb: &[[T; CHUNK]; Q],
    outb: &mut [&mut [T; CHUNK]; Q],
    flags: &[u8; CHUNK],
    fxb: &[T; CHUNK],
    fyb: &[T; CHUNK],
) {
    for k in 0..CHUNK {
        let mut h: [T; Q] =
            [inb[0][k], inb[1][k], inb[2][k], inb[3][k], inb[4][k], inb[5][k], inb[6][k], inb[7][k], inb[8][k]];
        node::<T, C, FORCED, CONTRAST>(inp, &mut h, flags[k], fxb[k], fyb[k]);
        for q in 0..Q {
            outb[q][k] = h[q];
        }
    }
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

/// Which implementation and instruction set run the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// `update_row_reference`: node by node, no chunking.
    Reference,
    /// `update_row` compiled for the build's baseline instruction set.
    Portable,
    /// `update_row` compiled with AVX2.
    Avx2,
    /// `update_row` compiled with AVX-512F.
    Avx512,
}

impl KernelPath {
    /// The fastest path this CPU supports.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return KernelPath::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return KernelPath::Avx2;
            }
        }
        KernelPath::Portable
    }

    /// Name for provenance.
    pub fn name(&self) -> &'static str {
        match self {
            KernelPath::Reference => "reference",
            KernelPath::Portable => "portable",
            KernelPath::Avx2 => "avx2",
            KernelPath::Avx512 => "avx512",
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_avx2<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    update_row::<T, C, FORCED, CONTRAST>(inp, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn row_avx512<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    update_row::<T, C, FORCED, CONTRAST>(inp, out)
}

/// Updates one row with the chosen path.
#[inline]
pub(crate) fn dispatch<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    path: KernelPath,
    inp: &RowInputs<'_, T>,
    out: &mut [T],
) -> f64 {
    match path {
        KernelPath::Reference => update_row_reference::<T, C, FORCED, CONTRAST>(inp, out),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: only chosen when `KernelPath::detect` (or the caller, after the same check)
        // found the CPU feature.
        KernelPath::Avx512 => unsafe { row_avx512::<T, C, FORCED, CONTRAST>(inp, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        KernelPath::Avx2 => unsafe { row_avx2::<T, C, FORCED, CONTRAST>(inp, out) },
        _ => update_row::<T, C, FORCED, CONTRAST>(inp, out),
    }
}
