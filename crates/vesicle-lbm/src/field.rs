//! The grid, the population buffers, and the ONE index function.
//!
//! Layout ("row-blocked SoA"): the populations of row y are 9 contiguous runs of `nx` values,
//! one per direction, `idx(q, x, y) = (y·9 + q)·nx + x`. A row of the output is then one
//! contiguous chunk of `9·nx` values, so rows can be handed to threads as disjoint slices, and
//! the inner loop over x reads and writes unit-stride runs for every direction (vectorisable).
//! Scalar fields (flags, forces, velocities) are `cell(x, y) = y·nx + x`.
//!
//! The one-thread sweep keeps the rows in rotating slots (`RowRing`): row y then lives in
//! slot `ring.slot(y)`, indexed by `idx_in_slot`; `idx` is the canonical layout (slot y).
//!
//! Nothing else in the crate does index arithmetic on these buffers.
use crate::lattice::d2q9::Q;
use std::ops::Range;

/// Size of the fluid lattice: `nx` columns (periodic) × `ny` fluid rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// Number of nodes along x (periodic direction).
    pub nx: usize,
    /// Number of fluid rows along y (between the walls, or periodic).
    pub ny: usize,
}

impl Grid {
    /// Number of lattice nodes.
    #[inline]
    pub const fn cells(&self) -> usize {
        self.nx * self.ny
    }

    /// Index of population `q` at node (x, y).
    #[inline(always)]
    pub const fn idx(&self, q: usize, x: usize, y: usize) -> usize {
        (y * Q + q) * self.nx + x
    }

    /// Index of node (x, y) in a scalar field.
    #[inline(always)]
    pub const fn cell(&self, x: usize, y: usize) -> usize {
        y * self.nx + x
    }

    /// The run of direction `q` in row `y` (length `nx`).
    #[inline(always)]
    pub const fn run(&self, q: usize, y: usize) -> Range<usize> {
        let s = self.idx(q, 0, y);
        s..s + self.nx
    }

    /// The populations of one row (all 9 runs), length `9·nx`.
    #[inline(always)]
    pub const fn row_len(&self) -> usize {
        Q * self.nx
    }

    /// Length of a population buffer.
    #[inline]
    pub const fn populations_len(&self) -> usize {
        Q * self.cells()
    }

    /// Index of population `q` at column `x` of the row stored in slot `slot` of a buffer
    /// whose rows rotate (`RowRing`).
    #[inline(always)]
    pub const fn idx_in_slot(&self, q: usize, x: usize, slot: usize) -> usize {
        (slot * Q + q) * self.nx + x
    }

    /// x wrapped periodically into 0..nx.
    #[inline(always)]
    pub fn wrap_x(&self, x: i64) -> usize {
        x.rem_euclid(self.nx as i64) as usize
    }

    /// x wrapped into 0..nx for x in −nx..2·nx (one period off at most): a compare instead of
    /// the integer division of `wrap_x`, for the kernel's edge columns.
    #[inline(always)]
    pub fn wrap_x_near(&self, x: i64) -> usize {
        let n = self.nx as i64;
        (if x < 0 {
            x + n
        } else if x >= n {
            x - n
        } else {
            x
        }) as usize
    }
}

/// Where the rows of a population buffer are stored: row y in slot (y + shift) mod `slots`,
/// with `slots` = ny + 2. The two spare slots let the one-buffer sweep (`fluid::sweep_in_place`)
/// write the new row y into the slot of the old row y − 2, which no row still to be swept reads
/// (a row pulls from the rows y − 1, y, y + 1), and not over its own old values, which the next
/// row still reads. So the sweep copies no rows; after it every row has moved down two slots
/// (`advance`). The two-buffer sweep keeps the rows in place (`shift = 0`, rows 0 … ny − 1 in
/// slots 0 … ny − 1), the canonical layout of `Grid::idx`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowRing {
    /// Row slots in the buffer (ny + `SPARE`).
    pub slots: usize,
    /// The slot of row 0.
    pub shift: usize,
}

impl RowRing {
    /// Slots beyond the grid's rows.
    pub const SPARE: usize = 2;

    /// The canonical layout of `grid` (row y in slot y) with the spare slots after the rows.
    pub const fn new(grid: &Grid) -> Self {
        RowRing { slots: grid.ny + Self::SPARE, shift: 0 }
    }

    /// Length of a population buffer with these slots.
    pub const fn buffer_len(&self, grid: &Grid) -> usize {
        self.slots * grid.row_len()
    }

    /// The slot holding row `y` (0 ≤ y < ny).
    #[inline(always)]
    pub const fn slot(&self, y: usize) -> usize {
        let s = y + self.shift;
        if s >= self.slots {
            s - self.slots
        } else {
            s
        }
    }

    /// The slot the one-buffer sweep writes the new row `y` into: that of the old row y − 2
    /// (a spare slot for rows 0 and 1).
    #[inline(always)]
    pub const fn slot_of_new(&self, y: usize) -> usize {
        (y + self.shift + self.slots - Self::SPARE) % self.slots
    }

    /// After a one-buffer sweep: the new row y is in `slot_of_new(y)`.
    pub fn advance(&mut self) {
        self.shift = (self.shift + self.slots - Self::SPARE) % self.slots;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_function_is_a_bijection_onto_the_buffer() {
        let g = Grid { nx: 5, ny: 3 };
        let mut seen = vec![false; g.populations_len()];
        for y in 0..g.ny {
            for q in 0..Q {
                for x in 0..g.nx {
                    let i = g.idx(q, x, y);
                    assert!(!seen[i]);
                    seen[i] = true;
                    assert!(g.run(q, y).contains(&i));
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(g.idx_in_slot(4, 3, 2), g.idx(4, 3, 2));
        assert_eq!(g.wrap_x(-1), 4);
        assert_eq!(g.wrap_x(5), 0);
    }

    /// Each sweep moves every row two slots down the ring, the new row y landing in the slot
    /// of the old row y − 2; after `slots` sweeps with ny = 3 (5 slots, an odd count) each row
    /// has been in every slot, and the rows always occupy distinct slots.
    #[test]
    fn the_row_ring_moves_each_new_row_into_the_slot_of_the_row_two_below() {
        let g = Grid { nx: 4, ny: 3 };
        let mut ring = RowRing::new(&g);
        assert_eq!((ring.slots, ring.buffer_len(&g)), (5, 5 * 9 * 4));
        let mut visited = vec![vec![false; ring.slots]; g.ny];
        for _ in 0..ring.slots {
            let before: Vec<usize> = (0..g.ny).map(|y| ring.slot(y)).collect();
            for y in 0..g.ny {
                let new = ring.slot_of_new(y);
                if y >= 2 {
                    assert_eq!(new, before[y - 2]);
                } else {
                    assert!(!before.contains(&new), "rows 0 and 1 go to the spare slots");
                }
            }
            let news: Vec<usize> = (0..g.ny).map(|y| ring.slot_of_new(y)).collect();
            ring.advance();
            assert_eq!(news, (0..g.ny).map(|y| ring.slot(y)).collect::<Vec<_>>());
            let mut sorted = news.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), g.ny);
            for (y, s) in news.iter().enumerate() {
                visited[y][*s] = true;
            }
        }
        assert_eq!(ring, RowRing::new(&g), "back to the start after `slots` sweeps");
        assert!(visited.iter().all(|v| v.iter().all(|&b| b)));
    }
}
