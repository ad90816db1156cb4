//! Two-relaxation-time collision with Guo forcing (numerics.md §2.3):
//!
//! h_i* = h_i − ω⁺(h_i⁺ − h_i^{eq+}) − ω⁻(h_i⁻ − h_i^{eq−}) + (1 − ω⁺/2) S_i⁺ + (1 − ω⁻/2) S_i⁻
//!
//! with h^± = (h_i ± h_ī)/2 over the pairs of `d2q9::PAIRS`, h^{eq+} = w(δρ + ρ(4.5(c·u)² − 1.5u²)),
//! h^{eq−} = 3wρ c·u, S^+ = w(9(c·u)(c·F) − 3u·F), S^− = 3w c·F (Guo's source split by parity).
use super::equilibrium::{c_dot, moments};
use super::{Collide, Rates};
use crate::forcing::guo;
use crate::lattice::d2q9::{PAIRS, Q, W};
use crate::precision::Real;

/// The TRT operator.
pub struct Trt;

impl Collide for Trt {
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; Q], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        let (drho, jx, jy) = moments(h);
        let (rho, ux, uy) = guo::velocity::<T, FORCED>(drho, jx, jy, fx, fy);
        let usq = ux * ux + uy * uy;
        let c1_5 = T::from_f64(1.5);
        let c3 = T::from_f64(3.0);
        let c4_5 = T::from_f64(4.5);
        let half = T::from_f64(0.5);
        let uf = if FORCED { ux * fx + uy * fy } else { T::ZERO };

        // Rest population: purely even.
        let w0 = T::from_f64(W[0]);
        let eq0 = w0 * (drho - c1_5 * rho * usq);
        let mut d0 = r.plus * (eq0 - h[0]);
        if FORCED {
            d0 += r.force_plus * guo::source_rest(w0, uf);
        }
        h[0] += d0;

        // One call per pair with literal directions, not a loop or a closure (see `bgk`).
        macro_rules! pair {
            ($i:expr, $j:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let w = T::from_f64(W[i]);
                let cu = c_dot(i, ux, uy);
                let eqp = w * (drho + rho * (c4_5 * cu * cu - c1_5 * usq));
                let eqm = w * c3 * rho * cu;
                let hp = half * (h[i] + h[j]);
                let hm = half * (h[i] - h[j]);
                let mut dp = r.plus * (eqp - hp);
                let mut dm = r.minus * (eqm - hm);
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair(w, cu, cf, uf);
                    dp += r.force_plus * sp;
                    dm += r.force_minus * sm;
                }
                h[i] += dp + dm;
                h[j] += dp - dm;
            }};
        }
        pair!(PAIRS[0].0, PAIRS[0].1);
        pair!(PAIRS[1].0, PAIRS[1].1);
        pair!(PAIRS[2].0, PAIRS[2].1);
        pair!(PAIRS[3].0, PAIRS[3].1);
        (ux, uy)
    }
}
