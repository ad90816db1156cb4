//! Discrete delta kernels φ(r) (1D factors; the 2D weight is φ(x − X) φ(y − Y), Δx = 1),
//! numerics.md §2.1.
use crate::rounding::floor_i64;
use serde::{Deserialize, Serialize};

/// The immersed-boundary delta kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DeltaKernel {
    /// Peskin's 4-point kernel (default): all moment conditions, Σφ² = 3/8.
    #[default]
    Peskin4,
    /// Roma–Peskin 3-point kernel.
    Peskin3,
    /// Linear 2-point (hat) kernel: Σφ² not constant; low stability limit (docs/stability.md).
    Linear2,
    /// 4-point cosine kernel: violates the first-moment condition by ~2 % (numerics.md §2.1).
    Cosine4,
}

impl DeltaKernel {
    /// Name used in parameters and provenance.
    pub fn name(&self) -> &'static str {
        match self {
            DeltaKernel::Peskin4 => "peskin4",
            DeltaKernel::Peskin3 => "peskin3",
            DeltaKernel::Linear2 => "linear2",
            DeltaKernel::Cosine4 => "cosine4",
        }
    }

    /// Half-width of the support (lattice units).
    pub fn half_width(&self) -> f64 {
        match self {
            DeltaKernel::Peskin4 | DeltaKernel::Cosine4 => 2.0,
            DeltaKernel::Peskin3 => 1.5,
            DeltaKernel::Linear2 => 1.0,
        }
    }

    /// The 1D kernel φ(r) (reference form).
    pub fn phi(&self, r: f64) -> f64 {
        let a = r.abs();
        match self {
            DeltaKernel::Peskin4 => {
                if a <= 1.0 {
                    (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).sqrt()) / 8.0
                } else if a <= 2.0 {
                    (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).max(0.0).sqrt()) / 8.0
                } else {
                    0.0
                }
            }
            DeltaKernel::Peskin3 => {
                if a <= 0.5 {
                    (1.0 + (1.0 - 3.0 * a * a).sqrt()) / 3.0
                } else if a <= 1.5 {
                    (5.0 - 3.0 * a - (1.0 - 3.0 * (1.0 - a) * (1.0 - a)).max(0.0).sqrt()) / 6.0
                } else {
                    0.0
                }
            }
            DeltaKernel::Linear2 => (1.0 - a).max(0.0),
            DeltaKernel::Cosine4 => {
                if a <= 2.0 {
                    0.25 * (1.0 + (std::f64::consts::FRAC_PI_2 * a).cos())
                } else {
                    0.0
                }
            }
        }
    }

    /// The first lattice index and the weights of the nodes i0, i0+1, … covering the support
    /// around coordinate `x`, and their number.
    #[inline(always)]
    pub fn weights(&self, x: f64) -> (i64, [f64; 4], usize) {
        match self {
            DeltaKernel::Peskin4 => {
                // Closed form (TJFord/iblb2d ibm.cpp): one sqrt for the four weights.
                // `floor_i64`, not `f64::floor`: the baseline x86-64 target has no rounding
                // instruction, so `floor` is a libm call (9·10⁶ instructions of 2244 in a
                // coupled f32 profile, docs/performance.md). Equal to ⌊x⌋ for every finite
                // position (a −0.0 becomes +0.0, which gives the same weights).
                let i = floor_i64(x);
                (i - 1, peskin4_of_offset(x - i as f64), 4)
            }
            DeltaKernel::Cosine4 => self.generic(x, floor_i64(x) - 1, 4),
            DeltaKernel::Peskin3 => self.generic(x, floor_i64(x + 0.5) - 1, 3),
            DeltaKernel::Linear2 => self.generic(x, floor_i64(x), 2),
        }
    }

    /// [`weights`](Self::weights) of the Peskin 4-point kernel for eight coordinates at once:
    /// the first indices and the weights by position in the stencil (`w[m][k]`, node k). The
    /// same operations as the scalar form, so the same bits for every finite coordinate
    /// (`f64::floor` equals `floor_i64` there; a −0.0 offset gives the same weights). Written
    /// lane by lane so that a caller compiled with AVX2 gets packed floor and sqrt
    /// (`ibm::stencils_into`).
    #[inline(always)]
    pub(crate) fn peskin4_batch(x: &[f64; 8], first: &mut [i64; 8], w: &mut [[f64; 8]; 4]) {
        let mut fl = [0.0; 8];
        for k in 0..8 {
            fl[k] = x[k].floor();
        }
        for k in 0..8 {
            let wk = peskin4_of_offset(x[k] - fl[k]);
            for m in 0..4 {
                w[m][k] = wk[m];
            }
        }
        // ⌊x⌋ to an integer: AVX2 has no packed f64 → i64 conversion, and `as i64` (which
        // saturates) became eight scalar conversions with their range checks, about a sixth of
        // the stencils' time (perf, nineteenth session). For |⌊x⌋| < 2^51, ⌊x⌋ + 1.5·2^52 lies
        // in [2^52, 2^53), where consecutive integers have consecutive bit patterns, so the
        // difference of the patterns is ⌊x⌋ itself. Other coordinates (none in a sane run, and
        // NaN) take `as i64`.
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        let mut small = true;
        for k in 0..8 {
            small &= x[k].abs() < 1.0e15;
        }
        if small {
            for k in 0..8 {
                first[k] = (fl[k] + MAGIC).to_bits() as i64 - MAGIC.to_bits() as i64 - 1;
            }
        } else {
            for k in 0..8 {
                first[k] = fl[k] as i64 - 1;
            }
        }
    }

    fn generic(&self, x: f64, i0: i64, n: usize) -> (i64, [f64; 4], usize) {
        let mut w = [0.0; 4];
        for (m, wm) in w.iter_mut().enumerate().take(n) {
            *wm = self.phi(x - (i0 + m as i64) as f64);
        }
        (i0, w, n)
    }
}

