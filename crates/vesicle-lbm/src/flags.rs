//! Inside/outside flags by scanline even–odd fill, per vesicle, every step (numerics.md §3.2).
//!
//! A lattice node (i, j) is inside a polygon when a ray from it towards +x crosses the polygon
//! an odd number of times. Per row j, the crossings x of the edges with (y_a > j) ≠ (y_b > j)
//! (half-open rule: vertices exactly on the row are counted once) are sorted, and the nodes
//! with x_{2m} ≤ i < x_{2m+1} are flagged — the same answer as the crossing test, including
//! the measure-zero case of a node on an edge. Polygons are filled in unwrapped coordinates and
//! the column index wrapped (periodic x); flags are OR-ed over vesicles, so an overlap cannot
//! toggle parity. Cost O(edges + crossings) per vesicle (the crossings grouped by row, then
//! sorted within it).
use crate::field::Grid;
use crate::membrane::Membrane;
use crate::rounding::ceil_i64;

/// Reusable state of the fill: the crossing buffer and the rows flagged last time (so clearing
/// touches only those rows).
#[derive(Debug, Clone, Default)]
pub struct FlagFiller {
    /// (row, x) of every crossing of one polygon.
    crossings: Vec<(usize, f64)>,
    /// The same crossings grouped by row (`refill`), and per row of the grid the end of its
    /// group.
    by_row: Vec<(usize, f64)>,
    ends: Vec<usize>,
    rows: Option<(usize, usize)>,
    /// Per row of the grid, columns [lo, hi) holding every flag the last refill set in it
    /// ((nx, 0): none; the whole row where a run crossed the periodic seam).
    columns: Vec<(u32, u32)>,
}

impl FlagFiller {
    /// A filler with room for polygons of up to `max_nodes` nodes (more only costs one
    /// allocation the first time).
    pub fn new(max_nodes: usize) -> Self {
        FlagFiller {
            crossings: Vec::with_capacity(2 * max_nodes),
            by_row: Vec::with_capacity(2 * max_nodes),
            ends: Vec::new(),
            rows: None,
            columns: Vec::new(),
        }
    }

    /// Clears the previously flagged rows and flags the insides of `membranes`. Returns whether
    /// any node is flagged (if none, the uniform-τ path can run). It returned how many: the
    /// count, byte by byte, was a quarter of the refill (1.25–1.30 against 0.94–0.96 µs per
    /// step at R0 = 20, twenty-first session), and only "none" was ever used.
    ///
    /// One pass over a polygon's edges collects the crossings of every row at once (an edge
    /// from y_a to y_b crosses the rows j with min ≤ j < max, which is the half-open rule
    /// (y_a > j) ≠ (y_b > j)); grouped by row (a counting sort) and sorted by x within it,
    /// they pair up row by row. Testing every edge against every row was O(edges × rows),
    /// 12 % of a crowded step.
    pub fn refill(&mut self, membranes: &[Membrane], grid: &Grid, inside: &mut [u8]) -> bool {
        let none = (grid.nx as u32, 0);
        if self.columns.len() != grid.ny {
            self.columns = vec![none; grid.ny];
        }
        if let Some((lo, hi)) = self.rows.take() {
            inside[grid.cell(0, lo)..grid.cell(0, hi) + grid.nx].fill(0);
            self.columns[lo..=hi].fill(none);
        }
        let mut any = false;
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
            let (j0, j1) = self.crossings.iter().fold((usize::MAX, 0), |(lo, hi), c| (lo.min(c.0), hi.max(c.0)));
            rows = Some(match rows {
                None => (j0, j1),
                Some((lo, hi)) => (lo.min(j0), hi.max(j1)),
            });
            // Grouped by row (a counting sort: the rows span at most ny), then each row's few
            // crossings sorted by x: the order of sorting them all by (row, x), whose sort was
            // 0.6 of the refill's 2.2 µs per step at R0 = 20 in a profile. One refill of such
            // a vesicle in isolation: 2.03 → 1.90 µs (fourteenth session, docs/performance.md).
            let span = j1 - j0 + 1;
            if self.ends.len() < grid.ny + 1 {
                self.ends.resize(grid.ny + 1, 0);
            }
            let ends = &mut self.ends[..=span];
            ends.fill(0);
            for c in &self.crossings {
                ends[c.0 - j0 + 1] += 1;
            }
            for r in 0..span {
                ends[r + 1] += ends[r];
            }
            // ends[r] is now where row j0 + r's group starts; filling moves it to its end.
            self.by_row.clear();
            self.by_row.resize(self.crossings.len(), (0, 0.0));
            for &c in &self.crossings {
                let at = &mut ends[c.0 - j0];
                self.by_row[*at] = c;
                *at += 1;
            }
            let mut start = 0;
            for (r, &end) in ends[..span].iter().enumerate() {
                let group = &mut self.by_row[start..end];
                start = end;
                if group.is_empty() {
                    continue;
                }
                sort_by_x(group);
                any |= fill_row(group, j0 + r, grid, inside, &mut self.columns[j0 + r]);
            }
        }
        self.rows = rows;
        any
    }

    /// First and last row of the last refill's crossings (every flagged node lies in them).
    pub fn rows(&self) -> Option<(usize, usize)> {
        self.rows
    }

    /// Per row, the columns [lo, hi) that hold every flag of the last refill in that row
    /// ((nx, 0) where it set none; the whole row where a run crossed the periodic seam):
    /// the kernel's flagged collision runs only there (`Fluid::set_inside_rows`). Empty
    /// before the first refill.
    pub fn columns(&self) -> &[(u32, u32)] {
        &self.columns
    }
}

