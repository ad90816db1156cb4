//! Inside/outside flags by scanline even–odd fill, per vesicle, every step (numerics.md §3.2).
//!
//! A lattice node (i, j) is inside a polygon when a ray from it towards +x crosses the polygon
//! an odd number of times. Per row j, the crossings x of the edges with (y_a > j) ≠ (y_b > j)
//! (half-open rule: vertices exactly on the row are counted once) are sorted, and the nodes
//! with x_{2m} ≤ i < x_{2m+1} are flagged — the same answer as the crossing test, including
//! the measure-zero case of a node on an edge. Polygons are filled in unwrapped coordinates and
//! the column index wrapped (periodic x); flags are OR-ed over vesicles, so an overlap cannot
//! toggle parity. Cost O(edges + crossings · log crossings) per vesicle.
use crate::field::Grid;
use crate::membrane::Membrane;
use crate::rounding::ceil_i64;

/// Reusable state of the fill: the crossing buffer and the rows flagged last time (so clearing
/// touches only those rows).
#[derive(Debug, Clone, Default)]
pub struct FlagFiller {
    /// (row, x) of every crossing of one polygon.
    crossings: Vec<(usize, f64)>,
    rows: Option<(usize, usize)>,
}

impl FlagFiller {
    /// A filler with room for polygons of up to `max_nodes` nodes (more only costs one
    /// allocation the first time).
    pub fn new(max_nodes: usize) -> Self {
        FlagFiller { crossings: Vec::with_capacity(2 * max_nodes), rows: None }
    }

    /// Clears the previously flagged rows and flags the insides of `membranes`. Returns the
    /// number of flagged nodes (0 means the uniform-τ path can run).
    ///
    /// One pass over a polygon's edges collects the crossings of every row at once (an edge
    /// from y_a to y_b crosses the rows j with min ≤ j < max, which is the half-open rule
    /// (y_a > j) ≠ (y_b > j)); sorted by row and then x, they pair up row by row as before.
    /// That is O(edges + crossings·log) per vesicle where testing every edge against every
    /// row was O(edges × rows), 12 % of a crowded step.
    pub fn refill(&mut self, membranes: &[Membrane], grid: &Grid, inside: &mut [u8]) -> usize {
        if let Some((lo, hi)) = self.rows.take() {
            inside[grid.cell(0, lo)..grid.cell(0, hi) + grid.nx].fill(0);
        }
        let mut count = 0;
        let mut rows: Option<(usize, usize)> = None;
        let ny = grid.ny as i64;
        for m in membranes {
            let n = m.pos.len();
            self.crossings.clear();
            for k in 0..n {
                let (a, b) = (m.pos[k], m.pos[crate::membrane::next(k, n)]);
                let (lo, hi) = if a[1] < b[1] { (a[1], b[1]) } else { (b[1], a[1]) };
                let mut j = ceil_i64(lo).max(0);
                while j < ny && (j as f64) < hi {
                    let yj = j as f64;
                    if (a[1] > yj) != (b[1] > yj) {
                        self.crossings.push((j as usize, a[0] + (yj - a[1]) * (b[0] - a[0]) / (b[1] - a[1])));
                    }
                    j += 1;
                }
            }
            if self.crossings.is_empty() {
                continue;
            }
            self.crossings.sort_unstable_by(|p, q| p.0.cmp(&q.0).then(p.1.total_cmp(&q.1)));
            let (j0, j1) = (self.crossings[0].0, self.crossings[self.crossings.len() - 1].0);
            rows = Some(match rows {
                None => (j0, j1),
                Some((lo, hi)) => (lo.min(j0), hi.max(j1)),
            });
            let mut rest = &self.crossings[..];
            while let Some(&(j, _)) = rest.first() {
                let len = rest.iter().position(|c| c.0 != j).unwrap_or(rest.len());
                count += fill_row(&rest[..len], j, grid, inside);
                rest = &rest[len..];
            }
        }
        self.rows = rows;
        count
    }

    /// First and last row of the last refill's crossings (every flagged node lies in them).
    pub fn rows(&self) -> Option<(usize, usize)> {
        self.rows
    }
}

