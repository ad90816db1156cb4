//! Body forces on the fluid: Guo's scheme (`guo`) and the per-node force field the immersed
//! boundary spreads into (`ForceField`).
pub mod guo;

use crate::field::Grid;
use crate::precision::Real;

/// A per-node force density (force per cell, lattice units), with a per-row activity mask so
/// that rows without force take the force-free kernel, and per row a bit for each block of
/// `BLOCK` columns written since the last `clear`. Clearing zeroes only those blocks, and the
/// coupled step computes the post-stream velocity only there (`Fluid::prefill_forced`): the
/// blocks hold every cell the stencils reach, about 740 of the 1600 cells of a vesicle's
/// bounding box at R0 = 20 (docs/performance.md).
#[derive(Debug, Clone)]
pub struct ForceField<T> {
    /// x component, indexed by `Grid::cell`.
    pub(crate) fx: Vec<T>,
    /// y component, indexed by `Grid::cell`.
    pub(crate) fy: Vec<T>,
    /// Whether any node of the row may carry a force.
    pub(crate) active: Vec<bool>,
    /// Per row, `words_per_row` words of block bits: bit b of word w set when a column of
    /// block 64w + b (columns BLOCK·(64w + b) …) was written since the last `clear`.
    blocks: Vec<u64>,
    words_per_row: usize,
    grid: Grid,
}

/// Whether `mask` (a row's `ForceField::row_mask`, or all ones) may mark a block holding one
/// of the columns x0 … x0 + LEN − 1 (1 ≤ LEN < 63·`BLOCK`): it tests the bits x0/BLOCK …
/// x0/BLOCK + (LEN + BLOCK − 2)/BLOCK, as many as the most blocks LEN columns can reach, so
/// the width is fixed at compile time; where x0 is aligned that may be one block more than
/// the columns reach (then the pack's force is loaded and tested). False means that every one
/// of the columns holds no force. An all-ones mask marks every range, whatever the shift
/// (which may then wrap: rows wider than one word have no mask). Cachegrind: computing the
/// exact last block instead cost 1 % more instructions in the coupled f64 step.
#[inline(always)]
pub(crate) fn mask_marks<const LEN: usize>(mask: u64, x0: usize) -> bool {
    let width = (LEN + BLOCK - 2) / BLOCK + 1;
    mask.wrapping_shr((x0 / BLOCK) as u32) & ((1u64 << width) - 1) != 0
}

/// Columns per block: four, one vector of the f64 velocity prefill on AVX2 (it converts f32
/// too). With eight, a one-vesicle R0 = 20 step prefilled 970 nodes, with four 740, and the
/// prefill took about 14 % less time (two pairs of runs of the same trajectory, fourteenth
/// session, docs/performance.md); the kernel does not read the blocks.
pub(crate) const BLOCK: usize = 4;

impl<T: Real> ForceField<T> {
    /// An all-zero field.
    pub fn new(grid: Grid) -> Self {
        let words_per_row = grid.nx.div_ceil(BLOCK).div_ceil(64);
        ForceField {
            fx: vec![T::ZERO; grid.cells()],
            fy: vec![T::ZERO; grid.cells()],
            active: vec![false; grid.ny],
            blocks: vec![0; words_per_row * grid.ny],
            words_per_row,
            grid,
        }
    }

