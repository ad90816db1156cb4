//! The fused pull-stream + collide sweep of one row (the hot loop).
//!
//! The buffer `src` holds the post-collision populations f*(t) of every node. For each node of
//! row y the kernel gathers the pre-collision populations f(t+1) along the links of
//! `crate::boundary` (streaming, periodic x, halfway bounce-back with Ladd's term), collides
//! them (BGK or TRT, Guo forcing, τ from the inside/outside flag) and writes f*(t+1) into the
//! row's destination runs `out` (`RowOut`, one per direction: the buffer keeps each direction
//! in its own plane, `field::RowRing`). The caller hands it the source runs: either from the
//! other buffer (the two-buffer sweep, whose rows are independent, so they can be split
//! across threads without changing a single bit of the result) or from the same buffer's
//! other row slots (the one-buffer sweep of `fluid::sweep_in_place`, one thread).
//!
//! Two implementations of the same update:
//! - `update_row_reference`: one node at a time, every index wrapped — obviously right;
//! - `update_row`: the interior columns in packs of 8 neighbouring nodes (16 for f32 on
//!   AVX-512, `AVX512_F32_LANES`; `simd::Pack`): load one
//!   pack per direction straight from its source run, collide the pack (the same generic
//!   collision code, instantiated lane-wise), store one pack per direction into the
//!   destination. On the AVX2 path TRT reads the runs through
//!   `Streams` instead: each population is loaded again where the collision needs it a second
//!   time, and each pair is stored as soon as it is relaxed, so that fewer packs stay live
//!   across the division. Raw run pointers checked once per row keep bounds checks and slice
//!   lengths out of the loop. The first and the last L columns, whose
//!   reads cross the periodic seam in x, are two edge packs (`edge_pack`, the wrapped
//!   directions staged in a small copy), and the interior packs between them start on
//!   pack-width boundaries. The last interior pack overlaps the one before it
//!   instead of leaving a scalar tail. This replaced a chunked kernel that
//!   staged every chunk in a stack buffer (118 → 121–146 MLUPS f64 TRT at 200²,
//!   docs/performance.md).
//!
//! Both are equal to the last bit (Rust contracts nothing into fused multiply-adds on its own; the
//! collisions fuse explicitly with `Real::mul_add`, correctly rounded on every path), which
//! `tests/kernel_equivalence.rs` checks cell by cell. `dispatch` picks AVX-512, AVX2 or the
//! baseline instruction set at run time for the same source.
//!
//! The one-buffer sweep hands runs of plain rows to `update_band` instead of `update_row`
//! row by row: the same packs of each row, with the row's set-up done once per band.
//!
//! Fast paths (DESIGN.md §6) are compile-time variants: `FORCED = false` skips the Guo terms
//! for rows without force, `CONTRAST = false` skips the flag read when τ is uniform.
use crate::boundary::Link;
use crate::collision::{Collide, Populations, Rates};
use crate::field::{Grid, RowRing};
use crate::lattice::d2q9::{CX, Q};
use crate::precision::Real;
use crate::simd::Pack;

/// Everything one row update reads.
pub(crate) struct RowInputs<'a, T> {
    pub grid: Grid,
    /// The source run of each direction: the `nx` post-collision populations f*(t) that
    /// direction q of this row pulls from (row `links[q].src_y`, direction `links[q].src_q`,
    /// wherever the caller keeps that row: the other buffer, or a saved copy; `source_runs`).
    pub runs: [&'a [T]; Q],
    /// Sources of the 9 directions of this row.
    pub links: &'a [Link; Q],
    /// Inside flags of this row (read when `CONTRAST`).
    pub inside: &'a [u8],
    /// Force field of this row (read when `FORCED`).
    pub fx: &'a [T],
    pub fy: &'a [T],
    /// The force field's block bits of this row in one word (`ForceField::row_mask`, read
    /// when `FORCED`), or all ones where the row is wider than one word holds: packs on no
    /// marked block hold no force, and take the force-free collision without loading it.
    pub force_mask: u64,
    /// Columns [lo, hi) that hold every inside flag of this row (read when `CONTRAST`), or
    /// (0, nx) where they are not known: packs wholly outside take the plain collision.
    pub flag_columns: (usize, usize),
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

/// The destination runs of one row: direction q's `nx` post-collision values f*(t+1) at [q],
/// apart from every source run.
pub(crate) type RowOut<'a, T> = [&'a mut [T]; Q];

/// The source runs of one row's links in a whole population buffer `src` whose row y is in
/// slot y (the two-buffer sweep).
#[inline(always)]
pub(crate) fn source_runs<'a, T: Real>(ring: &RowRing, grid: Grid, src: &'a [T], links: &[Link; Q]) -> [&'a [T]; Q] {
    let mut r: [&'a [T]; Q] = [&src[..0]; Q];
    for (q, run) in r.iter_mut().enumerate() {
        *run = &src[ring.run(&grid, links[q].src_q, links[q].src_y)];
    }
    r
}

/// Updates column `x` of the row with wrapped indices (edges, and the reference path).
#[inline(always)]
fn update_column<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    runs: &[&[T]; Q],
    add: &[T; Q],
    x: usize,
    out: &mut RowOut<'_, T>,
) {
    let wall = inp.links.iter().any(|l| l.add != 0.0);
    // Plain loops rather than `array::from_fn` here and in the row set-up: whether LLVM
    // inlined the `from_fn` closures depended on unrelated code (codegen-unit partitioning),
    // and when it did not, they cost 1.3 % more instructions of a coupled step (cachegrind).
    let mut h = [T::ZERO; Q];
    for q in 0..Q {
        let xs = inp.grid.wrap_x_near(x as i64 - inp.links[q].dx as i64);
        h[q] = if wall { runs[q][xs] + add[q] } else { runs[q][xs] };
    }
    let (fx, fy) = if FORCED { (inp.fx[x], inp.fy[x]) } else { (T::ZERO, T::ZERO) };
    let flag = if CONTRAST { inp.inside[x] } else { 0 };
    node::<T, C, FORCED, CONTRAST>(inp, &mut h, flag, fx, fy);
    for q in 0..Q {
        out[q][x] = h[q];
    }
}

