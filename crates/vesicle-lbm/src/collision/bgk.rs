//! BGK (single relaxation time) collision with Guo forcing (Guo, Zheng & Shi 2002):
//!
//! h_i* = h_i − ω (h_i − h_i^eq) + (1 − ω/2) S_i,  S_i = w_i [3 (c_i − u)·F + 9 (c_i·u)(c_i·F)].
//!
//! Kept because the study used it; at large τ it is inaccurate (numerics.md §3.3), which the
//! Poiseuille test documents.
use super::equilibrium::c_dot;
use super::{pair_node, Collide, PairNode, Populations, Rates, WeightClass};
use crate::forcing::guo;
use crate::precision::Real;

/// The BGK operator.
pub struct Bgk;

impl Collide for Bgk {
    const RELOADS_ON_AVX2: bool = false;

    #[inline(always)]
    fn collide_with<T: Real, P: Populations<T>, const FORCED: bool>(p: &mut P, fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        // Pair form, as in `trt`: h_i^eq = e⁺ + e⁻ and h_ī^eq = e⁺ − e⁻ with
        // e⁺ = w (b + 4.5ρ (c·u)²), e⁻ = 3w c·J (J = ρu, `odd_equilibria`), b = δρ − 1.5ρu², and likewise S_i = S⁺ ± S⁻.
        let PairNode { em, ux, uy, uf, axis, diag, .. } = pair_node::<T, P, FORCED>(p, fx, fy, r);
        // One expansion per pair with a literal direction, not a loop: with a pack type the
        // loop body is large enough that LLVM kept the loop (and `c_dot`'s switch), 4× slower;
        // a closure was not inlined and lost the caller's target features.
        macro_rules! pair {
            ($i:expr, $j:expr, $k:expr, $m:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let k: WeightClass<T> = $k;
                let cu = c_dot(i, ux, uy);
                let ep = (k.r45 * cu).mul_add(cu, k.base);
                let em = $m;
                // h_i* = h_i + ω(h_i^eq − h_i) (+ (1 − ω/2) S_i), fused multiply-adds into h_i
                // (`Real::mul_add`, one rounding each).
                let (hi0, hj0) = (p.get(i), p.get(j));
                let (mut hi, mut hj) = (hi0, hj0);
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair(k.w, cu, cf, uf);
                    hi = r.force_plus.mul_add(sp + sm, hi);
                    hj = r.force_plus.mul_add(sp - sm, hj);
                }
                p.set(i, r.plus.mul_add((ep + em) - hi0, hi));
                p.set(j, r.plus.mul_add((ep - em) - hj0, hj));
            }};
        }
        pair!(1, 3, axis, em[0]);
        pair!(2, 4, axis, em[1]);
        pair!(5, 7, diag, em[2]);
        pair!(6, 8, diag, em[3]);
        (ux, uy)
    }
}
