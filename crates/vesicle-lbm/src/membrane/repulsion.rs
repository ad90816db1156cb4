//! Short-range repulsion between nodes of different vesicles and from the walls
//! (numerics.md §7.4: nothing in the immersed boundary keeps membranes apart).
//!
//! Form: a node pair at distance d < r_c pushes apart with |F| = ε (1 − d/r_c)², the gradient
//! of U(d) = ε r_c (1 − d/r_c)³/3. Force and its derivative vanish at the cut-off (C¹), it is
//! bounded at contact (no 1/d stiffness for the explicit integrator), and equal and opposite,
//! so the total force over all vesicles stays zero. A wall acts on a node at distance d from
//! the wall plane (y = −½ or ny − ½) the same way with its own ε_w, r_w (an external force).
//! Strength and cut-off come from the parameters (params.rs); vesicle pairs whose bounding boxes
//! are farther apart than r_c are skipped, so the cost is zero when nothing is near.
use super::Membrane;
use serde::{Deserialize, Serialize};

/// Repulsion parameters (lattice units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Repulsion {
    /// ε: force at contact between two nodes of different vesicles.
    pub strength: f64,
    /// r_c: cut-off distance between nodes.
    pub cutoff: f64,
    /// ε_w: force at contact with a wall.
    pub wall_strength: f64,
    /// r_w: cut-off distance from a wall plane.
    pub wall_cutoff: f64,
}

/// Domain facts the repulsion needs: the periodic length in x and the wall planes (if any).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Periodic length along x.
    pub lx: f64,
    /// (bottom, top) wall planes, or None in a periodic box.
    pub walls: Option<(f64, f64)>,
}

#[inline]
fn magnitude(d: f64, eps: f64, rc: f64) -> f64 {
    let s = 1.0 - d / rc;
    eps * s * s
}

#[inline]
fn potential(d: f64, eps: f64, rc: f64) -> f64 {
    // Beyond contact (d < 0: a node past a wall plane) the force stays ε, so U is linear there.
    let s = 1.0 - d.max(0.0) / rc;
    eps * rc * s * s * s / 3.0 + eps * (-d).max(0.0)
}

/// Minimal-image x separation, dx − lx·round(dx/lx).
///
/// The cases |dx/lx| < 1.5 (round = 0 or ±1) are branches giving the same value: a portable
/// x86-64 build has no rounding instruction and calls libm's `round`, which was 8 % of a
/// crowded step (12 vesicles at φ = 30 %).
#[inline]
fn wrap_dx(dx: f64, lx: f64) -> f64 {
    let r = dx / lx;
    if r.abs() < 0.5 {
        dx
    } else if (0.5..1.5).contains(&r) {
        dx - lx
    } else if r <= -0.5 && r > -1.5 {
        dx + lx
    } else {
        dx - lx * r.round()
    }
}

/// Whether the bounding boxes of two membranes (periodic in x) come within `margin`.
fn boxes_near(a: &[f64; 4], b: &[f64; 4], lx: f64, margin: f64) -> bool {
    let (ca, cb) = (0.5 * (a[0] + a[1]), 0.5 * (b[0] + b[1]));
    let (ha, hb) = (0.5 * (a[1] - a[0]), 0.5 * (b[1] - b[0]));
    let dx = wrap_dx(cb - ca, lx).abs();
    let y_near = a[2] - margin <= b[3] && b[2] - margin <= a[3];
    (dx <= ha + hb + margin || ha + hb + margin >= 0.5 * lx) && y_near
}

/// Vesicles whose bounding boxes `apply` keeps on the stack (more fall back to recomputing
/// them per pair).
const BOUNDS_ON_STACK: usize = 64;

/// Adds the repulsion forces to every membrane's `force` (call after the internal forces).
///
/// Each box is computed once (not once per pair: O(N²) passes over the nodes were 7 % of a
/// crowded step), and in a near pair only the nodes of the first membrane within r_c of the
/// second's box look at its nodes. The pairs that interact, and the order in which their
/// forces are added, are those of [`apply_reference`], so the forces are the same to the bit
/// (`tests::the_culled_repulsion_equals_the_all_pairs_reference_bit_for_bit`).
pub fn apply(membranes: &mut [Membrane], rep: &Repulsion, dom: &Domain) {
    let nv = membranes.len();
    // The boxes serve the pairs and the walls: computed once for both (a box costs a pass
    // over the nodes; with one vesicle two such passes were most of this function's time).
    let mut stack = [[0.0; 4]; BOUNDS_ON_STACK];
    let kept = nv <= BOUNDS_ON_STACK;
    if kept {
        for (b, m) in stack.iter_mut().zip(membranes.iter()) {
            *b = m.bounds();
        }
    }
    let bounds = |ms: &[Membrane], i: usize| if kept { stack[i] } else { ms[i].bounds() };
    if rep.strength > 0.0 {
        for i in 0..nv {
            let bi = bounds(membranes, i);
            for j in i + 1..nv {
                let bj = bounds(membranes, j);
                if !boxes_near(&bi, &bj, dom.lx, rep.cutoff) {
                    continue;
                }
                let (lo, hi) = membranes.split_at_mut(j);
                pair(&mut lo[i], &mut hi[0], rep, dom.lx, Some(&bj));
            }
        }
    }
    // The pairs move no node: the boxes still hold.
    walls(membranes, rep, dom, bounds);
}

