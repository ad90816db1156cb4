//! Two-relaxation-time collision with Guo forcing (numerics.md §2.3):
//!
//! h_i* = h_i − ω⁺(h_i⁺ − h_i^{eq+}) − ω⁻(h_i⁻ − h_i^{eq−}) + (1 − ω⁺/2) S_i⁺ + (1 − ω⁻/2) S_i⁻
//!
//! with h^± = (h_i ± h_ī)/2 over the pairs of `d2q9::PAIRS`, h^{eq+} = w(δρ + ρ(4.5(c·u)² − 1.5u²)),
//! h^{eq−} = 3w c·J (J = ρu = j + F/2, `odd_equilibria`), S^+ = w(9(c·u)(c·F) − 3u·F), S^− = 3w c·F (Guo's source split by parity).
use super::equilibrium::c_dot;
use super::{pair_node, Collide, PairNode, Rates, WeightClass};
use crate::forcing::guo;
use crate::lattice::d2q9::Q;
use crate::precision::Real;

/// The TRT operator.
pub struct Trt;

impl Collide for Trt {
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; Q], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        // Pair form (see `equilibrium::pair_moments`): the moments come from the pair sums and
        // differences the relaxation needs anyway (h^± = s/2, d/2), and the equilibrium is
        // h^{eq+} = w (b + 4.5ρ (c·u)²), h^{eq−} = 3w c·J (J = ρu = j + F/2, `odd_equilibria`) with b = δρ − 1.5ρu², its
        // per-weight factors formed once. Fewer operations than direction by direction, the
        // same formula (collision tests: against the textbook form to round-off).
        let PairNode { pm, em, ux, uy, uf, axis, diag } = pair_node::<T, FORCED>(h, fx, fy, r);
        let half = T::from_f64(0.5);

        // One expansion per pair with literal directions, not a loop or a closure (see `bgk`).
        macro_rules! pair {
            ($i:expr, $j:expr, $s:expr, $d:expr, $k:expr, $m:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let k: WeightClass<T> = $k;
                let cu = c_dot(i, ux, uy);
                let eqp = k.base + k.r45 * cu * cu;
                let eqm = $m;
                let mut dp = r.plus * (eqp - half * $s);
                let mut dm = r.minus * (eqm - half * $d);
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair(k.w, cu, cf, uf);
                    dp += r.force_plus * sp;
                    dm += r.force_minus * sm;
                }
                h[i] += dp + dm;
                h[j] += dp - dm;
            }};
        }
        pair!(1, 3, pm.s[0], pm.d[0], axis, em[0]);
        pair!(2, 4, pm.s[1], pm.d[1], axis, em[1]);
        pair!(5, 7, pm.s[2], pm.d[2], diag, em[2]);
        pair!(6, 8, pm.s[3], pm.d[3], diag, em[3]);
        (ux, uy)
    }
}