    /// Zeroes the blocks that were written, row by row (no allocation).
    pub fn clear(&mut self) {
        let nx = self.grid.nx;
        for y in 0..self.grid.ny {
            if !self.active[y] {
                continue;
            }
            for w in 0..self.words_per_row {
                let mut word = std::mem::take(&mut self.blocks[y * self.words_per_row + w]);
                while word != 0 {
                    let b = 64 * w + word.trailing_zeros() as usize;
                    word &= word - 1;
                    let (a, e) = (b * BLOCK, ((b + 1) * BLOCK).min(nx));
                    let c = self.grid.cell(a, y);
                    if e - a == BLOCK {
                        // A whole block: fixed-size stores, inline (a `fill` per row was a
                        // memset call each).
                        *<&mut [T; BLOCK]>::try_from(&mut self.fx[c..c + BLOCK]).expect("a block") = [T::ZERO; BLOCK];
                        *<&mut [T; BLOCK]>::try_from(&mut self.fy[c..c + BLOCK]).expect("a block") = [T::ZERO; BLOCK];
                    } else {
                        self.fx[c..c + e - a].fill(T::ZERO);
                        self.fy[c..c + e - a].fill(T::ZERO);
                    }
                }
            }
            self.active[y] = false;
        }
    }

    /// Calls `run(a, len)` for each run of written blocks of row `y`, as columns a … a + len − 1
    /// (whole blocks, the last one clipped to the row), in ascending x.
    #[inline]
    pub(crate) fn written_runs(&self, y: usize, mut run: impl FnMut(usize, usize)) {
        if !self.active[y] {
            return;
        }
        let nx = self.grid.nx;
        let words = &self.blocks[y * self.words_per_row..(y + 1) * self.words_per_row];
        // The run being grown, in blocks [start, end).
        let mut open: Option<(usize, usize)> = None;
        for (w, &word) in words.iter().enumerate() {
            let mut word = word;
            while word != 0 {
                let tz = word.trailing_zeros() as usize;
                let ones = (!(word >> tz)).trailing_zeros() as usize; // 64 − tz when all ones
                let (a, e) = (64 * w + tz, 64 * w + tz + ones);
                open = match open {
                    Some((oa, oe)) if oe == a => Some((oa, e)),
                    Some((oa, oe)) => {
                        run(oa * BLOCK, (oe * BLOCK).min(nx) - oa * BLOCK);
                        Some((a, e))
                    }
                    None => Some((a, e)),
                };
                word = if tz + ones >= 64 { 0 } else { word & !(((1u64 << ones) - 1) << tz) };
            }
        }
        if let Some((oa, oe)) = open {
            run(oa * BLOCK, (oe * BLOCK).min(nx) - oa * BLOCK);
        }
    }

    /// Row `y`'s block bits as one word, when one word holds them all (rows of at most
    /// 64·`BLOCK` columns): bit b set when a column of block b was written since the last
    /// `clear`, clear when every column of the block holds no force (`clear` zeroes the
    /// written blocks, and every write marks its block). `None` for wider rows.
    #[inline]
    pub(crate) fn row_mask(&self, y: usize) -> Option<u64> {
        (self.words_per_row == 1).then(|| self.blocks[y])
    }

    /// Records that column x of row y is written.
    #[inline(always)]
    fn mark(&mut self, y: usize, x: usize) {
        let b = x / BLOCK;
        self.blocks[y * self.words_per_row + b / 64] |= 1 << (b % 64);
        self.active[y] = true;
    }

    /// Adds a force to node (x, y) and marks its row active.
    #[inline]
    pub fn add(&mut self, x: usize, y: usize, fx: f64, fy: f64) {
        let c = self.grid.cell(x, y);
        self.fx[c] += T::from_f64(fx);
        self.fy[c] += T::from_f64(fy);
        self.mark(y, x);
    }