/// The all-pairs repulsion (every pair's boxes recomputed, every node against every node):
/// the reference `apply` is tested against.
pub fn apply_reference(membranes: &mut [Membrane], rep: &Repulsion, dom: &Domain) {
    let nv = membranes.len();
    if rep.strength > 0.0 {
        for i in 0..nv {
            for j in i + 1..nv {
                let (bi, bj) = (membranes[i].bounds(), membranes[j].bounds());
                if !boxes_near(&bi, &bj, dom.lx, rep.cutoff) {
                    continue;
                }
                let (lo, hi) = membranes.split_at_mut(j);
                pair(&mut lo[i], &mut hi[0], rep, dom.lx, None);
            }
        }
    }
    walls(membranes, rep, dom, |ms, i| ms[i].bounds());
}

/// The wall forces, for membranes whose box (`bounds(membranes, i)`) comes within the wall
/// cut-off of a wall.
fn walls(membranes: &mut [Membrane], rep: &Repulsion, dom: &Domain, bounds: impl Fn(&[Membrane], usize) -> [f64; 4]) {
    if let (Some((bottom, top)), true) = (dom.walls, rep.wall_strength > 0.0) {
        for i in 0..membranes.len() {
            let b = bounds(membranes, i);
            if b[2] - bottom >= rep.wall_cutoff && top - b[3] >= rep.wall_cutoff {
                continue;
            }
            let m = &mut membranes[i];
            for (p, f) in m.pos.iter().zip(m.force.iter_mut()) {
                let (db, dt) = (p[1] - bottom, top - p[1]);
                if db < rep.wall_cutoff {
                    f[1] += magnitude(db.max(0.0), rep.wall_strength, rep.wall_cutoff);
                }
                if dt < rep.wall_cutoff {
                    f[1] -= magnitude(dt.max(0.0), rep.wall_strength, rep.wall_cutoff);
                }
            }
        }
    }
}

/// The forces between the nodes of `a` and `b`. With `b_box`, a node of `a` whose distance
/// to that box is at least r_c skips b's nodes: each of them is then at least r_c away (the
/// periodic distance to b's box centre, less its half-width, bounds the distance to any of
/// its nodes from below), and the all-pairs loop would skip every one of them too. The test
/// keeps a margin of 1e-9·(1 + |x|) against rounding in the box's centre and half-width.
fn pair(a: &mut Membrane, b: &mut Membrane, rep: &Repulsion, lx: f64, b_box: Option<&[f64; 4]>) {
    let rc2 = rep.cutoff * rep.cutoff;
    // (centre x, half-width + r_c + margin, y low − r_c − margin, y high + r_c + margin).
    let cull = b_box.and_then(|bb| {
        let (c, h) = (0.5 * (bb[0] + bb[1]), 0.5 * (bb[1] - bb[0]));
        let margin = 1e-9 * (1.0 + bb[0].abs().max(bb[1].abs()).max(bb[2].abs()).max(bb[3].abs()));
        let reach = h + rep.cutoff + margin;
        // A box reaching half-way round the period has no useful x bound.
        (reach < 0.5 * lx).then_some((c, reach, bb[2] - rep.cutoff - margin, bb[3] + rep.cutoff + margin))
    });
    for (pa, fa) in a.pos.iter().zip(a.force.iter_mut()) {
        if let Some((c, reach, ylo, yhi)) = cull {
            if pa[1] <= ylo || pa[1] >= yhi || wrap_dx(pa[0] - c, lx).abs() >= reach {
                continue;
            }
        }
        for (pb, fb) in b.pos.iter().zip(b.force.iter_mut()) {
            let dx = wrap_dx(pa[0] - pb[0], lx);
            let dy = pa[1] - pb[1];
            let d2 = dx * dx + dy * dy;
            if d2 >= rc2 || d2 == 0.0 {
                continue;
            }
            let d = d2.sqrt();
            let s = magnitude(d, rep.strength, rep.cutoff) / d;
            fa[0] += s * dx;
            fa[1] += s * dy;
            fb[0] -= s * dx;
            fb[1] -= s * dy;
        }
    }
}

