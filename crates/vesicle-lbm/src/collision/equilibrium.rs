//! Moments and the second-order equilibrium, in shifted form h = f − w (ρ0 = 1).
//!
//! f_i^eq = w_i ρ (1 + 3 c_i·u + 4.5 (c_i·u)² − 1.5 u²), so
//! h_i^eq = w_i (δρ + ρ (3 c_i·u + 4.5 (c_i·u)² − 1.5 u²)) with δρ = ρ − 1 = Σ h_i.
use crate::lattice::d2q9::{CX, CY, Q, W};
use crate::precision::Real;

/// (δρ, j_x, j_y) = (Σ h, Σ h c_x, Σ h c_y); the w part carries no momentum.
#[inline(always)]
pub fn moments<T: Real>(h: &[T; Q]) -> (T, T, T) {
    // Written out so the sums have a fixed order and no multiplications by 0 or ±1.
    let drho = h[0] + h[1] + h[2] + h[3] + h[4] + h[5] + h[6] + h[7] + h[8];
    let jx = (h[1] - h[3]) + (h[5] - h[7]) + (h[8] - h[6]);
    let jy = (h[2] - h[4]) + (h[5] - h[7]) + (h[6] - h[8]);
    (drho, jx, jy)
}

/// Shifted equilibrium of direction `q` for (δρ, u) — f64 reference used by initialisation and
/// diagnostics; the kernels inline the same formula.
pub fn equilibrium_shifted(q: usize, drho: f64, ux: f64, uy: f64) -> f64 {
    let rho = 1.0 + drho;
    let cu = CX[q] as f64 * ux + CY[q] as f64 * uy;
    W[q] * (drho + rho * (3.0 * cu + 4.5 * cu * cu - 1.5 * (ux * ux + uy * uy)))
}

/// c_q·(ax, ay) for the D2Q9 ordering, written out: multiplying by the components 0 and ±1
/// would cost real operations (x·0 cannot be folded under IEEE rules: it may be −0 or NaN), and
/// these products sit in the innermost loop.
#[inline(always)]
pub fn c_dot<T: Real>(q: usize, ax: T, ay: T) -> T {
    match q {
        0 => T::ZERO,
        1 => ax,
        2 => ay,
        3 => -ax,
        4 => -ay,
        5 => ax + ay,
        6 => ay - ax,
        7 => -(ax + ay),
        _ => ax - ay,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn c_dot_is_the_dot_product_with_the_lattice_velocity() {
        let (ax, ay) = (0.3f64, -1.7f64);
        for q in 0..Q {
            let exact = CX[q] as f64 * ax + CY[q] as f64 * ay;
            assert_eq!(c_dot(q, ax, ay), exact, "q = {q}");
        }
    }
}
