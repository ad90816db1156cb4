//! Guo forcing (Guo, Zheng & Shi, PRE 65, 046308 (2002)), numerics.md §2.3.
//!
//! The velocity everywhere (equilibrium, output, IBM interpolation, stress) is the half-force
//! velocity u = (Σ f c + F/2)/ρ. The source S_i = w_i [3 (c_i − u)·F + 9 (c_i·u)(c_i·F)] is split
//! into its even part S⁺ = w(9(c·u)(c·F) − 3u·F) and odd part S⁻ = 3w c·F for TRT.
use crate::precision::Real;

/// The momentum J = ρu = j + F/2 of the half-force velocity, from the shifted moment j.
#[inline(always)]
pub fn momentum<T: Real, const FORCED: bool>(jx: T, jy: T, fx: T, fy: T) -> (T, T) {
    if FORCED {
        let half = T::from_f64(0.5);
        (fx.mul_add(half, jx), fy.mul_add(half, jy))
    } else {
        (jx, jy)
    }
}

/// (ρ, u_x, u_y) from δρ and the momentum J of [`momentum`]: u = J/ρ.
#[inline(always)]
pub fn velocity<T: Real>(drho: T, jx: T, jy: T) -> (T, T, T) {
    let rho = T::from_f64(1.0) + drho;
    let inv = T::from_f64(1.0) / rho;
    (rho, jx * inv, jy * inv)
}

/// Source of the rest direction, S_0 = −3 w_0 u·F.
#[inline(always)]
pub fn source_rest<T: Real>(w0: T, uf: T) -> T {
    -(T::from_f64(3.0) * w0 * uf)
}

/// (S⁺, S⁻) of a moving direction with c·u = `cu`, c·F = `cf`, u·F = `uf`.
#[inline(always)]
pub fn source_pair<T: Real>(w: T, cu: T, cf: T, uf: T) -> (T, T) {
    let c3 = T::from_f64(3.0);
    let c9 = T::from_f64(9.0);
    (w * (c9 * cu).mul_add(cf, -(c3 * uf)), w * c3 * cf)
}