/// The Peskin 4-point weights of the nodes ⌊x⌋ − 1 … ⌊x⌋ + 2 at offset r = x − ⌊x⌋: the closed
/// form (TJFord/iblb2d ibm.cpp), one sqrt for the four.
#[inline(always)]
fn peskin4_of_offset(r: f64) -> [f64; 4] {
    let q = (1.0 + 4.0 * r * (1.0 - r)).sqrt();
    [(3.0 - 2.0 * r - q) / 8.0, (3.0 - 2.0 * r + q) / 8.0, (1.0 + 2.0 * r + q) / 8.0, (1.0 + 2.0 * r - q) / 8.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [DeltaKernel; 4] =
        [DeltaKernel::Peskin4, DeltaKernel::Peskin3, DeltaKernel::Linear2, DeltaKernel::Cosine4];

    fn offsets() -> impl Iterator<Item = f64> {
        (0..1000).map(|i| 3.0 + i as f64 / 1000.0)
    }

    #[test]
    fn kernels_are_partitions_of_unity() {
        for k in ALL {
            for x in offsets() {
                let (_, w, n) = k.weights(x);
                let s: f64 = w[..n].iter().sum();
                // Exact identities of each kernel; round-off of a few terms.
                assert!((s - 1.0).abs() < 1e-14, "{k:?} at {x}: Σφ = {s}");
            }
        }
    }

    #[test]
    fn first_moment_vanishes_except_for_the_cosine_kernel() {
        let mut cos_defect: f64 = 0.0;
        for k in ALL {
            for x in offsets() {
                let (i0, w, n) = k.weights(x);
                let m1: f64 = (0..n).map(|m| w[m] * (x - (i0 + m as i64) as f64)).sum();
                if k == DeltaKernel::Cosine4 {
                    cos_defect = cos_defect.max(m1.abs());
                } else {
                    assert!(m1.abs() < 1e-14, "{k:?} at {x}: Σ rφ = {m1}");
                }
            }
        }
        // The cosine kernel's known defect: max |Σ r φ(r)| ≈ 2.1e-2 (numerics.md §2.1, [VN]).
        assert!((cos_defect - 2.1e-2).abs() < 1.5e-3, "cosine4 first-moment defect {cos_defect:e}");
    }

    #[test]
    fn peskin4_closed_form_equals_the_reference_phi() {
        for x in offsets() {
            let (i0, w, _) = DeltaKernel::Peskin4.weights(x);
            for (m, wm) in w.iter().enumerate() {
                let r = DeltaKernel::Peskin4.phi(x - (i0 + m as i64) as f64);
                assert!((wm - r).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn support_covers_every_nonzero_weight() {
        for k in ALL {
            for x in offsets() {
                let (i0, _, n) = k.weights(x);
                for i in i0 - 3..i0 + n as i64 + 3 {
                    if i < i0 || i >= i0 + n as i64 {
                        assert!(k.phi(x - i as f64) < 1e-15, "{k:?}: node {i} outside the stencil has weight");
                    }
                }
            }
        }
    }
}