/// The reference update of one row: node by node, every index wrapped.
pub(crate) fn update_row_reference<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut RowOut<'_, T>,
) -> f64 {
    let runs = &inp.runs;
    let add: [T; Q] = std::array::from_fn(|q| T::from_f64(inp.links[q].add));
    for x in 0..inp.grid.nx {
        update_column::<T, C, FORCED, CONTRAST>(inp, runs, &add, x, out);
    }
    wall_momentum_reference(runs, inp.links, inp.grid.nx)
}

/// Lanes per pack: one AVX-512 register of f64, half of one of f32 (a 256-bit register, the
/// AVX2 path's f32 packs and the portable path's), two AVX2 registers of f64 (`row_avx2`).
/// The AVX-512 path packs f32 in `AVX512_F32_LANES` instead.
const LANES: usize = 8;

/// Lanes per f32 pack on the AVX-512 path: one 512-bit register. Measured in one process
/// against eight lanes (`benches/ab/ab.sh 7e90bc8`, Zen 4, seventeenth session, medians of
/// block pairs, the same end state): the 200² f32 TRT box 1.21× and 1.23× as fast, the f32
/// BGK box 1.15×, the paper-size coupled f32 run 1.10×. A Zen 4 executes a 512-bit operation
/// as two 256-bit halves, so the gain is not arithmetic but half the instructions per node
/// to decode, issue and retire (and half the per-pack work: flags, the force test, the
/// addresses). Sixteen f64 lanes (two registers per population) ran the f64 TRT box 0.69×
/// as fast, so f64 keeps `LANES`. On the AVX-512 Xeon of the earlier sessions sixteen f32
/// lanes had been about 25 % slower than eight (sixth session, an older kernel,
/// docs/performance.md); the machine is the Zen 4.
const AVX512_F32_LANES: usize = 16;

/// One pack of nodes read from the source runs and written to the destination runs
/// (`Populations`). A population is loaded again each time the collision asks for it: after the
/// first store of the pack the compiler cannot tell the destination from the sources, so it
/// reloads from L1 instead of keeping all nine populations (and their pair sums) alive across
/// the division, which spilled them to the stack (the AVX2 row had 13 spill stores per pack).
struct Streams<'a, T, const L: usize, const WALL: bool> {
    src: &'a [*const T; Q],
    dst: &'a [*mut T; Q],
    x0: usize,
    add: &'a [Pack<T, L>; Q],
}

impl<T: Real, const L: usize, const WALL: bool> Populations<Pack<T, L>> for Streams<'_, T, L, WALL> {
    #[inline(always)]
    fn get(&self, q: usize) -> Pack<T, L> {
        // SAFETY: x0 − dx ≥ 0 and x0 − dx + L ≤ nx (`update_row`).
        let v = Pack(unsafe { self.src[q].add(self.x0).cast::<[T; L]>().read_unaligned() });
        // A compile-time branch: a run-time one in every load split the loop into blocks and
        // the compiler assembled the reloaded packs lane by lane.
        if WALL {
            v + self.add[q]
        } else {
            v
        }
    }
    #[inline(always)]
    fn set(&mut self, q: usize, v: Pack<T, L>) {
        // SAFETY: x0 + L ≤ nx − 1, inside run q of `out` (`update_row`).
        unsafe { self.dst[q].add(self.x0).cast::<[T; L]>().write_unaligned(v.0) };
    }
}

/// The fast update of one row (see the module doc). Returns the x-momentum given to a wall by
/// this row's wall links (0 elsewhere).
#[inline(always)]
pub(crate) fn update_row<
    T: Real,
    C: Collide,
    const FORCED: bool,
    const CONTRAST: bool,
    const L: usize,
    const RELOAD: bool,
