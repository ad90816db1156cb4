//! The grid, the population buffers, and the ONE index function.
//!
//! Layout ("row-blocked SoA"): the populations of row y are 9 contiguous runs of `nx` values,
//! one per direction, `idx(q, x, y) = (y·9 + q)·nx + x`. A row of the output is then one
//! contiguous chunk of `9·nx` values, so rows can be handed to threads as disjoint slices, and
//! the inner loop over x reads and writes unit-stride runs for every direction (vectorisable).
//! Scalar fields (flags, forces, velocities) are `cell(x, y) = y·nx + x`.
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
        assert_eq!(g.wrap_x(-1), 4);
        assert_eq!(g.wrap_x(5), 0);
    }
}
