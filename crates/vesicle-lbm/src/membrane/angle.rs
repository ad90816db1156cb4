//! The turning angle between two membrane segments, θ = atan2(t_{k−1} × t_k, t_{k−1} · t_k),
//! which the bending energy and force take at every node (numerics.md §1.4).
//!
//! Computed here rather than by the C library's `atan2`: glibc's (`__ieee754_atan2_fma` on
//! this CPU) was 1.8 µs of a 124 µs coupled f64 step at R0 = 20 (126 calls, about 48 cycles
//! each, one after the other; nineteenth session, docs/performance.md), and which variant
//! glibc picks depends on the CPU's features. This one is plain IEEE arithmetic (no fused
//! multiply-adds, no tables), so it gives the same bits on every machine and in every
//! instruction set, and it has no branches on the data, so that the curvature loop of
//! `internal_forces` runs it several nodes at a time.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// The parts of π/2 and π that f64 misses (π/2 − fl(π/2) and π − fl(π)), added after the
/// reductions so that they do not lose them (Cephes `MOREBITS`).
const FRAC_PI_2_LO: f64 = 6.123233995736766e-17;
const PI_LO: f64 = 1.2246467991473532e-16;

/// atan(t) ≈ t + t·z·P(z)/Q(z), z = t², for |t| ≤ 0.66: the rational approximation of Cephes
/// (S. L. Moshier, `atan.c`; relative error 2.2e-16 peak over that range, as Cephes states
/// it). Coefficients from the highest degree down; Q is monic.
const P: [f64; 5] =
    [-0.8750608600031904, -16.157537187333652, -75.00855792314705, -122.88666844901361, -64.85021904942025];
const Q: [f64; 5] = [24.858464901423062, 165.02700983169885, 432.88106049129027, 485.3903996359137, 194.5506571482614];

/// atan2(y, x) in [−π, π] for finite y and x, within 2 ulp of the C library's value (test
/// `atan2_agrees_with_the_c_library_to_two_ulp`), odd in y to the bit, and 0 (with y's sign)
/// at the origin, as the C library gives for x = +0.
///
/// The reductions: r = min(|x|, |y|)/max(|x|, |y|) ∈ [0, 1]; above 0.66, atan r = π/4 +
/// atan((r − 1)/(r + 1)); then π/2 − a where |y| > |x|, π − a where x < 0, and y's sign.
/// Every branch is a select between values computed on both sides.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (num, den) = if steep { (ax, ay) } else { (ay, ax) };
    // 0/0 at the origin: taken as r = 0.
    let r = if den == 0.0 { 0.0 } else { num / den };
    let big = r > 0.66;
    let t = if big { (r - 1.0) / (r + 1.0) } else { r };
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    let a = t * (z * p / q) + t;
    // atan r (Cephes adds half of π/2's missing part with π/4).
    let a = if big { FRAC_PI_4 + (a + 0.5 * FRAC_PI_2_LO) } else { a };
    // The missing part taken with −a first, so that only the final addition of the large
    // constant rounds noticeably ((π − a) + lo rounds twice: against a correctly rounded
    // reference 28 % more results were an ulp off, mpmath check, nineteenth session).
    let a = if steep { FRAC_PI_2 + (FRAC_PI_2_LO - a) } else { a };
    let a = if x.is_sign_negative() && den != 0.0 { PI + (PI_LO - a) } else { a };
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between two finite values of the same sign (or zero).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} and {b}");
        a.abs().to_bits().abs_diff(b.abs().to_bits())
    }

    use crate::test_rng::Rng;

    #[test]
    fn atan2_agrees_with_the_c_library_to_two_ulp() {
        // Both are within about an ulp of the true value (Cephes: 2.2e-16 relative; glibc:
        // under 1 ulp), so 2 ulp between them. Samples: every quadrant and octant at random,
        // with magnitudes over 40 decades, the membrane's case (unit tangents a small angle
        // apart, |θ| < 0.2), and the octant boundaries, where the reductions switch.
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut worst = 0;
        let mut hist = [0u64; 3];
        let mut check = |y: f64, x: f64| {
            let (mine, libm) = (atan2(y, x), y.atan2(x));
            let d = ulps(mine, libm);
            assert!(d <= 2, "atan2({y:e}, {x:e}) = {mine:e}, the C library's {libm:e}: {d} ulp");
            worst = worst.max(d);
            hist[d as usize] += 1;
        };
        for _ in 0..200_000 {
            let (u, v) = (rng.next(), rng.next());
            let (sy, sx) = (if rng.next() < 0.5 { -1.0 } else { 1.0 }, if rng.next() < 0.5 { -1.0 } else { 1.0 });
            let (ey, ex) = (10f64.powf(40.0 * rng.next() - 20.0), 10f64.powf(40.0 * rng.next() - 20.0));
            check(sy * u * ey, sx * v * ex);
            check(sy * u, sx * v);
            let (phi, dphi) = (2.0 * PI * u, 0.4 * (v - 0.5));
            let (ta, tb) = ([phi.cos(), phi.sin()], [(phi + dphi).cos(), (phi + dphi).sin()]);
            check(ta[0] * tb[1] - ta[1] * tb[0], ta[0] * tb[0] + ta[1] * tb[1]);
        }
        for &(y, x) in &[
            (1.0, 1.0),
            (1.0, -1.0),
            (0.66, 1.0),
            (0.660_000_000_000_000_1, 1.0),
            (1.0, 0.66),
            (1e-300, 1.0),
            (1.0, 1e-300),
        ] {
            for (sy, sx) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                check(sy * y, sx * x);
            }
        }
        println!("atan2: at most {worst} ulp from the C library; 0, 1, 2 ulp: {hist:?}");
        // And most results equal: glibc's atan2 is correctly rounded but for a few cases, and
        // against mpmath this one was an ulp off in about 22 % of random arguments (the
        // rounding of y/x carries through). The samples are fixed, so the counts are too:
        // 78.3 % equal and 2 results 2 ulp off; without the missing part of π/2 73.4 % and 8,
        // without that of π 76.8 % (both checked, nineteenth session).
        let total: u64 = hist.iter().sum();
        assert!(hist[0] as f64 >= 0.775 * total as f64, "only {} of {total} equal to the C library's", hist[0]);
        assert!(hist[2] <= 4, "{} results 2 ulp off", hist[2]);
    }

    #[test]
    fn atan2_is_exact_at_its_landmarks_and_odd_in_y() {
        assert_eq!(atan2(0.0, 1.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(atan2(-0.0, 1.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(atan2(0.0, 0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(-1.0, 0.0), -FRAC_PI_2);
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(2.0, 2.0), FRAC_PI_4);
        let mut rng = Rng(7);
        for _ in 0..10_000 {
            let (y, x) = (rng.next() - 0.5, rng.next() - 0.5);
            assert_eq!(atan2(-y, x).to_bits(), (-atan2(y, x)).to_bits());
        }
    }
}