>(
    inp: &RowInputs<'_, T>,
    out: &mut RowOut<'_, T>,
) -> f64 {
    let nx = inp.grid.nx;
    let links = inp.links;
    let runs = &inp.runs;
    let mut add = [T::ZERO; Q];
    for q in 0..Q {
        add[q] = T::from_f64(links[q].add);
    }
    // Rows next to a moving wall add Ladd's term; elsewhere the populations are copied as they
    // are (the reference path follows the same rule, so the bits agree).
    let wall = links.iter().any(|l| l.add != 0.0);
    // Two edge packs and the interior packs between them (`edge_pack`) need 2L columns.
    const { assert!(L >= 8, "edge packs of fewer than 8 lanes were measured slower (row_avx2)") };
    if nx >= 2 * L {
        let mut addp = [Pack::<T, L>::ZERO; Q];
        for q in 0..Q {
            addp[q] = Pack::splat(add[q]);
        }
        let rin = Pack::rates(inp.rates_in);
        let rout = Pack::rates(inp.rates_out);
        let body = (Pack::<T, L>::splat(inp.body.0), Pack::<T, L>::splat(inp.body.1));
        let no_body = inp.body.0 == T::ZERO && inp.body.1 == T::ZERO;
        // Interior columns in packs: L … nx − L − 1 between two edge packs (`edge_pack`).
        // The last pack is shifted left to end at
        // the last interior column and overlaps the one before it where the packs do not fit
        // exactly, recomputing a few columns from the same inputs (same bits), so there is no
        // scalar tail.
        let last = nx - 2 * L;
        // Raw run pointers, checked once here, so that the hot loop has no bounds checks and
        // keeps 18 pointers in registers instead of 18 slices (pointer + length) on the stack.
        // Column x of direction q reads element x − dx of its source run; for the interior
        // columns (1 ≤ x, x + L ≤ nx − 1) and |dx| ≤ 1 that is inside the run.
        let mut src = [std::ptr::null::<T>(); Q];
        for q in 0..Q {
            assert!(runs[q].len() >= nx && links[q].dx.abs() <= 1);
            src[q] = runs[q].as_ptr().wrapping_offset(-(links[q].dx as isize));
        }
        assert!(inp.fx.len() >= nx && inp.fy.len() >= nx && inp.inside.len() >= nx);
        let mut dst = [std::ptr::null_mut::<T>(); Q];
        for q in 0..Q {
            assert!(out[q].len() >= nx);
            dst[q] = out[q].as_mut_ptr();
        }
        let general = if FORCED || CONTRAST { general_columns::<T, FORCED, CONTRAST>(inp, no_body) } else { (0, nx) };
        let ctx = PackLoop {
            inp,
            src: &src,
            dst: &dst,
            addp: &addp,
            rin: &rin,
            rout: &rout,
            body,
            no_body,
            wall,
            last,
            general,
        };
        // With `RELOAD` the row is unswitched on `wall`, so that each load of a population is
        // one vector load (`Streams::get`); the row that keeps its packs tests it once per pack.
        // The edge columns, whose reads cross the periodic seam in x, with the interior packs
        // (`edges_and_interior`).
        let mut run_ptrs = [std::ptr::null::<T>(); Q];
        for q in 0..Q {
            run_ptrs[q] = runs[q].as_ptr();
        }
        match (RELOAD, wall) {
            (true, false) => edges_and_interior::<T, C, FORCED, CONTRAST, L, false, true>(&ctx, &run_ptrs),
            (true, true) => edges_and_interior::<T, C, FORCED, CONTRAST, L, true, true>(&ctx, &run_ptrs),
            (false, _) => edges_and_interior::<T, C, FORCED, CONTRAST, L, false, false>(&ctx, &run_ptrs),
        }
    } else {
        for x in 0..nx {
            update_column::<T, C, FORCED, CONTRAST>(inp, runs, &add, x, out);
        }
    }
    // Rows away from the walls (every row of a periodic box) reflect no population: tested
    // here, they skip the call, whose set-up alone was 0.7 % of the 200² box's step (perf,
    // twenty-third session).
    if links.iter().any(|l| l.wall) {
        wall_momentum(runs, links, nx)
    } else {
        0.0
    }
}

/// A band of `rows` consecutive plain rows (no force, no flag, no wall: every link streams,
/// `Link::add` = 0) whose runs follow each other in the buffer: row r's run q starts at
/// `src_runs[q] + r·nx`, its destination run at `dst_runs[q] + r·nx`. The same packs in the
/// same order as `update_row` on each row in turn (the same bits), with the row's set-up
/// done once for the band: per row of a 200² box that set-up and the sweep's were about
/// 1000 instructions next to 3500 for its 25 packs (cachegrind, twenty-seventh session).
/// `inp` is the band's first row (its links, rates and grid; every row of the band has the
/// same `dx` and no wall).
///
/// # Safety
/// For every r < rows and q: `src_runs[q] + r·nx` … `+ nx` readable, `dst_runs[q] + r·nx` …
/// `+ nx` writable, and no destination run of row r overlapping a source run of row r or of
/// a later row of the band. The rows are updated in ascending order.
#[inline(always)]
pub(crate) unsafe fn update_band<T: Real, C: Collide, const L: usize, const RELOAD: bool>(
    inp: &RowInputs<'_, T>,
    src_runs: &[*const T; Q],
    dst_runs: &[*mut T; Q],
    rows: usize,
) {
    let nx = inp.grid.nx;
    let links = inp.links;
    assert!(nx > 2 * L, "a band's rows hold interior packs");
    for l in links {
        assert!(l.add == 0.0 && !l.wall && l.dx.abs() <= 1, "a band's rows stream every link");
    }
    let addp = [Pack::<T, L>::ZERO; Q];
    let rout = Pack::rates(inp.rates_out);
    let zero = Pack::<T, L>::ZERO;
    let mut dx = [0isize; Q];
    for q in 0..Q {
        dx[q] = links[q].dx as isize;
    }
    for r in 0..rows {
        let (mut runs, mut src, mut dst) =
            ([std::ptr::null::<T>(); Q], [std::ptr::null::<T>(); Q], [std::ptr::null_mut::<T>(); Q]);
        for q in 0..Q {
            runs[q] = src_runs[q].wrapping_add(r * nx);
            // Column x of direction q reads element x − dx of its run (as in `update_row`).
            src[q] = runs[q].wrapping_offset(-dx[q]);
            dst[q] = dst_runs[q].wrapping_add(r * nx);
        }
        let ctx = PackLoop {
            inp,
            src: &src,
            dst: &dst,
            addp: &addp,
            rin: &rout,
            rout: &rout,
            body: (zero, zero),
            no_body: true,
            wall: false,
            last: nx - 2 * L,
            general: (0, nx),
        };
        // The caller's contract: row r's runs are readable and writable, and apart.
        edges_and_interior::<T, C, false, false, L, false, RELOAD>(&ctx, &runs);
    }
}