/// Sorts one row's crossings by x: insertion sort for the usual two or four, the library's
/// sort beyond.
fn sort_by_x(group: &mut [(usize, f64)]) {
    if group.len() > 16 {
        group.sort_unstable_by(|p, q| p.1.total_cmp(&q.1));
        return;
    }
    for i in 1..group.len() {
        let mut k = i;
        while k > 0 && group[k - 1].1.total_cmp(&group[k].1).is_gt() {
            group.swap(k - 1, k);
            k -= 1;
        }
    }
}

/// Flags the nodes between the crossings of row `j` taken in pairs (x_a ≤ i < x_b: i from
/// ⌈x_a⌉ to ⌈x_b⌉ − 1, wrapped in x), widens `columns` to hold them, and returns whether it
/// flagged any.
fn fill_row(crossings: &[(usize, f64)], j: usize, grid: &Grid, inside: &mut [u8], columns: &mut (u32, u32)) -> bool {
    let row = &mut inside[grid.cell(0, j)..grid.cell(0, j) + grid.nx];
    let nx = grid.nx as i64;
    let mut any = false;
    for pair in crossings.chunks_exact(2) {
        let (mut i, i1) = (ceil_i64(pair[0].1), ceil_i64(pair[1].1));
        // In runs that do not cross the periodic seam.
        while i < i1 {
            let w = grid.wrap_x(i);
            let len = (i1 - i).min(nx - w as i64) as usize;
            row[w..w + len].fill(1);
            *columns = (columns.0.min(w as u32), columns.1.max((w + len) as u32));
            any = true;
            i += len as i64;
        }
    }
    any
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

    // Reproducible random polygons.
    use crate::test_rng::Rng;

    #[test]
    fn scanline_flags_equal_brute_force_point_in_polygon() {
        let grid = Grid { nx: 60, ny: 50 };
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut filler = FlagFiller::new(200);
        let mut inside = vec![0u8; grid.cells()];
        let mut tested = 0;
        let mut wrapped = (0, 0);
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
                    // The fluid runs the flagged kernel only on the rows the filler reports,
                    // and the flagged collision only on the columns it reports for the row.
                    if expect {
                        let (lo, hi) = filler.rows().expect("a flagged node, so flagged rows");
                        assert!((lo..=hi).contains(&j), "trial {trial}: row {j} outside {lo}..={hi}");
                        let (a, b) = filler.columns()[j];
                        assert!(
                            (a as usize..b as usize).contains(&i),
                            "trial {trial}: ({i}, {j}) outside columns {a}..{b}"
                        );
                    }
                    tested += 1;
                }
                // The columns are the hull of the row's flags: they start and end on a flag,
                // or span the whole row where the flags cross the seam.
                let (a, b) = filler.columns()[j];
                let row = &inside[grid.cell(0, j)..grid.cell(0, j) + grid.nx];
                match row.iter().position(|&v| v != 0) {
                    None => assert_eq!((a, b), (grid.nx as u32, 0), "trial {trial}: row {j} has no flag"),
                    Some(first) if row[0] == 0 || row[grid.nx - 1] == 0 => {
                        let last = row.iter().rposition(|&v| v != 0).expect("a flag");
                        assert_eq!((a, b), (first as u32, last as u32 + 1), "trial {trial}: row {j}");
                        wrapped.0 += 1;
                    }
                    Some(_) => {
                        assert_eq!((a, b), (0, grid.nx as u32), "trial {trial}: row {j} crosses the seam");
                        wrapped.1 += 1;
                    }
                }
            }
        }
        assert_eq!(tested, 300 * 3000);
        assert!(wrapped.0 > 1000 && wrapped.1 > 100, "rows within the row and across the seam: {wrapped:?}");
    }

    /// A comb of 13 teeth: rows through the teeth cross it 26 times, more than the insertion
    /// sort of a row's crossings takes (`sort_by_x`); also shifted across the seam.
    #[test]
    fn flags_of_a_comb_with_many_crossings_per_row_equal_brute_force() {
        let grid = Grid { nx: 60, ny: 50 };
        let mut filler = FlagFiller::new(64);
        let mut inside = vec![0u8; grid.cells()];
        for shift in [0.0, 30.0] {
            let mut poly = vec![[2.3, 5.2], [57.7, 5.2]];
            for k in (0..13).rev() {
                let xr = 57.7 - 4.3 * (12 - k) as f64;
                let xl = xr - 2.1;
                if k < 12 {
                    poly.push([xr, 8.4]);
                }
                poly.push([xr, 40.6]);
                poly.push([xl, 40.6]);
                if k > 0 {
                    poly.push([xl, 8.4]);
                }
            }
            for v in poly.iter_mut() {
                v[0] += shift;
            }
            let row = 20.0;
            let crossings =
                (0..poly.len()).filter(|&k| (poly[k][1] > row) != (poly[(k + 1) % poly.len()][1] > row)).count();
            assert_eq!(crossings, 26);
            filler.refill(&[Membrane::from_nodes(poly.clone())], &grid, &mut inside);
            for j in 0..grid.ny {
                for i in 0..grid.nx {
                    let expect = (-1..=1)
                        .any(|s: i64| point_in_polygon([i as f64 + (s * grid.nx as i64) as f64, j as f64], &poly));
                    assert_eq!(inside[grid.cell(i, j)] != 0, expect, "shift {shift}: node ({i}, {j})");
                }
            }
        }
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
        assert!(filler.refill(&[sq(5.2, 5.2), sq(10.2, 10.2)], &grid, &mut inside));
        assert_eq!(inside.iter().map(|&v| v as usize).sum::<usize>(), 100 + 100 - 25);
        assert_eq!(inside[grid.cell(12, 12)], 1);
        // Move far away: old flags are gone.
        assert!(filler.refill(&[sq(25.2, 25.2)], &grid, &mut inside));
        assert_eq!(inside.iter().map(|&v| v as usize).sum::<usize>(), 100);
        // A square between two rows flags nothing, and says so (the uniform-τ path runs).
        assert!(!filler.refill(
            &[Membrane::from_nodes(vec![[5.2, 5.2], [9.7, 5.2], [9.7, 5.8], [5.2, 5.8]])],
            &grid,
            &mut inside
        ));
        assert_eq!(inside.iter().map(|&v| v as usize).sum::<usize>(), 0);
    }
}
