//! Two-relaxation-time collision with Guo forcing (numerics.md §2.3):
//!
//! h_i* = h_i − ω⁺(h_i⁺ − h_i^{eq+}) − ω⁻(h_i⁻ − h_i^{eq−}) + (1 − ω⁺/2) S_i⁺ + (1 − ω⁻/2) S_i⁻
//!
//! with h^± = (h_i ± h_ī)/2 over the pairs of `d2q9::PAIRS`, h^{eq+} = w(δρ + ρ(4.5(c·u)² − 1.5u²)),
//! h^{eq−} = 3wρ c·u, S^+ = w(9(c·u)(c·F) − 3u·F), S^− = 3w c·F (Guo's source split by parity).
use super::equilibrium::{c_dot, pair_moments};
use super::{Collide, Rates};
use crate::forcing::guo;
use crate::lattice::d2q9::{Q, W};
use crate::precision::Real;

/// The TRT operator.
pub struct Trt;

impl Collide for Trt {
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; Q], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        // Pair form (see `equilibrium::pair_moments`): the moments come from the pair sums and
        // differences the relaxation needs anyway (h^± = s/2, d/2), and the equilibrium is
        // h^{eq+} = w (b + 4.5ρ (c·u)²), h^{eq−} = 3wρ c·u with b = δρ − 1.5ρu², its
        // per-weight factors formed once. Fewer operations than direction by direction, the
        // same formula (collision tests: against the textbook form to round-off).
        let pm = pair_moments(h);
        let (rho, ux, uy) = guo::velocity::<T, FORCED>(pm.drho, pm.jx, pm.jy, fx, fy);
        let usq = ux * ux + uy * uy;
        let half = T::from_f64(0.5);
        let uf = if FORCED { ux * fx + uy * fy } else { T::ZERO };
        let base = pm.drho - T::from_f64(1.5) * rho * usq;
        let r45 = T::from_f64(4.5) * rho;
        let r3 = T::from_f64(3.0) * rho;

        // Rest population: purely even.
        let w0 = T::from_f64(W[0]);
        let mut d0 = r.plus * (w0 * base - h[0]);
        if FORCED {
            d0 += r.force_plus * guo::source_rest(w0, uf);
        }
        h[0] += d0;

        // Per weight class (axis 1/9, diagonal 1/36): w·b, w·4.5ρ, w·3ρ.
        let (wa, wd) = (T::from_f64(W[1]), T::from_f64(W[5]));
        let (base_a, base_d) = (wa * base, wd * base);
        let (r45_a, r45_d) = (wa * r45, wd * r45);
        let (r3_a, r3_d) = (wa * r3, wd * r3);

        // One expansion per pair with literal directions, not a loop or a closure (see `bgk`).
        macro_rules! pair {
            ($i:expr, $j:expr, $s:expr, $d:expr, $w:expr, $wb:expr, $w45:expr, $w3:expr) => {{
                let (i, j): (usize, usize) = ($i, $j);
                let cu = c_dot(i, ux, uy);
                let eqp = $wb + $w45 * cu * cu;
                let eqm = $w3 * cu;
                let mut dp = r.plus * (eqp - half * $s);
                let mut dm = r.minus * (eqm - half * $d);
                if FORCED {
                    let cf = c_dot(i, fx, fy);
                    let (sp, sm) = guo::source_pair($w, cu, cf, uf);
                    dp += r.force_plus * sp;
                    dm += r.force_minus * sm;
                }
                h[i] += dp + dm;
                h[j] += dp - dm;
            }};
        }
        pair!(1, 3, pm.s[0], pm.d[0], wa, base_a, r45_a, r3_a);
        pair!(2, 4, pm.s[1], pm.d[1], wa, base_a, r45_a, r3_a);
        pair!(5, 7, pm.s[2], pm.d[2], wd, base_d, r45_d, r3_d);
        pair!(6, 8, pm.s[3], pm.d[3], wd, base_d, r45_d, r3_d);
        (ux, uy)
    }
}