/// One edge pack of a row: columns 0 … L − 1 (`LEFT`) or nx − L … nx − 1, the packs whose
/// reads cross the periodic seam in x. One lane of the directions with c_x = +1 (left edge)
/// or −1 (right edge) pulls from the other end of the row; those directions read their `L`
/// values from a copy in `stage` (`L` values in row order, the wrapped one in place), every
/// other direction straight from its run. Then the pack is one of `pack_loop`'s
/// (`one_pack`). With the edge packs the interior packs start at column L and stay on
/// pack-width boundaries: when nx is a multiple of L no column is computed twice. With a seam
/// pack instead (one pack of the two edge columns, removed since), a first interior pack at
/// column 1 and a last one shifted left, a row of 200 nodes takes 26 packs of eight lanes;
/// with edge packs 25. Measured in one
/// process against that (`benches/ab/ab.sh c02e49d`, Zen 4 with AVX-512, sixteenth session,
/// medians of block pairs): the 200² box 1.05–1.07× f64 TRT, 1.06–1.08× f32 TRT, 1.04× f32
/// BGK; the paper-size coupled run 1.04–1.06× f32 (Λ = 4) and 1.03–1.06× f64 (Λ = 8); the
/// AVX2 f32 box 1.01×. Building the edge windows from shuffles instead of `stage` was slower
/// (0.93× f64, 0.91× f32 box, Zen 3), and so was reading `PackLoop` through a reference in
/// the loop (0.84–0.88× f64: its fields were loaded again after every store). The four-lane
/// f64 packs of AVX2 had kept the seam pack; since the twenty-fifth session AVX2 packs f64 in
/// eight lanes too (`row_avx2`).
#[inline(always)]
fn edge_pack<
    T: Real,
    C: Collide,
    const FORCED: bool,
    const CONTRAST: bool,
    const L: usize,
    const WALL: bool,
    const RELOAD: bool,
    const LEFT: bool,
>(
    c: &PackLoop<'_, T, L>,
    stage: &[[T; L]; WRAPPED],
) {
    let inp = c.inp;
    let nx = inp.grid.nx;
    let x0 = if LEFT { 0 } else { nx - L };
    let wraps = if LEFT { 1 } else { -1 };
    // From the row's pointers (`update_row` checked them: run q's column x is at
    // src[q] + x, out's at dst[q] + x), not from the slices: sliced again here, the two edge
    // packs made 36 bounds checks per row.
    let mut src = [std::ptr::null::<T>(); Q];
    let mut dst = [std::ptr::null_mut::<T>(); Q];
    let mut j = 0;
    for q in 0..Q {
        src[q] = if inp.links[q].dx == wraps {
            j += 1;
            stage[j - 1].as_ptr()
        } else {
            // Columns x0 − dx … x0 − dx + L − 1 of the run: inside it, since dx ≠ wraps and
            // nx ≥ 2L.
            c.src[q].wrapping_add(x0)
        };
        dst[q] = c.dst[q].wrapping_add(x0);
    }
    // SAFETY: each src[q] points at L readable values (a run or `stage`), each dst[q] at L
    // values of run q of `out` (x0 + L ≤ nx), which no source overlaps.
    unsafe { one_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD>(*c, &src, &dst, x0, 0) };
}

/// At most this many directions of a row pull across the x seam at either end: the three of
/// D2Q9 with c_x = +1 (or −1). The edge packs stage these alone (`stage_edge`); a staged
/// copy of all nine, zero-filled, was 18 vector stores per row of which 12 were never read.
/// Measured together with `edge_pack` taking its pointers from the row's, in one process
/// (`benches/ab/ab.sh 3152f92`, Zen 4, seventeenth session, medians of block pairs, the same
/// end state): the 200² box 1.09× and 1.08× (f64 TRT), 1.08× (f32 TRT), 1.02× on AVX2 (f32);
/// the paper-size f32 run 1.06×, the coupled f64 step at Λ = 8 1.04×.
const WRAPPED: usize = 3;

/// The `L` values that the directions with c_x = +1 (`LEFT`: columns −1 … L − 2 of the
/// left edge pack) or −1 (columns nx − L + 1 … nx of the right one) pull across the seam, in
/// row order with the wrapped one in place, one entry per such direction in ascending q (the
/// order `edge_pack` reads them in). Filled before the interior packs and read after them.
/// Filled right before its edge pack, the AVX-512 f64 box ran 1.05× slower (f32 1.01×, AVX2
/// f32 1.03×; `benches/ab/ab.sh`, Zen 4, sixteenth session). Our reading: a pack load right
/// after the scalar stores that built it cannot be forwarded from them and waits until they
/// are written.
///
/// # Safety
/// `runs[q]` must point at `nx` readable values for every q (the row's source runs).
#[inline(always)]
unsafe fn stage_edge<T: Real, const L: usize, const LEFT: bool>(
    inp: &RowInputs<'_, T>,
    runs: &[*const T; Q],
    stage: &mut [[T; L]; WRAPPED],
) {
    let nx = inp.grid.nx;
    let wraps = if LEFT { 1 } else { -1 };
    let mut j = 0;
    for q in 0..Q {
        if inp.links[q].dx == wraps {
            // SAFETY: the caller's (`nx` values).
            let run = unsafe { std::slice::from_raw_parts(runs[q], nx) };
            // Panics on a fourth direction with this c_x (none in D2Q9).
            let st = &mut stage[j];
            j += 1;
            if LEFT {
                st[0] = run[nx - 1];
                st[1..].copy_from_slice(&run[..L - 1]);
            } else {
                st[..L - 1].copy_from_slice(&run[nx - L + 1..nx]);
                st[L - 1] = run[0];
            }
        }
    }
}

