//! The grid, the population buffers, and the ONE place that does index arithmetic on them.
//!
//! Two layouts of the populations:
//! - the canonical one, `Grid::idx(q, x, y) = (y·9 + q)·nx + x`: row y is 9 runs of `nx`
//!   values, one per direction (checkpoints and `Fluid::populations` use it);
//! - the buffer's ("direction planes"), `RowRing::idx`: one plane per direction q, holding that
//!   direction's run of every row slot after the other, `q·plane + slot·nx + x`, the planes
//!   `RowRing::plane` values apart (a little more than slots·nx, `plane_pad`). Direction q's
//!   runs of consecutive rows are then contiguous, so that each of the 18 runs a row sweep
//!   reads and writes continues where the previous row's ended: the hardware prefetcher
//!   follows 18 streams through the whole sweep instead of starting 18 new ones of `nx`
//!   values per row. Measured in one process against the canonical layout (`benches/ab/ab.sh
//!   0b479bf`, Zen 4, eighteenth session, docs/performance.md), with the padded planes: the 200²
//!   f64 TRT box 1.06×, f32 1.03×, the 300² f64 box 1.11×, the coupled f64 step at Λ = 8 1.08×,
//!   the paper-size f32 run 1.04×; the 1000² f64 box, which streams from DRAM, 0.97×.
//!
//! Either way the inner loop over x reads and writes unit-stride runs for every direction
//! (vectorisable). Scalar fields (flags, forces, velocities) are `cell(x, y) = y·nx + x`.
//!
//! The one-thread sweep keeps the rows in rotating slots (`RowRing`): row y then lives in
//! slot `ring.slot(y)`; the two-buffer sweep keeps row y in slot y.
//!
//! Nothing else in the crate does index arithmetic on these buffers.
use crate::lattice::d2q9::{CX, CY, Q};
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

    /// Index of population `q` at node (x, y) in the canonical layout.
    #[inline(always)]
    pub const fn idx(&self, q: usize, x: usize, y: usize) -> usize {
        (y * Q + q) * self.nx + x
    }

    /// Index of node (x, y) in a scalar field.
    #[inline(always)]
    pub const fn cell(&self, x: usize, y: usize) -> usize {
        y * self.nx + x
    }

    /// The run of direction `q` in row `y` of the canonical layout (length `nx`).
    #[inline(always)]
    pub const fn run(&self, q: usize, y: usize) -> Range<usize> {
        let s = self.idx(q, 0, y);
        s..s + self.nx
    }

    /// The populations of one row in the canonical layout (all 9 runs), length `9·nx`.
    #[inline(always)]
    pub const fn row_len(&self) -> usize {
        Q * self.nx
    }

    /// Length of the populations in the canonical layout.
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

/// Where the rows of a population buffer are stored: row y in slot (y + shift) mod `slots`,
/// with `slots` = ny + 2. The two spare slots let the one-buffer sweep (`fluid::sweep_in_place`)
/// write the new row y into the slot of the old row y − 2, which no row still to be swept reads
/// (a row pulls from the rows y − 1, y, y + 1), and not over its own old values, which the next
/// row still reads. So the sweep copies no rows; after it every row has moved down two slots
/// (`advance`). The two-buffer sweep keeps the rows in place (`shift = 0`, rows 0 … ny − 1 in
/// slots 0 … ny − 1). The slots are laid out in direction planes (module doc, `idx`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowRing {
    /// Row slots in the buffer (ny + `SPARE`).
    pub slots: usize,
    /// The slot of row 0.
    pub shift: usize,
    /// Values from one direction's plane to the next: slots·nx and the `plane_pad`.
    pub plane: usize,
}

impl RowRing {
    /// Slots beyond the grid's rows.
    pub const SPARE: usize = 2;

    /// Row y in slot y, the spare slots after the rows, for populations of `value_bytes`
    /// bytes each.
    pub fn new(grid: &Grid, value_bytes: usize) -> Self {
        let slots = grid.ny + Self::SPARE;
        RowRing { slots, shift: 0, plane: slots * grid.nx + plane_pad(grid.nx, slots, value_bytes) }
    }

    /// Length of a population buffer with these slots.
    pub const fn buffer_len(&self) -> usize {
        Q * self.plane
    }

    /// Index of population `q` at column `x` of the row stored in slot `slot`.
    #[inline(always)]
    pub const fn idx(&self, grid: &Grid, q: usize, x: usize, slot: usize) -> usize {
        q * self.plane + slot * grid.nx + x
    }

