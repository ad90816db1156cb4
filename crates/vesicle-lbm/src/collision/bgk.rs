//! BGK (single relaxation time) collision with Guo forcing (Guo, Zheng & Shi 2002):
//!
//! h_i* = h_i − ω (h_i − h_i^eq) + (1 − ω/2) S_i,  S_i = w_i [3 (c_i − u)·F + 9 (c_i·u)(c_i·F)].
//!
//! Kept because the study used it; at large τ it is inaccurate (numerics.md §3.3), which the
//! Poiseuille test documents.
use super::equilibrium::{c_dot, moments};
use super::{Collide, Rates};
use crate::forcing::guo;
use crate::lattice::d2q9::{Q, W};
use crate::precision::Real;

/// The BGK operator.
pub struct Bgk;

impl Collide for Bgk {
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; Q], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        let (drho, jx, jy) = moments(h);
        let (rho, ux, uy) = guo::velocity::<T, FORCED>(drho, jx, jy, fx, fy);
        let usq = ux * ux + uy * uy;
        let c1_5 = T::from_f64(1.5);
        let c3 = T::from_f64(3.0);
        let c4_5 = T::from_f64(4.5);
        let uf = if FORCED { ux * fx + uy * fy } else { T::ZERO };
        // One expansion per direction with a literal q, not a loop: with a pack type the loop body
        // is large enough that LLVM kept the loop (and `c_dot`'s switch), 4× slower; a closure
        // was not inlined and lost the caller's target features.
        macro_rules! relax {
            ($q:expr) => {{
                let q: usize = $q;
                let w = T::from_f64(W[q]);
                let cu = c_dot(q, ux, uy);
                let eq = w * (drho + rho * (c3 * cu + c4_5 * cu * cu - c1_5 * usq));
                let mut d = r.plus * (eq - h[q]);
                if FORCED {
                    let cf = c_dot(q, fx, fy);
                    let (sp, sm) = guo::source_pair(w, cu, cf, uf);
                    d += r.force_plus * (sp + sm);
                }
                h[q] += d;
            }};
        }
        relax!(0);
        relax!(1);
        relax!(2);
        relax!(3);
        relax!(4);
        relax!(5);
        relax!(6);
        relax!(7);
        relax!(8);
        (ux, uy)
    }
}