/// Flags the nodes between the crossings of row `j` taken in pairs (x_a ≤ i < x_b: i from
/// ⌈x_a⌉ to ⌈x_b⌉ − 1, wrapped in x), and returns how many were not flagged before.
fn fill_row(crossings: &[(usize, f64)], j: usize, grid: &Grid, inside: &mut [u8]) -> usize {
    let row = &mut inside[grid.cell(0, j)..grid.cell(0, j) + grid.nx];
    let nx = grid.nx as i64;
    let mut count = 0;
    for pair in crossings.chunks_exact(2) {
        let (mut i, i1) = (ceil_i64(pair[0].1), ceil_i64(pair[1].1));
        // In runs that do not cross the periodic seam.
        while i < i1 {
            let w = grid.wrap_x(i);
            let len = (i1 - i).min(nx - w as i64) as usize;
            let run = &mut row[w..w + len];
            count += run.iter().filter(|&&v| v == 0).count();
            run.fill(1);
            i += len as i64;
        }
    }
    count
}

/// Reference: the even–odd crossing test for one point against one polygon (brute force).
pub fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift) so the random polygons are reproducible.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn scanline_flags_equal_brute_force_point_in_polygon() {
        let grid = Grid { nx: 60, ny: 50 };
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut filler = FlagFiller::new(200);
        let mut inside = vec![0u8; grid.cells()];
        let mut tested = 0;
        for trial in 0..300 {
            let n = 40 + (rng.next() * 100.0) as usize;
            let mut ph: Vec<f64> = (0..n).map(|_| 2.0 * std::f64::consts::PI * rng.next()).collect();
            ph.sort_by(|a, b| a.total_cmp(b));
            let (phase, r0) = (rng.next() * 6.0, 8.0 + rng.next() * 12.0);
            // Centre anywhere in x (also across the seam, and unwrapped beyond it).
            let cx = -20.0 + rng.next() * 100.0;
            let cy = 22.0 + rng.next() * 6.0;
            let mut poly: Vec<[f64; 2]> = ph
                .iter()
                .map(|&p| {
                    let r = r0 * (1.0 + 0.25 * (2.0 * p + phase).cos() + 0.1 * (5.0 * p).sin());
                    [cx + r * p.cos(), cy + r * p.sin()]
                })
                .collect();
            // Degenerate cases: every 7th vertex snapped onto a lattice node (on a row and a column).
            for v in poly.iter_mut().step_by(7) {
                *v = [v[0].round(), v[1].round()];
            }
            let m = Membrane::from_nodes(poly.clone());
            filler.refill(std::slice::from_ref(&m), &grid, &mut inside);
            for j in 0..grid.ny {
                for i in 0..grid.nx {
                    // A node is inside if any periodic image of it is inside the polygon.
                    let expect = (-3..=3)
                        .any(|s: i64| point_in_polygon([i as f64 + (s * grid.nx as i64) as f64, j as f64], &poly));
                    assert_eq!(inside[grid.cell(i, j)] != 0, expect, "trial {trial}: node ({i}, {j})");
                    // The fluid runs the flagged kernel only on the rows the filler reports.
                    if expect {
                        let (lo, hi) = filler.rows().expect("a flagged node, so flagged rows");
                        assert!((lo..=hi).contains(&j), "trial {trial}: row {j} outside {lo}..={hi}");
                    }
                    tested += 1;
                }
            }
        }
        assert_eq!(tested, 300 * 3000);
    }

    #[test]
    fn flags_are_ored_over_vesicles_and_cleared_when_they_move() {
        let grid = Grid { nx: 40, ny: 40 };
        let sq = |x0: f64, y0: f64| {
            Membrane::from_nodes(vec![[x0, y0], [x0 + 10.0, y0], [x0 + 10.0, y0 + 10.0], [x0, y0 + 10.0]])
        };
        let mut filler = FlagFiller::new(8);
        let mut inside = vec![0u8; grid.cells()];
        // Overlapping squares: the overlap stays inside (global parity would clear it).
        let n = filler.refill(&[sq(5.2, 5.2), sq(10.2, 10.2)], &grid, &mut inside);
        assert_eq!(n, 100 + 100 - 25);
        assert_eq!(inside[grid.cell(12, 12)], 1);
        // Move far away: old flags are gone.
        let n = filler.refill(&[sq(25.2, 25.2)], &grid, &mut inside);
        assert_eq!(n, 100);
        assert_eq!(inside.iter().map(|&v| v as usize).sum::<usize>(), 100);
    }
}