    /// What sixteen [`add`](Self::add) calls do for a node with a full 4 × 4 stencil (columns
    /// `xs`, rows `ys`, 1D weights `wx`, `wy`, node force `f`), in the same order and with the
    /// same products, so the same bits; the index checks are made once per node instead of
    /// per cell (the spreading of `ibm::spread::spread_keep`, docs/performance.md).
    #[inline(always)]
    pub(crate) fn add_block(&mut self, xs: &[usize; 4], wx: &[f64; 4], ys: &[usize; 4], wy: &[f64; 4], f: &[f64; 2]) {
        let nx = self.grid.nx;
        assert!(xs.iter().all(|&x| x < nx));
        let x0 = xs[0];
        if xs[1] == x0 + 1 && xs[2] == x0 + 2 && xs[3] == x0 + 3 {
            // Four adjacent columns (the stencil does not wrap): each row's four cells as one
            // array, which the compiler adds as one vector. The same products and additions
            // per cell, so the same bits; cell by cell the block was about 45 cycles per
            // node (nineteenth session, docs/performance.md).
            for b in 0..4 {
                let c = ys[b] * nx + x0;
                let (mut px, mut py) = ([T::ZERO; 4], [T::ZERO; 4]);
                for a in 0..4 {
                    let w = wx[a] * wy[b];
                    (px[a], py[a]) = (T::from_f64(w * f[0]), T::from_f64(w * f[1]));
                }
                // Each array read, added to and written back whole (interleaved through the
                // two slices, the compiler kept the cells one by one: they might alias).
                let rx: &mut [T; 4] = (&mut self.fx[c..c + 4]).try_into().expect("four cells");
                let mut vx = *rx;
                for a in 0..4 {
                    vx[a] += px[a];
                }
                *rx = vx;
                let ry: &mut [T; 4] = (&mut self.fy[c..c + 4]).try_into().expect("four cells");
                let mut vy = *ry;
                for a in 0..4 {
                    vy[a] += py[a];
                }
                *ry = vy;
            }
        } else {
            for b in 0..4 {
                let y = ys[b];
                let row = y * nx;
                let (rx, ry) = (&mut self.fx[row..row + nx], &mut self.fy[row..row + nx]);
                for a in 0..4 {
                    let w = wx[a] * wy[b];
                    rx[xs[a]] += T::from_f64(w * f[0]);
                    ry[xs[a]] += T::from_f64(w * f[1]);
                }
            }
        }
        self.mark_block(xs, ys);
    }

    /// The marks of a 4 × 4 block (`mark` of each of its cells): the block bits of its four
    /// columns gathered into one mask, then one read-modify-write per row. Why: column by
    /// column, each node made four read-modify-writes of the same word per row, and the next
    /// membrane node, whose stencil overlaps, the same four again, a chain through memory
    /// that held up the spreading; with the mask, forces and spreading took 9.7 µs per step
    /// at R0 = 20 against 11.3 (blocks alternating in one process, fourteenth session,
    /// docs/performance.md).
    #[inline(always)]
    fn mark_block(&mut self, xs: &[usize; 4], ys: &[usize; 4]) {
        let word = xs[0] / BLOCK / 64;
        if xs.iter().all(|&x| x / BLOCK / 64 == word) {
            let mut mask = 0u64;
            for &x in xs {
                mask |= 1 << (x / BLOCK % 64);
            }
            for &y in ys {
                self.blocks[y * self.words_per_row + word] |= mask;
                self.active[y] = true;
            }
        } else {
            // The columns straddle two words (a row of more than 64 blocks).
            for &y in ys {
                for &x in xs {
                    self.mark(y, x);
                }
            }
        }
    }

    /// Force at node (x, y).
    pub fn get(&self, x: usize, y: usize) -> (f64, f64) {
        let c = self.grid.cell(x, y);
        (self.fx[c].to_f64(), self.fy[c].to_f64())
    }

    /// Whether row `y` may carry a force.
    pub fn row_active(&self, y: usize) -> bool {
        self.active[y]
    }

