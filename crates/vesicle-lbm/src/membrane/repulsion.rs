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

/// Minimal-image x separation.
#[inline]
fn wrap_dx(dx: f64, lx: f64) -> f64 {
    dx - lx * (dx / lx).round()
}

/// Whether the bounding boxes of two membranes (periodic in x) come within `margin`.
fn boxes_near(a: &[f64; 4], b: &[f64; 4], lx: f64, margin: f64) -> bool {
    let (ca, cb) = (0.5 * (a[0] + a[1]), 0.5 * (b[0] + b[1]));
    let (ha, hb) = (0.5 * (a[1] - a[0]), 0.5 * (b[1] - b[0]));
    let dx = wrap_dx(cb - ca, lx).abs();
    let y_near = a[2] - margin <= b[3] && b[2] - margin <= a[3];
    (dx <= ha + hb + margin || ha + hb + margin >= 0.5 * lx) && y_near
}

/// Adds the repulsion forces to every membrane's `force` (call after the internal forces).
pub fn apply(membranes: &mut [Membrane], rep: &Repulsion, dom: &Domain) {
    let nv = membranes.len();
    if rep.strength > 0.0 {
        for i in 0..nv {
            for j in i + 1..nv {
                let (bi, bj) = (membranes[i].bounds(), membranes[j].bounds());
                if !boxes_near(&bi, &bj, dom.lx, rep.cutoff) {
                    continue;
                }
                let (lo, hi) = membranes.split_at_mut(j);
                pair(&mut lo[i], &mut hi[0], rep, dom.lx);
            }
        }
    }
    if let (Some((bottom, top)), true) = (dom.walls, rep.wall_strength > 0.0) {
        for m in membranes.iter_mut() {
            let b = m.bounds();
            if b[2] - bottom >= rep.wall_cutoff && top - b[3] >= rep.wall_cutoff {
                continue;
            }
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

fn pair(a: &mut Membrane, b: &mut Membrane, rep: &Repulsion, lx: f64) {
    let rc2 = rep.cutoff * rep.cutoff;
    for (pa, fa) in a.pos.iter().zip(a.force.iter_mut()) {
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