/// The interior packs of a row, then its two edge packs. `runs`: the row's source runs
/// (`c.src` without the x offsets), `nx` values each.
#[inline(always)]
fn edges_and_interior<
    T: Real,
    C: Collide,
    const FORCED: bool,
    const CONTRAST: bool,
    const L: usize,
    const WALL: bool,
    const RELOAD: bool,
>(
    c: &PackLoop<'_, T, L>,
    runs: &[*const T; Q],
) {
    let mut left = [[T::ZERO; L]; WRAPPED];
    let mut right = [[T::ZERO; L]; WRAPPED];
    // SAFETY: the callers checked the runs (`update_row`, `update_band`).
    unsafe {
        stage_edge::<T, L, true>(c.inp, runs, &mut left);
        stage_edge::<T, L, false>(c.inp, runs, &mut right);
    }
    // A row of exactly 2L columns is the two edge packs alone.
    if c.inp.grid.nx > 2 * L {
        pack_loop::<T, C, FORCED, CONTRAST, L, WALL, RELOAD>(c);
    }
    edge_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD, true>(c, &left);
    edge_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD, false>(c, &right);
}

/// What the pack loop of one row reads (`update_row` checks the pointers once per row).
#[derive(Clone, Copy)]
struct PackLoop<'a, T: Real, const L: usize> {
    inp: &'a RowInputs<'a, T>,
    src: &'a [*const T; Q],
    dst: &'a [*mut T; Q],
    addp: &'a [Pack<T, L>; Q],
    rin: &'a Rates<Pack<T, L>>,
    rout: &'a Rates<Pack<T, L>>,
    body: (Pack<T, L>, Pack<T, L>),
    no_body: bool,
    wall: bool,
    last: usize,
    /// Columns [lo, hi) outside which the row holds no force and no flag (`general_columns`):
    /// packs wholly outside take the plain collision.
    general: (usize, usize),
}

/// The columns [lo, hi) of a forced or flagged row outside which no node carries a force
/// (no marked block of `force_mask`, and no body force) or an inside flag: the hull of the
/// marked blocks and of the flagged columns, (0, nx) where it cannot tell (a body force, a
/// row wider than one mask word), and empty when the row holds neither.
#[inline(always)]
fn general_columns<T: Real, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    no_body: bool,
) -> (usize, usize) {
    let nx = inp.grid.nx;
    let (mut lo, mut hi) = (nx, 0);
    if FORCED {
        if !no_body || inp.force_mask == u64::MAX {
            return (0, nx);
        }
        let m = inp.force_mask;
        if m != 0 {
            lo = m.trailing_zeros() as usize * crate::forcing::BLOCK;
            hi = ((64 - m.leading_zeros() as usize) * crate::forcing::BLOCK).min(nx);
        }
    }
    if CONTRAST {
        let (a, b) = inp.flag_columns;
        if a < b {
            (lo, hi) = (lo.min(a), hi.max(b.min(nx)));
        }
    }
    (lo, hi)
}

impl<T: Real, const L: usize> PackLoop<'_, T, L> {
    /// Whether the pack of columns x0 … x0 + L − 1 lies wholly outside `general`: no node
    /// of it carries a force or a flag, so it collides as in a plain row (the same bits: the
    /// force-free collision of `collide_pack`, and the outside rates that the blend would
    /// pick for every lane).
    #[inline(always)]
    fn plain(&self, x0: usize) -> bool {
        x0 + L <= self.general.0 || x0 >= self.general.1
    }
}

/// The interior columns of one row in packs of `L` (see `update_row`). `RELOAD`: the collision
/// reads and writes the runs through `Streams`; `WALL` (with `RELOAD` only) adds Ladd's term.
#[inline(always)]
fn pack_loop<
    T: Real,
    C: Collide,
    const FORCED: bool,
    const CONTRAST: bool,
    const L: usize,
    const WALL: bool,
    const RELOAD: bool,
>(
    c: &PackLoop<'_, T, L>,
) {
    // By value: fields read through `c` would be loaded again after every store of the loop,
    // which the compiler cannot tell from the stores to the destination runs.
    let c = *c;
    let (src, dst) = (c.src, c.dst);
    // The interior packs from column L (after the left edge pack) on multiples of the pack
    // width: the stores, and the loads of the directions with c_x = 0, then do not straddle
    // cache lines (rows a multiple of 8 nodes long in a 64-byte aligned buffer). The last
    // pack ends at column nx − L − 1 and overlaps the one before it where nx is not a
    // multiple of L (recomputing some columns from the same inputs: the same bits).
    //
    // Two forms of the same loop, the same packs in the same order. With eight f32 lanes (the
    // AVX2 and portable f32 rows) a loop over the multiples of L and one last pack: with the
    // clamped form below, LLVM passed the AVX2 f32 loop's run pointers from register to
    // register (30 `mov`s in 143 instructions per pack; 10–17 in 121–134 with this form). In
    // one process (Zen 3, twenty-fifth session) the AVX2 f32 TRT box ran 1.032× and 1.016× as
    // fast, the paper-size f32 run 1.018×. Everywhere else the clamped form: with the loop
    // form on every path `bench coupled` (AVX2 f64) gave 0.863 on average over seven runs
    // against 0.879 alternately, and the AVX-512 paths, where the target of that ratio is
    // tight, could not be measured on that host.
    if std::mem::size_of::<T>() == 4 && L == 8 {
        let mut x0 = L;
        while x0 < c.last {
            // SAFETY: 1 ≤ x0 ≤ last = nx − 2L (this loop runs for nx > 2L only, so last ≥ 1;
            // x0 < last here), so x0 − dx ≥ 0 and x0 − dx + L ≤ nx for every source run, and
            // x0 + L ≤ nx − 1 inside run q of `out`.
            unsafe { one_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD>(c, src, dst, x0, x0) };
            x0 += L;
        }
        // SAFETY: as above, with x0 = last.
        unsafe { one_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD>(c, src, dst, c.last, c.last) };
    } else {
        let mut start = L;
        loop {
            let x0 = start.min(c.last);
            // SAFETY: as above (1 ≤ x0 ≤ last; x0 < L only where last < L).
            unsafe { one_pack::<T, C, FORCED, CONTRAST, L, WALL, RELOAD>(c, src, dst, x0, x0) };
            if x0 == c.last {
                break;
            }
            // (start / L + 1)·L = start + L, as the form measured before wrote it.
            start = (start / L + 1) * L;
        }
    }
}

