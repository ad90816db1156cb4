//! Initial placement of N vesicles in the channel without overlap, deterministic from a seed.
//!
//! Vesicles are identical ellipses (perimeter 2πR0, reduced area Δ). One vesicle sits at the
//! channel centre with its long axis along the flow. More are placed by random sequential
//! addition: centres and angles drawn from a SplitMix64 stream seeded with `seed` (the same on
//! every platform), accepted when every node is ≥ `GAP` from every node of the vesicles already
//! placed (periodic in x) and from both wall planes.
use crate::membrane::shape::ellipse_nodes;
use crate::membrane::Membrane;
use crate::params::{Derived, ParamError, Params};

/// Minimum distance between membranes, and from a membrane to a wall plane, at placement.
pub const GAP: f64 = 2.0;
/// Random trials per vesicle before giving up.
const TRIALS: usize = 5_000;

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny deterministic generator.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Whether `nodes` (centred at `c`) keep the gaps; `axes` = (a, b) of the ellipse for the cheap
/// centre-distance tests (farther than 2a + GAP: no contact possible; closer than 2b: overlap).
fn fits(nodes: &[[f64; 2]], c: [f64; 2], placed: &[(Membrane, [f64; 2])], d: &Derived, axes: (f64, f64)) -> bool {
    let (bottom, top) = (-0.5, d.ly as f64 - 0.5);
    if nodes.iter().any(|p| p[1] - bottom < GAP || top - p[1] < GAP) {
        return false;
    }
    let lx = d.lx as f64;
    placed.iter().all(|(m, mc)| {
        let dx = (c[0] - mc[0]) - lx * ((c[0] - mc[0]) / lx).round();
        let dc = dx.hypot(c[1] - mc[1]);
        if dc > 2.0 * axes.0 + GAP {
            return true;
        }
        if dc < 2.0 * axes.1 {
            return false;
        }
        m.pos.iter().all(|a| {
            nodes.iter().all(|b| {
                let dx = (a[0] - b[0]) - lx * ((a[0] - b[0]) / lx).round();
                dx.hypot(a[1] - b[1]) >= GAP
            })
        })
    })
}

/// The vesicles of a run, or an error naming `n_vesicles` (or `phi`) when they do not fit.
pub fn place(p: &Params, d: &Derived) -> Result<Vec<Membrane>, ParamError> {
    let n = d.n_vesicles;
    let key = if p.phi.is_some() { "phi" } else { "n_vesicles" };
    // One template at the origin, rotated and moved per trial (building it is the costly part).
    let template = ellipse_nodes(p.r0, p.swelling, p.node_spacing, [0.0, 0.0], 0.0);
    let shape = |c: [f64; 2], angle: f64| -> Vec<[f64; 2]> {
        let (ca, sa) = (angle.cos(), angle.sin());
        template.iter().map(|q| [c[0] + ca * q[0] - sa * q[1], c[1] + sa * q[0] + ca * q[1]]).collect()
    };
    let axes = crate::membrane::shape::ellipse_axes(2.0 * std::f64::consts::PI * p.r0, p.swelling);
    let mut placed: Vec<(Membrane, [f64; 2])> = Vec::with_capacity(n);
    if n == 1 {
        let c = [0.5 * d.lx as f64, 0.5 * (d.ly as f64 - 1.0)];
        let nodes = shape(c, 0.0);
        if !fits(&nodes, c, &placed, d, axes) {
            return Err(ParamError::new(
                "confinement",
                format!(
                    "one vesicle of R0 = {} does not fit {GAP} lu away from both walls of a channel of Ly = {}",
                    p.r0, d.ly
                ),
            ));
        }
        return Ok(vec![Membrane::from_nodes(nodes)]);
    }
    if d.phi > 0.6 {
        return Err(ParamError::new(key, format!("φ = {:.3} is above 0.6: random placement cannot fit it", d.phi)));
    }
    let mut rng = SplitMix64(p.seed);
    for i in 0..n {
        let mut ok = false;
        for _ in 0..TRIALS {
            let c = [rng.next_f64() * d.lx as f64, rng.next_f64() * (d.ly as f64 - 1.0)];
            let angle = rng.next_f64() * std::f64::consts::PI;
            let nodes = shape(c, angle);
            if fits(&nodes, c, &placed, d, axes) {
                placed.push((Membrane::from_nodes(nodes), c));
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(ParamError::new(
                key,
                format!(
                    "could not place vesicle {} of {n} without overlap (gap ≥ {GAP} lu) in the {}×{} channel after {TRIALS} trials; φ = {:.3} is too dense for random placement",
                    i + 1,
                    d.lx,
                    d.ly,
                    d.phi
                ),
            ));
        }
    }
    Ok(placed.into_iter().map(|(m, _)| m).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::repulsion::min_gap;

    #[test]
    fn placement_is_deterministic_and_keeps_the_gaps() {
        let p = Params { n_vesicles: Some(9), ..Params::default() };
        let d = p.derive().unwrap();
        let a = place(&p, &d).unwrap();
        let b = place(&p, &d).unwrap();
        assert_eq!(a.len(), 9);
        assert!(a.iter().zip(&b).all(|(x, y)| x.pos == y.pos));
        assert!(min_gap(&a, d.lx as f64, 1e9) >= GAP);
        for m in &a {
            let bb = m.bounds();
            assert!(bb[2] + 0.5 >= GAP && d.ly as f64 - 0.5 - bb[3] >= GAP);
        }
        let other = place(&Params { seed: 2, ..p.clone() }, &d).unwrap();
        assert!(other[0].pos != a[0].pos, "the seed changes the placement");
    }

    #[test]
    fn too_many_vesicles_is_a_clear_error() {
        let p = Params { n_vesicles: Some(30), ..Params::default() }; // φ = 0.75
        let d = p.derive().unwrap();
        let e = place(&p, &d).unwrap_err();
        assert_eq!(e.field, "n_vesicles");
        assert!(e.message.contains("0.6"), "{}", e.message);
        // Below the density cut the search itself must give up clearly (φ = 0.5: jammed).
        let p = Params { n_vesicles: Some(20), ..Params::default() };
        let e = place(&p, &p.derive().unwrap()).unwrap_err();
        assert!(e.message.contains("could not place"), "{}", e.message);
    }
}
