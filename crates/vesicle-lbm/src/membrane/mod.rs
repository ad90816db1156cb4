//! Vesicle membranes: closed polygons of nodes, counter-clockwise, in lattice units.
//!
//! Node coordinates are stored unwrapped (a membrane crossing the periodic x boundary keeps
//! contiguous coordinates); they are wrapped only when indexing the lattice.
pub mod angle;
pub mod forces;
pub mod repulsion;
pub mod shape;

use serde::{Deserialize, Serialize};

/// Membrane moduli (lattice units): bending κ, local perimeter springs κ_P, area penalty κ_A.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mechanics {
    /// Bending rigidity κ: E_b = (κ/2) Σ c_k² l̄_k.
    pub kappa: f64,
    /// Local perimeter springs: E_P = Σ (κ_P/2)(l_j − l0_j)².
    pub kappa_p: f64,
    /// Area penalty: E_A = (κ_A/2)(A − A0)² (the study's force density κ_A (A − A0) n).
    pub kappa_a: f64,
}

/// One membrane: node positions, the forces it exerts on the fluid, node velocities, and its
/// rest state (segment rest lengths l0_j, area A0), plus scratch space for the force pass so
/// that the time step allocates nothing.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Membrane {
    /// Node positions (x, y), unwrapped.
    pub pos: Vec<[f64; 2]>,
    /// Force of each node on the fluid (internal + repulsion), set each step.
    pub force: Vec<[f64; 2]>,
    /// Velocity of each node (interpolated), set each step.
    pub vel: Vec<[f64; 2]>,
    /// Rest length of segment j = X_j → X_{j+1}.
    pub rest_len: Vec<f64>,
    /// Rest (initial) enclosed area A0.
    pub area0: f64,
    /// Rest perimeter Σ l0_j.
    pub perimeter0: f64,
    #[serde(skip)]
    scratch: forces::Scratch,
}

impl Membrane {
    /// A membrane whose current shape is its rest state (l0 = current lengths, A0 = area).
    pub fn from_nodes(pos: Vec<[f64; 2]>) -> Self {
        let n = pos.len();
        let rest_len: Vec<f64> = (0..n).map(|j| dist(pos[j], pos[(j + 1) % n])).collect();
        let area0 = shape::polygon_area(&pos);
        let perimeter0 = rest_len.iter().sum();
        Membrane {
            force: vec![[0.0; 2]; n],
            vel: vec![[0.0; 2]; n],
            rest_len,
            area0,
            perimeter0,
            scratch: forces::Scratch::new(n),
            pos,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether it has no nodes.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Current enclosed area (> 0 for counter-clockwise nodes).
    pub fn area(&self) -> f64 {
        shape::polygon_area(&self.pos)
    }

    /// Current perimeter.
    pub fn perimeter(&self) -> f64 {
        shape::polygon_perimeter(&self.pos)
    }

    /// Rebuilds scratch space after deserialisation (scratch is not serialised).
    pub fn ensure_scratch(&mut self) {
        if self.scratch.len() != self.pos.len() {
            self.scratch = forces::Scratch::new(self.pos.len());
        }
    }

    /// Bounding box (x_min, x_max, y_min, y_max).
    ///
    /// By compares, one `minsd`/`maxsd` per bound and node: `f64::min`/`max` keep their NaN
    /// rule with three dependent instructions each, and a box was most of a one-vesicle
    /// repulsion pass (cachegrind, twenty-first session). The same box for any nodes: a
    /// NaN coordinate is skipped by both forms (a compare with NaN is false), and a bound
    /// of zero may differ only in the sign of the zero, which no use of the box can tell.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for p in &self.pos {
            b[0] = if p[0] < b[0] { p[0] } else { b[0] };
            b[1] = if p[0] > b[1] { p[0] } else { b[1] };
            b[2] = if p[1] < b[2] { p[1] } else { b[2] };
            b[3] = if p[1] > b[3] { p[1] } else { b[3] };
        }
        b
    }

    /// Centroid of the enclosed area.
    pub fn centroid(&self) -> [f64; 2] {
        shape::area_centroid(&self.pos)
    }
}

/// The node after k on a closed contour of n nodes, (k + 1) mod n without an integer division
/// (a `%` per node was a division each: 6 in the force pass, per node and step).
#[inline(always)]
pub(crate) fn next(k: usize, n: usize) -> usize {
    if k + 1 == n {
        0
    } else {
        k + 1
    }
}

#[inline]
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::{next, Membrane};
    use crate::test_rng::Rng;

    /// The box by compares equals the fold of `f64::min`/`max` it replaced, for random
    /// contours with repeated values, zeros of both signs and NaN coordinates (a NaN is
    /// skipped by both); equal as values (the sign of a zero bound may differ).
    #[test]
    fn bounds_equal_the_min_max_fold() {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for trial in 0..500 {
            let n = 1 + (rng.next() * 40.0) as usize;
            let pos: Vec<[f64; 2]> = (0..n)
                .map(|_| {
                    let mut v = [0.0; 2];
                    for c in v.iter_mut() {
                        let u = rng.next();
                        *c = if u < 0.1 {
                            f64::NAN
                        } else if u < 0.2 {
                            -0.0
                        } else if u < 0.3 {
                            0.0
                        } else {
                            (200.0 * rng.next() - 100.0).round() / 4.0
                        };
                    }
                    v
                })
                .collect();
            let mut want = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
            for p in &pos {
                want = [want[0].min(p[0]), want[1].max(p[0]), want[2].min(p[1]), want[3].max(p[1])];
            }
            let got = Membrane::from_nodes(pos.clone()).bounds();
            for k in 0..4 {
                let same = got[k] == want[k] || (got[k].is_nan() && want[k].is_nan());
                assert!(same, "trial {trial}: bound {k} is {} where min/max give {}; nodes {pos:?}", got[k], want[k]);
            }
        }
    }

    #[test]
    fn next_is_the_cyclic_neighbour() {
        for n in 1..9 {
            for k in 0..n {
                assert_eq!(next(k, n), (k + 1) % n);
            }
        }
    }
}