/// One pack of `L` nodes, columns x0 … x0 + L − 1 of the row: their populations read from
/// `src[q] + xs`, written to `dst[q] + xs` (`xs` = x0 for the interior packs, 0 for the edge
/// packs, whose pointers point at their first lane already). A pack of a forced or flagged
/// row that holds no force and no flag (`PackLoop::plain`) takes the plain collision.
///
/// # Safety
/// `src[q] + xs … + L` must be readable and `dst[q] + xs … + L` writable for every q, none of
/// them overlapping a source; x0 + L ≤ nx.
#[inline(always)]
unsafe fn one_pack<
    T: Real,
    C: Collide,
    const FORCED: bool,
    const CONTRAST: bool,
    const L: usize,
    const WALL: bool,
    const RELOAD: bool,
>(
    c: PackLoop<'_, T, L>,
    src: &[*const T; Q],
    dst: &[*mut T; Q],
    x0: usize,
    xs: usize,
) {
    if (FORCED || CONTRAST) && c.plain(x0) {
        // SAFETY: the caller's. (In the plain instance the condition is false at compile time.)
        return unsafe { one_pack::<T, C, false, false, L, WALL, RELOAD>(c, src, dst, x0, xs) };
    }
    // A pack of a forced and flagged row on no marked block (inside the vesicle, away from its
    // membrane; a fifth of such a row's packs at R0 = 20) takes the flagged, force-free
    // instance: the same blend and force-free collision as below, without the force's mask
    // test and branch. In one process, the coupled f64 step at Λ = 8 ran 1.0042, 1.0024,
    // 0.9997, 1.0026 and 1.0040 times as fast (400 paired blocks each, twenty-fourth session).
    if FORCED && CONTRAST && c.no_body && !crate::forcing::mask_marks::<L>(c.inp.force_mask, x0) {
        // SAFETY: the caller's.
        return unsafe { one_pack::<T, C, false, true, L, WALL, RELOAD>(c, src, dst, x0, xs) };
    }
    let PackLoop { inp, addp, rin, rout, body, no_body, wall, .. } = c;
    let r = if CONTRAST {
        // SAFETY: x0 + L ≤ nx ≤ inside.len() (asserted in `update_row`). A raw read: the
        // `from_fn` closure that built this mask was not inlined (8 % of the coupled
        // step in a profile) and lost the caller's target features.
        let flags: [u8; L] = unsafe { inp.inside.as_ptr().add(x0).cast::<[u8; L]>().read_unaligned() };
        // The blend on every pack of a flagged row, even where all its flags are clear (it
        // then selects the outside rates, the same bits): a branch on the flags, taken on
        // the packs wholly outside every vesicle, flipped a few times in each row across the
        // vesicle, and the coupled f64 step at Λ = 8 ran 1.011× faster without it (in one
        // process, nineteenth session; docs/performance.md).
        Pack::select_rates(&flags, rin, rout)
    } else {
        *rout
    };
    // A forced row carries its force on a few packs only (near a membrane); the others lie
    // on no block the spreading marked and are known to be force-free without loading and
    // testing their force (with all ones in the mask, every pack is loaded and tested).
    // Cachegrind: 0.6 % fewer instructions and 4.8 % fewer mispredicted branches in the
    // coupled f64 step (twentieth session).
    let f = if FORCED && (!no_body || crate::forcing::mask_marks::<L>(inp.force_mask, x0)) {
        Some((Pack::load(&inp.fx[x0..]), Pack::load(&inp.fy[x0..])))
    } else {
        None
    };
    if !RELOAD {
        let mut h = [Pack::<T, L>::ZERO; Q];
        for q in 0..Q {
            // SAFETY: the caller's.
            h[q] = Pack(unsafe { src[q].add(xs).cast::<[T; L]>().read_unaligned() });
        }
        if wall {
            for q in 0..Q {
                h[q] += addp[q];
            }
        }
        collide_pack::<T, C, _, FORCED, L>(&mut h, f, body, no_body, &r);
        for q in 0..Q {
            // SAFETY: the caller's.
            unsafe { dst[q].add(xs).cast::<[T; L]>().write_unaligned(h[q].0) };
        }
    } else {
        let mut h = Streams::<T, L, WALL> { src, dst, x0: xs, add: addp };
        collide_pack::<T, C, _, FORCED, L>(&mut h, f, body, no_body, &r);
    }
}

/// Collides one pack whose nodes carry the force `f` (read only when `FORCED`; `None` for a
/// pack known to be force-free). A forced row is forced only near a membrane (a few packs of
/// the row): without a body force, its other packs collide without the Guo terms. With F = 0 those terms are exact zeros and J = j, so the bits
/// are the same (the reference path runs every row forced; `tests/kernel_equivalence.rs`).
#[inline(always)]
fn collide_pack<T: Real, C: Collide, P: Populations<Pack<T, L>>, const FORCED: bool, const L: usize>(
    h: &mut P,
    f: Option<(Pack<T, L>, Pack<T, L>)>,
    body: (Pack<T, L>, Pack<T, L>),
    no_body: bool,
    r: &Rates<Pack<T, L>>,
) {
    match f {
        Some(f) if FORCED && !(no_body && Pack::both_zero(f.0, f.1)) => {
            C::collide_with::<Pack<T, L>, P, true>(h, f.0 + body.0, f.1 + body.1, r);
        }
        _ => {
            C::collide_with::<Pack<T, L>, P, false>(h, Pack::ZERO, Pack::ZERO, r);
        }
    }
}

