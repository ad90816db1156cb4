//! Two-relaxation-time collision with Guo forcing (numerics.md §2.3):
//!
//! h_i* = h_i − ω⁺(h_i⁺ − h_i^{eq+}) − ω⁻(h_i⁻ − h_i^{eq−}) + (1 − ω⁺/2) S_i⁺ + (1 − ω⁻/2) S_i⁻
//!
//! with h^± = (h_i ± h_ī)/2 over the pairs of `d2q9::PAIRS`, h^{eq+} = w(δρ + ρ(4.5(c·u)² − 1.5u²)),
//! h^{eq−} = 3w c·J (J = ρu = j + F/2, `odd_equilibria`), S^+ = w(9(c·u)(c·F) − 3u·F), S^− = 3w c·F (Guo's source split by parity).
use super::equilibrium::c_dot;
use super::{pair_node, Collide, PairNode, Populations, Rates, WeightClass};
use crate::forcing::guo;
use crate::precision::Real;

/// The TRT operator.
pub struct Trt;

impl Collide for Trt {
    const RELOADS_ON_AVX2: bool = true;

    #[inline(always)]
    fn collide_with<T: Real, P: Populations<T>, const FORCED: bool>(p: &mut P, fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        // Pair form (see `equilibrium::pair_moments`): the moments come from the pair sums and
        // differences the relaxation needs anyway (h^± = s/2, d/2), and the equilibrium is
        // h^{eq+} = w (b + 4.5ρ (c·u)²), h^{eq−} = 3w c·J (J = ρu = j + F/2, `odd_equilibria`) with b = δρ − 1.5ρu², its
        // per-weight factors formed once. Fewer operations than direction by direction, the
        // same formula (collision tests: against the textbook form to round-off).
        let PairNode { pm, em, ux, uy, uf, axis, diag } = pair_node::<T, P, FORCED>(p, fx, fy, r);
        let neg_half = T::from_f64(-0.5);

        // One expansion per pair with literal directions, not a loop or a closure (see `bgk`).
        // With X = h^{eq+} − h^+ and Y = h^{eq−} − h^− (h^+ = s/2, h^− = d/2), the update is
        // h_i* = h_i + ω⁺X + ω⁻Y (+ the sources), h_ī* = h_ī + ω⁺X − ω⁻Y: each a chain of fused
        // multiply-adds into h_i (`Real::mul_add`, one rounding each; 10 → 6 operations per
        // pair without force, docs/performance.md).
        macro_rules! pair {
            ($i:expr, $j:expr, $s:expr, $d:expr, $k:expr, $m:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let k: WeightClass<T> = $k;
                let cu = c_dot(i, ux, uy);
                let eqp = (k.r45 * cu).mul_add(cu, k.base);
                let x = $s.mul_add(neg_half, eqp);
                let y = $d.mul_add(neg_half, $m);
                let (mut hi, mut hj) = (p.get(i), p.get(j));
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair(k.w, cu, cf, uf);
                    hi = r.force_minus.mul_add(sm, hi);
                    hj = (-r.force_minus).mul_add(sm, hj);
                    hi = r.force_plus.mul_add(sp, hi);
                    hj = r.force_plus.mul_add(sp, hj);
                }
                hi = r.minus.mul_add(y, hi);
                hj = (-r.minus).mul_add(y, hj);
                p.set(i, r.plus.mul_add(x, hi));
                p.set(j, r.plus.mul_add(x, hj));
            }};
        }
        pair!(1, 3, pm.s[0], pm.d[0], axis, em[0]);
        pair!(2, 4, pm.s[1], pm.d[1], axis, em[1]);
        pair!(5, 7, pm.s[2], pm.d[2], diag, em[2]);
        pair!(6, 8, pm.s[3], pm.d[3], diag, em[3]);
        (ux, uy)
    }
}