    /// Σ over all nodes (f64, fixed order): the total force on the fluid.
    pub fn total(&self) -> (f64, f64) {
        let sx = self.fx.iter().map(|v| v.to_f64()).sum();
        let sy = self.fy.iter().map(|v| v.to_f64()).sum();
        (sx, sy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `mask_marks` is true whenever a column of the range shares a block with a written
    /// column (never false where a force is), and false whenever no written column lies in
    /// the blocks it tests: checked against a written field, every range of 1, 2, 3, 4, 8 and
    /// 16 columns of a 256-column row (packs of 4, 8 and 16 lanes, aligned or not, and lengths
    /// that are no multiple of a block), and for the all-ones mask.
    #[test]
    fn the_pack_mask_marks_every_range_holding_a_written_column() {
        let nx = 256;
        let g = Grid { nx, ny: 1 };
        for written in [vec![0usize], vec![3], vec![4], vec![127, 128], vec![200, 201, 202, 255], vec![]] {
            let mut f = ForceField::<f64>::new(g);
            for &x in &written {
                f.add(x, 0, 1.0, 0.0);
            }
            let mask = f.row_mask(0).expect("one word for 256 columns");
            fn check<const LEN: usize>(mask: u64, written: &[usize], nx: usize) {
                for x0 in 0..=nx - LEN {
                    let b0 = x0 / BLOCK;
                    let reaches = written.iter().any(|&x| (b0..=(x0 + LEN - 1) / BLOCK).contains(&(x / BLOCK)));
                    let tested = written.iter().any(|&x| (b0..=b0 + (LEN + BLOCK - 2) / BLOCK).contains(&(x / BLOCK)));
                    let m = mask_marks::<LEN>(mask, x0);
                    assert!(!reaches || m, "columns {x0}+{LEN} hold a force, not marked ({written:?})");
                    assert!(tested || !m, "columns {x0}+{LEN} marked, no written column in the tested blocks");
                    assert!(mask_marks::<LEN>(u64::MAX, x0 + 1000), "the all-ones mask marks everything");
                }
            }
            check::<1>(mask, &written, nx);
            check::<2>(mask, &written, nx);
            check::<3>(mask, &written, nx);
            check::<4>(mask, &written, nx);
            check::<8>(mask, &written, nx);
            check::<16>(mask, &written, nx);
        }
        // Rows wider than 64 blocks have no one-word mask.
        assert_eq!(ForceField::<f64>::new(Grid { nx: 257, ny: 1 }).row_mask(0), None);
    }

    /// `clear` zeroes every node written since the last clear, whether by `add` or by
    /// `add_block`, also for stencils that wrap across the seam, on grids narrower than a
    /// stencil and on rows of more than one word of blocks, and leaves the rows inactive; before
    /// that, `written_runs` covers every written node with ascending, disjoint runs inside the row.
    #[test]
    fn clear_zeroes_every_written_node_and_the_runs_cover_them() {
        for nx in [3usize, 4, 12, 200, 521] {
            let g = Grid { nx, ny: 5 };
            let mut f = ForceField::<f64>::new(g);
            let w = [0.1, 0.4, 0.4, 0.1];
            for first in 0..nx {
                let xs: [usize; 4] = std::array::from_fn(|m| (first + m) % nx);
                f.add_block(&xs, &w, &[0, 1, 2, 3], &w, &[1.0, -2.0]);
                f.add((first + 5) % nx, 4, 0.5, 0.25);
                assert!((0..5).all(|y| f.row_active(y)));
                for y in 0..5 {
                    let mut covered = vec![false; nx];
                    let mut end = 0;
                    f.written_runs(y, |a, len| {
                        assert!(len > 0 && a >= end && a + len <= nx, "run {a}+{len} after {end} in a row of {nx}");
                        end = a + len;
                        covered[a..a + len].fill(true);
                    });
                    for x in 0..nx {
                        let written = f.fx[g.cell(x, y)] != 0.0 || f.fy[g.cell(x, y)] != 0.0;
                        assert!(!written || covered[x], "nx {nx}, first {first}: ({x}, {y}) written, not in a run");
                    }
                }
                f.clear();
                assert!(f.fx.iter().chain(&f.fy).all(|v| *v == 0.0), "nx {nx}, first column {first}");
                assert!((0..5).all(|y| !f.row_active(y)));
                let mut runs = 0;
                (0..5).for_each(|y| f.written_runs(y, |_, _| runs += 1));
                assert_eq!(runs, 0, "a cleared field has no written runs");
            }
        }
    }
}