/// Momentum exchange with the walls (numerics.md §4a): for every reflected link, the wall takes
/// c_o (f_o* + f_q(t+1)) with o the outgoing direction and q = opp(o) the incoming one. In
/// shifted populations the w parts cancel over the three links, so
/// ΔP_x = Σ_x Σ_links c_ox (2 h_o* + add). Summed in f64, x ascending (deterministic).
/// The reference path's form, link after link; `wall_momentum` is the fast one.
fn wall_momentum_reference<T: Real>(runs: &[&[T]; Q], links: &[Link; Q], nx: usize) -> f64 {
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

/// [`wall_momentum_reference`] with the sums of a wall row's two diagonal links in one pass over
/// x: the same additions in the same order per link, so the same bits, but two independent
/// chains of dependent additions instead of one after the other (each one f64 addition per
/// column, latency-bound: 1 % of a coupled f32 step in a profile, fourteenth session).
fn wall_momentum<T: Real>(runs: &[&[T]; Q], links: &[Link; Q], nx: usize) -> f64 {
    let mut walls = [0usize; Q];
    let mut count = 0;
    for q in 0..Q {
        if links[q].wall && CX[links[q].src_q] != 0 {
            walls[count] = q;
            count += 1;
        }
    }
    if count != 2 {
        // None (away from the walls), or a row touching both walls.
        return if count == 0 { 0.0 } else { wall_momentum_reference(runs, links, nx) };
    }
    let (a, b) = (walls[0], walls[1]);
    // The term actually applied, rounded to the storage precision (as in the reference).
    let (add_a, add_b) = (T::from_f64(links[a].add).to_f64(), T::from_f64(links[b].add).to_f64());
    let (run_a, run_b) = (&runs[a][..nx], &runs[b][..nx]);
    let (mut sa, mut sb) = (0.0, 0.0);
    for x in 0..nx {
        sa += 2.0 * run_a[x].to_f64() + add_a;
        sb += 2.0 * run_b[x].to_f64() + add_b;
    }
    // p = 0 + c_a s_a + c_b s_b, in q order as the reference adds them.
    let mut p = 0.0;
    p += CX[links[a].src_q] as f64 * sa;
    p += CX[links[b].src_q] as f64 * sb;
    p
}

/// Which implementation and instruction set run the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KernelPath {
    /// `update_row_reference`: node by node, no chunking.
    Reference,
    /// `update_row` compiled for the build's baseline instruction set.
    Portable,
    /// `update_row` compiled with AVX2 and FMA.
    Avx2,
    /// `update_row` compiled with AVX-512F, AVX-512VL and FMA.
    Avx512,
}

