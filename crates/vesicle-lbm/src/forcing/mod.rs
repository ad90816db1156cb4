//! Body forces on the fluid: Guo's scheme (`guo`) and the per-node force field the immersed
//! boundary spreads into (`ForceField`).
pub mod guo;

use crate::field::Grid;
use crate::precision::Real;

/// A per-node force density (force per cell, lattice units), with a per-row activity mask so
/// that rows without force take the force-free kernel and clearing touches only used rows.
#[derive(Debug, Clone)]
pub struct ForceField<T> {
    /// x component, indexed by `Grid::cell`.
    pub(crate) fx: Vec<T>,
    /// y component, indexed by `Grid::cell`.
    pub(crate) fy: Vec<T>,
    /// Whether any node of the row may carry a force.
    pub(crate) active: Vec<bool>,
    grid: Grid,
}

impl<T: Real> ForceField<T> {
    /// An all-zero field.
    pub fn new(grid: Grid) -> Self {
        ForceField {
            fx: vec![T::ZERO; grid.cells()],
            fy: vec![T::ZERO; grid.cells()],
            active: vec![false; grid.ny],
            grid,
        }
    }

    /// Zeroes the rows that were used (no allocation).
    pub fn clear(&mut self) {
        let nx = self.grid.nx;
        for y in 0..self.grid.ny {
            if self.active[y] {
                let s = self.grid.cell(0, y);
                self.fx[s..s + nx].fill(T::ZERO);
                self.fy[s..s + nx].fill(T::ZERO);
                self.active[y] = false;
            }
        }
    }

    /// Adds a force to node (x, y) and marks its row active.
    #[inline]
    pub fn add(&mut self, x: usize, y: usize, fx: f64, fy: f64) {
        let c = self.grid.cell(x, y);
        self.fx[c] += T::from_f64(fx);
        self.fy[c] += T::from_f64(fy);
        self.active[y] = true;
    }

    /// What sixteen [`add`](Self::add) calls do for a node with a full 4 × 4 stencil (columns
    /// `xs`, rows `ys`, 1D weights `wx`, `wy`, node force `f`), in the same order and with the
    /// same products, so the same bits; the index checks are made once per node instead of
    /// per cell (the spreading of `ibm::spread::spread_keep`, docs/performance.md).
    #[inline]
    pub(crate) fn add_block(&mut self, xs: &[usize; 4], wx: &[f64; 4], ys: &[usize; 4], wy: &[f64; 4], f: &[f64; 2]) {
        let nx = self.grid.nx;
        assert!(xs.iter().all(|&x| x < nx));
        for b in 0..4 {
            let y = ys[b];
            let row = y * nx;
            let (rx, ry) = (&mut self.fx[row..row + nx], &mut self.fy[row..row + nx]);
            for a in 0..4 {
                let w = wx[a] * wy[b];
                rx[xs[a]] += T::from_f64(w * f[0]);
                ry[xs[a]] += T::from_f64(w * f[1]);
            }
            self.active[y] = true;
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
