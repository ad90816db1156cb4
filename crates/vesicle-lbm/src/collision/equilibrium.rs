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

/// Pair sums s = h_i + h_ī and differences d = h_i − h_ī over `d2q9::PAIRS` ((1,3), (2,4),
/// (5,7), (6,8)), with the moments formed from them: δρ = h_0 + Σ s, j_x = d₁ + d₅ − d₆,
/// j_y = d₂ + d₅ + d₆ (c₅ = (1, 1), c₆ = (−1, 1)). The collisions relax h^± = s/2, d/2, so the
/// moments cost three additions fewer than from the populations.
#[derive(Debug, Clone, Copy)]
pub struct PairMoments<T> {
    /// Sums per pair.
    pub s: [T; 4],
    /// Differences per pair.
    pub d: [T; 4],
    /// δρ = ρ − 1.
    pub drho: T,
    /// Σ h c_x.
    pub jx: T,
    /// Σ h c_y.
    pub jy: T,
}

/// The pair sums, differences and moments of `h`.
#[inline(always)]
pub fn pair_moments<T: Real, P: super::Populations<T>>(p: &P) -> PairMoments<T> {
    let h: [T; Q] = [p.get(0), p.get(1), p.get(2), p.get(3), p.get(4), p.get(5), p.get(6), p.get(7), p.get(8)];
    let s = [h[1] + h[3], h[2] + h[4], h[5] + h[7], h[6] + h[8]];
    let d = [h[1] - h[3], h[2] - h[4], h[5] - h[7], h[6] - h[8]];
    PairMoments {
        s,
        d,
        drho: h[0] + ((s[0] + s[1]) + (s[2] + s[3])),
        jx: d[0] + (d[2] - d[3]),
        jy: d[1] + (d[2] + d[3]),
    }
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
    use crate::lattice::d2q9::PAIRS;

    #[test]
    fn pair_moments_are_the_moments() {
        let h: [f64; Q] = std::array::from_fn(|q| 0.01 * (q as f64 * 1.3).sin());
        let pm = pair_moments(&h);
        let (drho, jx, jy) = moments(&h);
        assert!((pm.drho - drho).abs() < 1e-17 && (pm.jx - jx).abs() < 1e-17 && (pm.jy - jy).abs() < 1e-17);
        for (k, (i, j)) in PAIRS.iter().enumerate() {
            assert_eq!(pm.s[k], h[*i] + h[*j]);
            assert_eq!(pm.d[k], h[*i] - h[*j]);
        }
    }

    #[test]
    fn c_dot_is_the_dot_product_with_the_lattice_velocity() {
        let (ax, ay) = (0.3f64, -1.7f64);
        for q in 0..Q {
            let exact = CX[q] as f64 * ax + CY[q] as f64 * ay;
            assert_eq!(c_dot(q, ax, ay), exact, "q = {q}");
        }
    }
}