impl KernelPath {
    /// The widest instruction set this CPU supports: the path every precision and collision
    /// takes. Measured block-interleaved in one process (`cargo run --release --example
    /// path_ab -- f32 60 avx512 avx2 bgk`, Zen 4, seventeenth session), AVX-512 against AVX2
    /// in time, coupled / bare: f32 BGK 0.81–0.83 / 0.75–0.77, f32 TRT 0.81 / 0.80, f64 BGK
    /// 0.74 / 0.73. Until then f32 BGK took AVX2 on AVX-512 machines (`detect_for`, removed):
    /// with eight f32 lanes in 256-bit registers AVX-512 had measured 1.03–1.07 / 1.04–1.09
    /// on the Xeon (tenth session) and 0.92–1.12 / 0.92–0.96 on the Zen 4; the sixteen lanes
    /// of `AVX512_F32_LANES` decided it.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if Self::Avx512.supported() {
                return KernelPath::Avx512;
            }
            if Self::Avx2.supported() {
                return KernelPath::Avx2;
            }
        }
        KernelPath::Portable
    }

    /// Whether this CPU can run the path. The vector paths need FMA besides (the collisions'
    /// `Real::mul_add`; every AVX2 and AVX-512 CPU has it), and AVX-512 needs VL, so that
    /// 256-bit packs (f32) use its 32 vector registers.
    pub fn supported(&self) -> bool {
        match self {
            KernelPath::Reference | KernelPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2 => std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512vl")
                    && std::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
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

/// A local that makes the AVX2 row's stack frame start on a page boundary (`row_avx2`).
#[cfg(target_arch = "x86_64")]
#[repr(C, align(4096))]
struct PageAligned([u8; 8]);

/// The row with AVX2 and FMA, in a stack frame aligned to 4 KiB.
///
/// Why the alignment: with 16 vector registers the row spills to the stack inside its inner
/// loop, and its speed depended on where the frame fell within a page. With a caller's stack
/// offset varied in steps of 256 bytes (`examples/stack_offset.rs`), 6 of 16 offsets ran the
/// 200² f64 TRT box at 140–160 MLUPS against about 180, the same offsets in every process;
/// perf put the lost time on one spill reload (`vmovupd 0x410(%rsp)`: 45 % of the row's
/// samples at a bad offset, none at a good one). The stack's place within its page is
/// randomised per process, so each process drew its own speed: `bench kernel` gave 156–195
/// MLUPS and `bench coupled`, whose two sides drew separately, ratios of 0.66–1.21
/// (twelfth session, docs/performance.md). An over-aligned local makes the compiler realign
/// the frame, so the spill slots sit at the same page offsets in every process and behind
/// every caller; at that build's offsets all 16 caller offsets ran at 181–193 MLUPS, and with
/// the four-lane f64 packs of the twelfth to twenty-fourth sessions at 205–208. Cost: an `and` of the stack
/// pointer per row. Not needed for AVX-512: on a Zen 4 the AVX-512 row ran alike from all 16
/// caller offsets (slowest/fastest 0.974 f64 TRT, 0.953 f32 TRT, `examples/stack_offset.rs`
/// with 10 rounds, sixteenth session).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn row_avx2<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut RowOut<'_, T>,
) -> f64 {
    let page = PageAligned([0; 8]);
    // Kept alive across the call so that the realigned frame is not optimised away.
    std::hint::black_box(&page);
    // Eight lanes in f64 (two registers per population) and f32 (one). From the twelfth to
    // the twenty-fourth session f64 took four lanes, one register per population: with
    // eight, the row had spilled vectors in its loop and ran 1.11–1.15× slower (Zen 3,
    // twelfth session). Since TRT reads its populations again instead of keeping them
    // (`Streams`, thirteenth session) and the buffer keeps each direction in a plane
    // (eighteenth), eight lanes are the faster: in one process (`benches/ab/ab.sh`, Zen 3,
    // twenty-fifth session) the f64 TRT box ran 1.049× and 1.047× as fast as with four, the
    // coupled f64 run at Λ = 8 1.024×, the f64 BGK box 1.007×; sixteen lanes 0.914× (f64
    // TRT) and, for f32, 0.972×. The loop takes about as many instructions per node (252
    // per eight against 127 per four); two independent registers per population give the
    // core more to overlap with each pack's division. The bits are the same: the lanes are
    // independent nodes. The collision's choice of reloads (`Collide::RELOADS_ON_AVX2`):
    // resolved at compile time.
    let r = if C::RELOADS_ON_AVX2 {
        update_row::<T, C, FORCED, CONTRAST, LANES, true>(inp, out)
    } else {
        update_row::<T, C, FORCED, CONTRAST, LANES, false>(inp, out)
    };
    std::hint::black_box(&page);
    r
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,fma")]
unsafe fn row_avx512<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    inp: &RowInputs<'_, T>,
    out: &mut RowOut<'_, T>,
) -> f64 {
    // Resolved at compile time: f32 in one 512-bit register per pack (`AVX512_F32_LANES`).
    if std::mem::size_of::<T>() == 4 {
        update_row::<T, C, FORCED, CONTRAST, AVX512_F32_LANES, false>(inp, out)
    } else {
        update_row::<T, C, FORCED, CONTRAST, LANES, false>(inp, out)
    }
}

/// `update_band` on AVX2 (as `row_avx2`, in a page-aligned frame).
///
/// # Safety
/// AVX2 and FMA, and `update_band`'s contract.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn band_avx2<T: Real, C: Collide>(inp: &RowInputs<'_, T>, src: &[*const T; Q], dst: &[*mut T; Q], rows: usize) {
    let page = PageAligned([0; 8]);
    std::hint::black_box(&page);
    // SAFETY: the caller's.
    unsafe {
        if C::RELOADS_ON_AVX2 {
            update_band::<T, C, LANES, true>(inp, src, dst, rows)
        } else {
            update_band::<T, C, LANES, false>(inp, src, dst, rows)
        }
    }
    std::hint::black_box(&page);
}

/// `update_band` on AVX-512 (the lanes of `row_avx512`).
///
/// # Safety
/// AVX-512 F and VL, FMA, and `update_band`'s contract.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,fma")]
unsafe fn band_avx512<T: Real, C: Collide>(
    inp: &RowInputs<'_, T>,
    src: &[*const T; Q],
    dst: &[*mut T; Q],
    rows: usize,
) {
    // SAFETY: the caller's.
    unsafe {
        if std::mem::size_of::<T>() == 4 {
            update_band::<T, C, AVX512_F32_LANES, false>(inp, src, dst, rows)
        } else {
            update_band::<T, C, LANES, false>(inp, src, dst, rows)
        }
    }
}

/// Updates a band of plain rows (`update_band`) with the chosen path, which must not be the
/// reference one (it goes row by row).
///
/// # Safety
/// `update_band`'s contract.
pub(crate) unsafe fn dispatch_band<T: Real, C: Collide>(
    path: KernelPath,
    inp: &RowInputs<'_, T>,
    src: &[*const T; Q],
    dst: &[*mut T; Q],
    rows: usize,
) {
    match path {
        KernelPath::Reference => panic!("the reference path updates row by row"),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the path was detected (as in `dispatch`); the rest is the caller's.
        KernelPath::Avx512 => unsafe { band_avx512::<T, C>(inp, src, dst, rows) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        KernelPath::Avx2 => unsafe { band_avx2::<T, C>(inp, src, dst, rows) },
        // SAFETY: the caller's.
        _ => unsafe { update_band::<T, C, LANES, false>(inp, src, dst, rows) },
    }
}

/// Updates one row with the chosen path.
#[inline]
pub(crate) fn dispatch<T: Real, C: Collide, const FORCED: bool, const CONTRAST: bool>(
    path: KernelPath,
    inp: &RowInputs<'_, T>,
    out: &mut RowOut<'_, T>,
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
        _ => update_row::<T, C, FORCED, CONTRAST, LANES, false>(inp, out),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dispatch never picks a path this CPU cannot run (`dispatch` calls the AVX row
    /// functions unchecked).
    #[test]
    fn the_detected_path_is_supported() {
        assert!(KernelPath::detect().supported());
    }
}