    /// The run of direction `q` in slot `slot` (length `nx`).
    #[inline(always)]
    pub const fn run(&self, grid: &Grid, q: usize, slot: usize) -> Range<usize> {
        let s = self.idx(grid, q, 0, slot);
        s..s + grid.nx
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

/// The values added after each direction plane (`RowRing::plane`), a whole number of 64-byte
/// lines: the fewest that put the planes at least 512 bytes away from a multiple of 4 KiB
/// apart, with no more than 3 of a row sweep's 18 streams at the same offset within 4 KiB.
///
/// Why: an L1 set is picked by the address bits 6 … 11 (8 ways), and a load is checked against
/// the older stores on those bits (4K aliasing). With planes a multiple of 4 KiB apart (slots·nx
/// a multiple of 512 f64 values, as for nx = 256 and ny = 156), every stream of a row sweep falls
/// on the same sets: in one process the 256 × 156 f64 box ran 1.68× and the 1000² f64 box 1.17×
/// faster with the pad than without, the 200² f64 box 1.06× (its planes 384 bytes short of a
/// multiple of 4 KiB); the 200² f32 box, whose planes are 1856 bytes off already, takes no
/// pad (with one of 1 KiB it ran 0.98×; eighteenth session, docs/performance.md). The sweep
/// streams: for direction q, its source run in slot d + 2 − c_y (from the destination slot d,
/// `fluid::sweep_in_place`) at x − c_x, and its destination run in slot d.
pub fn plane_pad(nx: usize, slots: usize, value_bytes: usize) -> usize {
    const PAGE: usize = 4096;
    const LINE: usize = 64;
    let per_line = (LINE / value_bytes).max(1);
    let good = |pad: usize, spread: bool| {
        let plane = (slots * nx + pad) * value_bytes;
        if !(512..=PAGE - 512).contains(&(plane % PAGE)) {
            return false;
        }
        if !spread {
            return true;
        }
        // Byte offsets from the destination slot's start in plane 0.
        let (plane, row, value) = (plane as i64, (nx * value_bytes) as i64, value_bytes as i64);
        let mut lines = [0u8; PAGE / LINE];
        for q in 0..Q {
            let dst = q as i64 * plane;
            let src = dst + (2 - CY[q] as i64) * row - CX[q] as i64 * value;
            for a in [src, dst] {
                lines[a.rem_euclid(PAGE as i64) as usize / LINE] += 1;
            }
        }
        lines.iter().all(|&n| n <= 3)
    };
    // The whole 4 KiB in line steps, so the first condition is always met; the second may not
    // be in small grids.
    let pads = || (0..PAGE / LINE).map(|k| k * per_line);
    pads().find(|&pad| good(pad, true)).or_else(|| pads().find(|&pad| good(pad, false))).unwrap_or(0)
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

    /// The buffer layout is a bijection of (q, slot, x) onto distinct values of the buffer,
    /// each run inside its direction's plane.
    #[test]
    fn the_slot_runs_of_every_direction_lie_apart_in_their_planes() {
        for (g, bytes) in [(Grid { nx: 5, ny: 3 }, 8), (Grid { nx: 256, ny: 6 }, 8), (Grid { nx: 200, ny: 4 }, 4)] {
            let ring = RowRing::new(&g, bytes);
            let mut seen = vec![false; ring.buffer_len()];
            for q in 0..Q {
                for slot in 0..ring.slots {
                    let run = ring.run(&g, q, slot);
                    assert!(run.start >= q * ring.plane && run.end <= (q + 1) * ring.plane);
                    for x in 0..g.nx {
                        let i = ring.idx(&g, q, x, slot);
                        assert!(run.contains(&i) && !seen[i]);
                        seen[i] = true;
                    }
                }
            }
            assert_eq!(seen.iter().filter(|&&s| s).count(), Q * ring.slots * g.nx);
        }
    }

    /// The planes never lie within 512 bytes of a multiple of 4 KiB apart, for any width (the
    /// 4K aliasing of `plane_pad`), and the pad is less than 4 KiB. The values for the cases
    /// measured (eighteenth session): 200² f64 112 (planes 512 bytes past a multiple of
    /// 4 KiB), 200² f32 none, 256 × 156 f64 72.
    #[test]
    fn the_direction_planes_are_padded_away_from_4k_multiples() {
        for bytes in [4, 8] {
            for nx in 1..=600 {
                for slots in [3, 4, 12, 102, 158, 202] {
                    let pad = plane_pad(nx, slots, bytes);
                    let off = (slots * nx + pad) * bytes % 4096;
                    assert!((512..=3584).contains(&off), "nx {nx} slots {slots} {bytes} bytes: {off}");
                    assert!(pad * bytes < 4096 && (pad * bytes).is_multiple_of(64));
                }
            }
        }
        assert_eq!(plane_pad(200, 202, 8), 112);
        assert_eq!(plane_pad(200, 202, 4), 0);
        assert_eq!(plane_pad(256, 158, 8), 72);
    }

    /// Each sweep moves every row two slots down the ring, the new row y landing in the slot
    /// of the old row y − 2; after `slots` sweeps with ny = 3 (5 slots, an odd count) each row
    /// has been in every slot, and the rows always occupy distinct slots.
    #[test]
    fn the_row_ring_moves_each_new_row_into_the_slot_of_the_row_two_below() {
        let g = Grid { nx: 4, ny: 3 };
        let mut ring = RowRing::new(&g, 8);
        assert_eq!(ring.slots, 5);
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
        assert_eq!(ring, RowRing::new(&g, 8), "back to the start after `slots` sweeps");
        assert!(visited.iter().all(|v| v.iter().all(|&b| b)));
    }
}
