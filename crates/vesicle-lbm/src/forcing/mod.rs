//! Body forces on the fluid: Guo's scheme (`guo`) and the per-node force field the immersed
//! boundary spreads into (`ForceField`).
pub mod guo;

use crate::field::Grid;
use crate::precision::Real;

/// A per-node force density (force per cell, lattice units), with a per-row activity mask so
/// that rows without force take the force-free kernel, and per row the columns written, so that
/// clearing touches only those (a vesicle's stencils reach a quarter of a row at R0 = 20 in a
/// 200-wide box; clearing whole rows was 1.35 % of a coupled f64 step, perf, ninth session).
#[derive(Debug, Clone)]
pub struct ForceField<T> {
    /// x component, indexed by `Grid::cell`.
    pub(crate) fx: Vec<T>,
    /// y component, indexed by `Grid::cell`.
    pub(crate) fy: Vec<T>,
    /// Whether any node of the row may carry a force.
    pub(crate) active: Vec<bool>,
    /// Per row, the first and last column written since the last `clear` (meaningful where
    /// `active`).
    cols: Vec<(usize, usize)>,
    grid: Grid,
}

impl<T: Real> ForceField<T> {
    /// An all-zero field.
    pub fn new(grid: Grid) -> Self {
        ForceField {
            fx: vec![T::ZERO; grid.cells()],
            fy: vec![T::ZERO; grid.cells()],
            active: vec![false; grid.ny],
            cols: vec![(usize::MAX, 0); grid.ny],
            grid,
        }
    }

    /// Zeroes the columns that were written, row by row (no allocation).
    pub fn clear(&mut self) {
        for y in 0..self.grid.ny {
            if self.active[y] {
                let (lo, hi) = self.cols[y];
                let cells = self.grid.cell(lo, y)..self.grid.cell(hi, y) + 1;
                self.fx[cells.clone()].fill(T::ZERO);
                self.fy[cells].fill(T::ZERO);
                self.active[y] = false;
                self.cols[y] = (usize::MAX, 0);
            }
        }
    }

    /// Records that columns lo ..= hi of row y are written.
    #[inline(always)]
    fn mark(&mut self, y: usize, lo: usize, hi: usize) {
        let c = &mut self.cols[y];
        *c = (c.0.min(lo), c.1.max(hi));
        self.active[y] = true;
    }

    /// Adds a force to node (x, y) and marks its row active.
    #[inline]
    pub fn add(&mut self, x: usize, y: usize, fx: f64, fy: f64) {
        let c = self.grid.cell(x, y);
        self.fx[c] += T::from_f64(fx);
        self.fy[c] += T::from_f64(fy);
        self.mark(y, x, x);
    }

    /// What sixteen [`add`](Self::add) calls do for a node with a full 4 × 4 stencil (columns
    /// `xs`, rows `ys`, 1D weights `wx`, `wy`, node force `f`), in the same order and with the
    /// same products, so the same bits; the index checks are made once per node instead of
    /// per cell (the spreading of `ibm::spread::spread_keep`, docs/performance.md).
    #[inline]
    pub(crate) fn add_block(&mut self, xs: &[usize; 4], wx: &[f64; 4], ys: &[usize; 4], wy: &[f64; 4], f: &[f64; 2]) {
        let nx = self.grid.nx;
        assert!(xs.iter().all(|&x| x < nx));
        // The columns' range: a stencil across the seam (…, nx − 1, 0, …) spans the whole row.
        let lo = xs.iter().copied().fold(usize::MAX, usize::min);
        let hi = xs.iter().copied().fold(0, usize::max);
        for b in 0..4 {
            let y = ys[b];
            let row = y * nx;
            let (rx, ry) = (&mut self.fx[row..row + nx], &mut self.fy[row..row + nx]);
            for a in 0..4 {
                let w = wx[a] * wy[b];
                rx[xs[a]] += T::from_f64(w * f[0]);
                ry[xs[a]] += T::from_f64(w * f[1]);
            }
            self.mark(y, lo, hi);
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

    /// `clear` zeroes every node written since the last clear, whether by `add` or by
    /// `add_block`, also for stencils that wrap across the seam and on grids narrower than a
    /// stencil, and leaves the rows inactive.
    #[test]
    fn clear_zeroes_every_written_node() {
        for nx in [3usize, 4, 12] {
            let g = Grid { nx, ny: 5 };
            let mut f = ForceField::<f64>::new(g);
            let w = [0.1, 0.4, 0.4, 0.1];
            for first in 0..nx {
                let xs: [usize; 4] = std::array::from_fn(|m| (first + m) % nx);
                f.add_block(&xs, &w, &[0, 1, 2, 3], &w, &[1.0, -2.0]);
                f.add((first + 5) % nx, 4, 0.5, 0.25);
                assert!((0..5).all(|y| f.row_active(y)));
                f.clear();
                assert!(f.fx.iter().chain(&f.fy).all(|v| *v == 0.0), "nx {nx}, first column {first}");
                assert!((0..5).all(|y| !f.row_active(y)));
            }
        }
    }
}