/// The repulsion energy (for tests: `apply` adds −∇ of this).
pub fn energy(membranes: &[Membrane], rep: &Repulsion, dom: &Domain) -> f64 {
    let mut e = 0.0;
    for i in 0..membranes.len() {
        for j in i + 1..membranes.len() {
            for pa in &membranes[i].pos {
                for pb in &membranes[j].pos {
                    let d = wrap_dx(pa[0] - pb[0], dom.lx).hypot(pa[1] - pb[1]);
                    if d < rep.cutoff {
                        e += potential(d, rep.strength, rep.cutoff);
                    }
                }
            }
        }
        if let Some((bottom, top)) = dom.walls {
            for p in &membranes[i].pos {
                for d in [p[1] - bottom, top - p[1]] {
                    if d < rep.wall_cutoff {
                        e += potential(d, rep.wall_strength, rep.wall_cutoff);
                    }
                }
            }
        }
    }
    e
}

/// Smallest distance between nodes of different vesicles (∞ with fewer than two), culled by
/// bounding boxes within `margin`: pairs farther apart than `margin` report ∞.
pub fn min_gap(membranes: &[Membrane], lx: f64, margin: f64) -> f64 {
    let mut g = f64::INFINITY;
    for i in 0..membranes.len() {
        for j in i + 1..membranes.len() {
            if !boxes_near(&membranes[i].bounds(), &membranes[j].bounds(), lx, margin) {
                continue;
            }
            for pa in &membranes[i].pos {
                for pb in &membranes[j].pos {
                    g = g.min(wrap_dx(pa[0] - pb[0], lx).hypot(pa[1] - pb[1]));
                }
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::super::shape::ellipse_nodes;
    use super::*;

    fn two_close_vesicles() -> Vec<Membrane> {
        // Two circles of R0 = 6 whose closest nodes are ~0.8 apart, across the periodic seam
        // (b sits at x = 3 − 12.8 + 40).
        let a = Membrane::from_nodes(ellipse_nodes(6.0, 1.0, 1.0, [3.0, 20.0], 0.2));
        let b = Membrane::from_nodes(ellipse_nodes(6.0, 1.0, 1.0, [3.0 - 12.8 + 40.0, 20.3], 1.0));
        vec![a, b]
    }

    const REP: Repulsion = Repulsion { strength: 1e-3, cutoff: 2.0, wall_strength: 2e-3, wall_cutoff: 2.5 };
    const DOM: Domain = Domain { lx: 40.0, walls: Some((-0.5, 39.5)) };

    #[test]
    fn repulsion_between_vesicles_is_equal_and_opposite() {
        let mut ms = two_close_vesicles();
        for m in ms.iter_mut() {
            m.force.iter_mut().for_each(|f| *f = [0.0; 2]);
        }
        apply(&mut ms, &REP, &Domain { lx: 40.0, walls: None });
        let total = |m: &Membrane| m.force.iter().fold([0.0, 0.0], |s, f| [s[0] + f[0], s[1] + f[1]]);
        let (ta, tb) = (total(&ms[0]), total(&ms[1]));
        assert!(ta[0].abs() > 1e-5, "the vesicles are close enough to repel: {ta:?}");
        // Pairwise ±F: the sums cancel to round-off of O(ε) terms.
        assert!((ta[0] + tb[0]).abs() < 1e-17 && (ta[1] + tb[1]).abs() < 1e-17);
        // They push apart: a (left of the seam, x ≈ 3) is pushed towards +x, b towards −x.
        assert!(ta[0] > 0.0 && tb[0] < 0.0);
    }

    #[test]
    fn repulsion_is_minus_the_gradient_of_its_energy() {
        let mut ms = two_close_vesicles();
        // Bring both near the bottom wall: lowest nodes at y ≈ 1.5, 2 from the plane y = −½.
        ms[0].pos.iter_mut().for_each(|p| p[1] -= 12.5);
        let zero = |ms: &mut Vec<Membrane>| ms.iter_mut().for_each(|m| m.force.iter_mut().for_each(|f| *f = [0.0; 2]));
        zero(&mut ms);
        ms[1].pos.iter_mut().for_each(|p| p[1] -= 12.5);
        apply(&mut ms, &REP, &DOM);
        let h = 1e-7;
        let mut worst: f64 = 0.0;
        let mut fmax: f64 = 0.0;
        for v in 0..2 {
            for k in 0..ms[v].len() {
                for d in 0..2 {
                    let mut p = ms.clone();
                    p[v].pos[k][d] += h;
                    let mut q = ms.clone();
                    q[v].pos[k][d] -= h;
                    let g = (energy(&p, &REP, &DOM) - energy(&q, &REP, &DOM)) / (2.0 * h);
                    worst = worst.max((ms[v].force[k][d] + g).abs());
                    fmax = fmax.max(ms[v].force[k][d].abs());
                }
            }
        }
        assert!(fmax > 1e-4, "wall and pair forces are active");
        // Central differences of a C² potential: O(h²) truncation, O(ε_mach U/h) cancellation.
        assert!(worst < 1e-7 * fmax, "max |F + ∇U| = {worst:e} (max F {fmax:e})");
    }

    /// A crowded, deterministic arrangement: `n` small ellipses on a jittered lattice in a
    /// 40-wide periodic box, some pressed together, some across the seam, and some with
    /// x shifted by ±lx or 2·lx (unwrapped coordinates, as vesicles that lapped the box).
    fn crowd(n: usize, r: f64) -> Vec<Membrane> {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let per_row = 6;
        (0..n)
            .map(|k| {
                let (i, j) = (k % per_row, k / per_row);
                let lap = [0.0, 40.0, -40.0, 80.0][k % 4];
                let c = [i as f64 * 40.0 / per_row as f64 + 1.5 * rnd() + lap, 3.0 + j as f64 * 2.1 * r + 0.8 * rnd()];
                Membrane::from_nodes(ellipse_nodes(r, 0.9, 1.0, c, 6.0 * rnd()))
            })
            .collect()
    }

    #[test]
    fn the_culled_repulsion_equals_the_all_pairs_reference_bit_for_bit() {
        let rep = Repulsion { strength: 1e-3, cutoff: 2.0, wall_strength: 2e-3, wall_cutoff: 2.5 };
        // 30 vesicles (boxes on the stack) and 70 (more than BOUNDS_ON_STACK: recomputed).
        for (n, r) in [(30, 3.2), (70, 1.6)] {
            let dom = Domain { lx: 40.0, walls: Some((-0.5, 3.0 + (n / 6) as f64 * 2.1 * r + 4.0)) };
            let mut fast = crowd(n, r);
            for m in fast.iter_mut() {
                m.force.iter_mut().for_each(|f| *f = [0.0; 2]);
            }
            let mut slow = fast.clone();
            apply(&mut fast, &rep, &dom);
            apply_reference(&mut slow, &rep, &dom);
            let (mut active, mut nodes) = (0, 0);
            for (a, b) in fast.iter().zip(&slow) {
                for (fa, fb) in a.force.iter().zip(&b.force) {
                    assert_eq!(fa[0].to_bits(), fb[0].to_bits());
                    assert_eq!(fa[1].to_bits(), fb[1].to_bits());
                    active += (fa[0] != 0.0 || fa[1] != 0.0) as usize;
                    nodes += 1;
                }
            }
            // The arrangement is crowded enough to test something: a good share of the nodes
            // feel a neighbour or a wall, and not all of them.
            assert!(active > nodes / 10 && active < nodes, "{active} of {nodes} nodes feel a force");
        }
    }

    #[test]
    fn the_branchy_minimal_image_equals_the_rounding_one() {
        let lx = 40.0;
        for k in -2000..=2000 {
            for dx in [k as f64 * 0.05, k as f64 * 0.05 + 1e-13, k as f64 * 0.05 - 1e-13, 20.0, -20.0, 60.0, -60.0] {
                let want = dx - lx * (dx / lx).round();
                assert_eq!(wrap_dx(dx, lx), want, "dx = {dx}");
            }
        }
    }

    #[test]
    fn repulsion_is_continuous_at_the_cutoff_and_zero_beyond() {
        let (eps, rc) = (1e-3, 2.0);
        assert_eq!(magnitude(rc, eps, rc), 0.0);
        for delta in [1e-2, 1e-4, 1e-6] {
            let f = magnitude(rc - delta, eps, rc);
            // F ≈ ε (δ/r_c)²: continuous with a vanishing slope (C¹).
            assert!((f - eps * (delta / rc).powi(2)).abs() < 1e-12 * eps);
            let slope = (magnitude(rc - delta, eps, rc) - magnitude(rc - 2.0 * delta, eps, rc)) / delta;
            assert!(slope.abs() < 4.0 * eps * delta / (rc * rc));
        }
        // Two single-node "membranes" just beyond the cut-off feel nothing.
        let mut ms = vec![Membrane::from_nodes(vec![[0.0, 10.0]]), Membrane::from_nodes(vec![[2.0 + 1e-12, 10.0]])];
        apply(&mut ms, &REP, &Domain { lx: 100.0, walls: None });
        assert_eq!(ms[0].force[0], [0.0, 0.0]);
    }
}
