//! BGK (single relaxation time) collision with Guo forcing (Guo, Zheng & Shi 2002):
//!
//! h_i* = h_i − ω (h_i − h_i^eq) + (1 − ω/2) S_i,  S_i = w_i [3 (c_i − u)·F + 9 (c_i·u)(c_i·F)].
//!
//! Kept because the study used it; at large τ it is inaccurate (numerics.md §3.3), which the
//! Poiseuille test documents.
use super::equilibrium::{c_dot, pair_moments};
use super::{Collide, Rates};
use crate::forcing::guo;
use crate::lattice::d2q9::{Q, W};
use crate::precision::Real;

/// The BGK operator.
pub struct Bgk;

impl Collide for Bgk {
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; Q], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        // Pair form, as in `trt`: h_i^eq = e⁺ + e⁻ and h_ī^eq = e⁺ − e⁻ with
        // e⁺ = w (b + 4.5ρ (c·u)²), e⁻ = 3wρ c·u, b = δρ − 1.5ρu², and likewise S_i = S⁺ ± S⁻.
        let pm = pair_moments(h);
        let (rho, ux, uy) = guo::velocity::<T, FORCED>(pm.drho, pm.jx, pm.jy, fx, fy);
        let usq = ux * ux + uy * uy;
        let uf = if FORCED { ux * fx + uy * fy } else { T::ZERO };
        let base = pm.drho - T::from_f64(1.5) * rho * usq;
        let r45 = T::from_f64(4.5) * rho;
        let r3 = T::from_f64(3.0) * rho;

        let w0 = T::from_f64(W[0]);
        let mut d0 = r.plus * (w0 * base - h[0]);
        if FORCED {
            d0 += r.force_plus * guo::source_rest(w0, uf);
        }
        h[0] += d0;

        let (wa, wd) = (T::from_f64(W[1]), T::from_f64(W[5]));
        let (base_a, base_d) = (wa * base, wd * base);
        let (r45_a, r45_d) = (wa * r45, wd * r45);
        let (r3_a, r3_d) = (wa * r3, wd * r3);
        // One expansion per pair with a literal direction, not a loop: with a pack type the
        // loop body is large enough that LLVM kept the loop (and `c_dot`'s switch), 4× slower;
        // a closure was not inlined and lost the caller's target features.
        macro_rules! pair {
            ($i:expr, $j:expr, $w:expr, $wb:expr, $w45:expr, $w3:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let cu = c_dot(i, ux, uy);
                let ep = $wb + $w45 * cu * cu;
                let em = $w3 * cu;
                let mut di = r.plus * ((ep + em) - h[i]);
                let mut dj = r.plus * ((ep - em) - h[j]);
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair($w, cu, cf, uf);
                    di += r.force_plus * (sp + sm);
                    dj += r.force_plus * (sp - sm);
                }
                h[i] += di;
                h[j] += dj;
            }};
        }
        pair!(1, 3, wa, base_a, r45_a, r3_a);
        pair!(2, 4, wa, base_a, r45_a, r3_a);
        pair!(5, 7, wd, base_d, r45_d, r3_d);
        pair!(6, 8, wd, base_d, r45_d, r3_d);
        (ux, uy)
    }
}
