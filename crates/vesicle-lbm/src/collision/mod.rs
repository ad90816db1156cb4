//! Collision operators (BGK and TRT) with Guo forcing, on shifted populations h = f − w.
//!
//! Both are written for one node, `#[inline(always)]`, so the fused kernel (`crate::kernel`)
//! becomes one straight-line loop body over x. The relaxation rates come from a two-value
//! viscosity field: `Rates` for the outside fluid and for the inside of vesicles, selected by a
//! per-node flag (`crate::fluid::Fluid::set_inside`).
pub mod bgk;
pub mod equilibrium;
pub mod trt;

use crate::precision::Real;
use serde::{Deserialize, Serialize};

/// Which collision operator relaxes the populations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionKind {
    /// Two-relaxation-time (Ginzburg): τ⁺ sets the viscosity, τ⁻ follows from the magic
    /// parameter Λ_TRT = (τ⁺ − ½)(τ⁻ − ½), kept fixed across the viscosity jump.
    /// 3/16 puts halfway bounce-back walls exactly mid-link (numerics.md §3.3).
    Trt {
        /// The magic parameter Λ_TRT (default 3/16).
        magic: f64,
    },
    /// Single relaxation time (the study's choice); inaccurate at large τ (numerics.md §3.3).
    Bgk,
}

impl CollisionKind {
    /// Name used in provenance.
    pub fn name(&self) -> &'static str {
        match self {
            CollisionKind::Trt { .. } => "trt",
            CollisionKind::Bgk => "bgk",
        }
    }
}

/// Relaxation rates of one fluid region, in the storage precision.
///
/// `plus`/`minus` are ω⁺ = 1/τ⁺ and ω⁻ = 1/τ⁻; `force_plus`/`force_minus` are the Guo
/// prefactors 1 − ω±/2 of the even and odd parts of the source (Guo, Zheng & Shi, PRE 65,
/// 046308 (2002), Eq. 20, split into ± parts for TRT). For BGK ω⁻ = ω⁺.
#[derive(Debug, Clone, Copy)]
pub struct Rates<T> {
    /// ω⁺.
    pub plus: T,
    /// ω⁻.
    pub minus: T,
    /// 1 − ω⁺/2.
    pub force_plus: T,
    /// 1 − ω⁻/2.
    pub force_minus: T,
    /// τ⁺ in f64, for diagnostics.
    pub tau_plus: f64,
}

impl<T: Real> Rates<T> {
    /// Rates for relaxation time `tau` (= τ⁺, sets ν = c_s²(τ − ½)).
    pub fn new(kind: CollisionKind, tau: f64) -> Self {
        let tau_minus = match kind {
            CollisionKind::Trt { magic } => 0.5 + magic / (tau - 0.5),
            CollisionKind::Bgk => tau,
        };
        let (wp, wm) = (1.0 / tau, 1.0 / tau_minus);
        Rates {
            plus: T::from_f64(wp),
            minus: T::from_f64(wm),
            force_plus: T::from_f64(1.0 - 0.5 * wp),
            force_minus: T::from_f64(1.0 - 0.5 * wm),
            tau_plus: tau,
        }
    }
}

/// Equilibrium factors of one weight class (axis w = 1/9, diagonal w = 1/36) in the pair form:
/// h^{eq+} = w·b + w·4.5ρ (c·u)². The odd parts are `PairNode::em`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WeightClass<T> {
    pub w: T,
    pub base: T,
    pub r45: T,
}

/// What BGK and TRT share per node in the pair form: the pair sums and differences, the
/// velocity, u·F, and the equilibrium factors per weight class (b = δρ − 1.5ρu² formed once).
pub(crate) struct PairNode<T> {
    pub pm: equilibrium::PairMoments<T>,
    /// Odd equilibria h^{eq−} = 3w c·J of the pairs (1,3), (2,4), (5,7), (6,8), J = ρu = j + F/2.
    pub em: [T; 4],
    pub ux: T,
    pub uy: T,
    pub uf: T,
    pub axis: WeightClass<T>,
    pub diag: WeightClass<T>,
}

/// Forms the `PairNode` of `h` and relaxes the rest population, which is purely even and so
/// the same for BGK and TRT: h_0 += ω⁺(w_0 b − h_0) + (1 − ω⁺/2) S_0.
#[inline(always)]
pub(crate) fn pair_node<T: Real, P: Populations<T>, const FORCED: bool>(
    p: &mut P,
    fx: T,
    fy: T,
    r: &Rates<T>,
) -> PairNode<T> {
    use crate::forcing::guo;
    use crate::lattice::d2q9::W;
    let pm = equilibrium::pair_moments(p);
    let (mx, my) = guo::momentum::<T, FORCED>(pm.jx, pm.jy, fx, fy);
    let (rho, ux, uy) = guo::velocity(pm.drho, mx, my);
    let usq = ux.mul_add(ux, uy * uy);
    let uf = if FORCED { ux.mul_add(fx, uy * fy) } else { T::ZERO };
    let base = (T::from_f64(-1.5) * rho).mul_add(usq, pm.drho);
    let r45 = T::from_f64(4.5) * rho;
    let w0 = T::from_f64(W[0]);
    let h0_pre = p.get(0);
    let mut h0 = h0_pre;
    if FORCED {
        h0 = r.force_plus.mul_add(guo::source_rest(w0, uf), h0);
    }
    p.set(0, r.plus.mul_add(w0.mul_add(base, -h0_pre), h0));
    PairNode {
        pm,
        em: odd_equilibria(mx, my),
        ux,
        uy,
        uf,
        axis: WeightClass::new(T::from_f64(W[1]), base, r45),
        diag: WeightClass::new(T::from_f64(W[5]), base, r45),
    }
}

impl<T: Real> WeightClass<T> {
    // A function, not a closure: closures in the hot loop were not inlined and lost the
    // caller's target features (kernel.rs).
    #[inline(always)]
    fn new(w: T, base: T, r45: T) -> Self {
        WeightClass { w, base: w * base, r45: w * r45 }
    }
}

/// The odd equilibria h^{eq−}_i = 3w_i c_i·J of the pairs (1,3), (2,4), (5,7), (6,8), formed so
/// that their momentum Σ_i c_i h^{eq}_i is J without a systematic rounding error.
///
/// Two biases are avoided, both found in f32 (vesicle-lbm 0.3.0 and earlier; CHANGELOG 0.4.0):
/// - J itself, not 3wρ (c·u) with u = J·fl(1/ρ): ρ·fl(1/ρ) misses 1 by up to ε ≈ 6e-8, the same
///   way over a region of similar ρ;
/// - factors a ≈ 1/3 (axis) and d ≈ 1/12 (diagonal) with 2a + 4d = 1 exactly in the storage
///   type: with the rounded weights, 2·fl(1/3) + 4·fl(1/12) = 3·fl(1/3) = 1 + 3e-8 in f32.
///   a = fl(1/3) and d = (1 − 2a)/4, which is representable (its significand differs from a's
///   by one unit, in f32 and in f64; test `odd_factors_sum_to_one_exactly`).
///
/// Each scaled every collision's momentum by 1 + O(ε). Over the H²/ν steps of the channel that
/// acted like a body force ∝ u and moved η* by 5e-4 at R0 = 20, i.e. η by 1.8 %. What is left
/// is the rounding of the products by fixed factors, biased by at most 0.05 ε per step
/// (docs/performance.md, "f32 momentum bias"; test `f32_collisions_keep_the_momentum_of_a_shear_wave`).
#[inline(always)]
pub(crate) fn odd_equilibria<T: Real>(mx: T, my: T) -> [T; 4] {
    let axis = T::from_f64(1.0 / 3.0);
    let a = axis.to_f64();
    let diag = T::from_f64((1.0 - 2.0 * a) / 4.0);
    // c_5 = (1, 1), c_6 = (−1, 1).
    [axis * mx, axis * my, diag * (mx + my), diag * (my - mx)]
}

/// Where a collision reads one node's pre-collision populations and writes its post-collision
/// ones: an array (`[T; Q]`, in place), or the kernel's source and destination runs
/// (`kernel::Streams`), which reads a population again from memory when it is needed a second
/// time instead of keeping it in a register across the whole collision.
///
/// Contract: `get(q)` returns the pre-collision value of direction q whenever it is called,
/// also after `set(q', …)` of another direction; a collision calls `set(q, …)` only after its
/// last `get(q)`. The collisions below read each pair's two directions and write them back
/// before the next pair, so the array form (which overwrites in place) meets it too.
pub trait Populations<T> {
    /// The pre-collision population of direction `q`.
    fn get(&self, q: usize) -> T;
    /// Writes the post-collision population of direction `q`.
    fn set(&mut self, q: usize, v: T);
}

impl<T: Copy> Populations<T> for [T; 9] {
    #[inline(always)]
    fn get(&self, q: usize) -> T {
        self[q]
    }
    #[inline(always)]
    fn set(&mut self, q: usize, v: T) {
        self[q] = v;
    }
}

/// A collision operator acting on one node.
pub trait Collide: Send + Sync + 'static {
    /// Whether the AVX2 row lets this collision read its populations through
    /// `kernel::Streams` (loaded again when needed a second time) rather than from nine packs
    /// kept across the collision. Measured in one process, blocks interleaved (thirteenth
    /// session, Zen 3; docs/performance.md): TRT 1.04–1.05× faster with it in f64 and f32,
    /// BGK 0.97–0.98× in f64. The bits are the same either way.
    const RELOADS_ON_AVX2: bool;

    /// Relaxes the pre-collision shifted populations of `p` and returns the velocity
    /// u = (Σ h c + F/2)/ρ that the equilibrium used (the physical, half-force velocity).
    /// With `FORCED = false` the force is ignored (and must be zero).
    fn collide_with<T: Real, P: Populations<T>, const FORCED: bool>(p: &mut P, fx: T, fy: T, r: &Rates<T>) -> (T, T);

    /// `collide_with` on an array, in place.
    #[inline(always)]
    fn collide<T: Real, const FORCED: bool>(h: &mut [T; 9], fx: T, fy: T, r: &Rates<T>) -> (T, T) {
        Self::collide_with::<T, [T; 9], FORCED>(h, fx, fy, r)
    }
}

#[cfg(test)]
mod tests {
    use super::bgk::Bgk;
    use super::trt::Trt;
    use super::*;
    use crate::lattice::d2q9::{CX, CY, Q, W};

    fn sample_state() -> [f64; 9] {
        // A non-equilibrium state: shifted populations of ρ = 1.01, u = (0.03, −0.02) plus noise.
        let mut h = [0.0; 9];
        let (rho, ux, uy) = (1.01, 0.03, -0.02);
        for q in 0..Q {
            let cu = CX[q] as f64 * ux + CY[q] as f64 * uy;
            h[q] = W[q] * (rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * (ux * ux + uy * uy)) - 1.0)
                + 1e-3 * ((q as f64 * 1.7).sin());
        }
        h
    }

    fn mass_momentum(h: &[f64; 9]) -> (f64, f64, f64) {
        let m = h.iter().sum::<f64>();
        let jx = (0..Q).map(|q| h[q] * CX[q] as f64).sum::<f64>();
        let jy = (0..Q).map(|q| h[q] * CY[q] as f64).sum::<f64>();
        (m, jx, jy)
    }

    #[test]
    fn odd_factors_sum_to_one_exactly() {
        // Σ_i c_ix h^{eq−}_i = 2a J_x + 4d J_x: the factors must give 2a + 4d = 1 in the storage
        // type, and d = (1 − 2a)/4 must be exact (no rounding on conversion).
        fn check<T: Real>() {
            let a = T::from_f64(1.0 / 3.0).to_f64();
            let d = (1.0 - 2.0 * a) / 4.0;
            assert_eq!(T::from_f64(d).to_f64(), d, "{}: d not representable", T::NAME);
            assert_eq!(2.0 * a + 4.0 * d, 1.0, "{}", T::NAME);
        }
        check::<f64>();
        check::<f32>();
    }

    #[test]
    fn collision_conserves_mass_and_adds_exactly_the_force_as_momentum() {
        // Guo forcing: post − pre momentum = F exactly (Σ S_i c_i = F, and the relaxation of
        // momentum is zero because j_eq = j + F/2 is relaxed towards with either rate:
        // numerics.md §2.3). Round-off tolerance: 1e-15 on O(1e-2) values.
        let (fx, fy) = (2e-5, -3e-5);
        for tau in [0.6, 1.0, 10.5] {
            for kind in [CollisionKind::Bgk, CollisionKind::Trt { magic: 3.0 / 16.0 }] {
                let r = Rates::<f64>::new(kind, tau);
                let h0 = sample_state();
                let mut h = h0;
                match kind {
                    CollisionKind::Bgk => Bgk::collide::<f64, true>(&mut h, fx, fy, &r),
                    _ => Trt::collide::<f64, true>(&mut h, fx, fy, &r),
                };
                let (m0, jx0, jy0) = mass_momentum(&h0);
                let (m1, jx1, jy1) = mass_momentum(&h);
                assert!((m1 - m0).abs() < 1e-15, "mass {m0} -> {m1}");
                assert!((jx1 - jx0 - fx).abs() < 1e-15, "x momentum");
                assert!((jy1 - jy0 - fy).abs() < 1e-15, "y momentum");
            }
        }
    }

    /// The textbook collision, direction by direction (numerics.md §2.3): h_eq from
    /// `equilibrium_shifted`, Guo's source S_i = w_i [3 (c_i − u)·F + 9 (c_i·u)(c_i·F)], and
    /// for TRT the split of h, h_eq and S into pair halves.
    fn textbook(kind: CollisionKind, tau: f64, h: &[f64; 9], fx: f64, fy: f64) -> [f64; 9] {
        use super::equilibrium::equilibrium_shifted;
        use crate::lattice::d2q9::PAIRS;
        let drho: f64 = h.iter().sum();
        let jx: f64 = (0..Q).map(|q| h[q] * CX[q] as f64).sum();
        let jy: f64 = (0..Q).map(|q| h[q] * CY[q] as f64).sum();
        let rho = 1.0 + drho;
        let (ux, uy) = ((jx + 0.5 * fx) / rho, (jy + 0.5 * fy) / rho);
        let eq: [f64; 9] = std::array::from_fn(|q| equilibrium_shifted(q, drho, ux, uy));
        let src: [f64; 9] = std::array::from_fn(|q| {
            let (cx, cy) = (CX[q] as f64, CY[q] as f64);
            W[q] * (3.0 * ((cx - ux) * fx + (cy - uy) * fy) + 9.0 * (cx * ux + cy * uy) * (cx * fx + cy * fy))
        });
        let r = Rates::<f64>::new(kind, tau);
        let mut out = *h;
        out[0] = h[0] - r.plus * (h[0] - eq[0]) + r.force_plus * src[0];
        for (i, j) in PAIRS {
            let (hp, hm) = (0.5 * (h[i] + h[j]), 0.5 * (h[i] - h[j]));
            let (ep, em) = (0.5 * (eq[i] + eq[j]), 0.5 * (eq[i] - eq[j]));
            let (sp, sm) = (0.5 * (src[i] + src[j]), 0.5 * (src[i] - src[j]));
            let even = -r.plus * (hp - ep) + r.force_plus * sp;
            let odd = -r.minus * (hm - em) + r.force_minus * sm;
            out[i] = h[i] + even + odd;
            out[j] = h[j] + even - odd;
        }
        out
    }

    #[test]
    fn collisions_equal_the_textbook_formula_to_round_off() {
        // The kernels use the pair form with factored weights; it must be the same formula.
        // Tolerance: a few ulps of the O(0.1) populations over ~20 operations (1e-15).
        for (fx, fy) in [(0.0, 0.0), (2e-5, -3e-5)] {
            for tau in [0.51, 0.6, 1.0, 10.5] {
                for kind in [CollisionKind::Bgk, CollisionKind::Trt { magic: 3.0 / 16.0 }] {
                    let h0 = sample_state();
                    let expected = textbook(kind, tau, &h0, fx, fy);
                    let r = Rates::<f64>::new(kind, tau);
                    let mut h = h0;
                    match kind {
                        CollisionKind::Bgk => Bgk::collide::<f64, true>(&mut h, fx, fy, &r),
                        _ => Trt::collide::<f64, true>(&mut h, fx, fy, &r),
                    };
                    for q in 0..Q {
                        assert!(
                            (h[q] - expected[q]).abs() < 1e-15,
                            "{kind:?} τ = {tau} F = ({fx}, {fy}) q = {q}: {} vs {}",
                            h[q],
                            expected[q]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn trt_with_equal_rates_is_bgk() {
        // TRT with magic = (τ − ½)² has τ⁻ = τ⁺, i.e. it is BGK; agreement to round-off.
        let tau = 1.3;
        let magic = (tau - 0.5) * (tau - 0.5);
        let (rb, rt) =
            (Rates::<f64>::new(CollisionKind::Bgk, tau), Rates::<f64>::new(CollisionKind::Trt { magic }, tau));
        let (mut hb, mut ht) = (sample_state(), sample_state());
        let ub = Bgk::collide::<f64, true>(&mut hb, 1e-5, 2e-5, &rb);
        let ut = Trt::collide::<f64, true>(&mut ht, 1e-5, 2e-5, &rt);
        for q in 0..Q {
            assert!((hb[q] - ht[q]).abs() < 1e-16, "q={q}: {} vs {}", hb[q], ht[q]);
        }
        assert!((ub.0 - ut.0).abs() < 1e-16 && (ub.1 - ut.1).abs() < 1e-16);
    }

    #[test]
    fn unforced_path_equals_forced_path_with_zero_force() {
        // The force-free fast path must agree bit for bit with the forced path at F = 0.
        let r = Rates::<f64>::new(CollisionKind::Trt { magic: 0.1875 }, 0.9);
        let (mut a, mut b) = (sample_state(), sample_state());
        Trt::collide::<f64, true>(&mut a, 0.0, 0.0, &r);
        Trt::collide::<f64, false>(&mut b, 0.0, 0.0, &r);
        assert_eq!(a, b);
        let r = Rates::<f64>::new(CollisionKind::Bgk, 0.9);
        let (mut a, mut b) = (sample_state(), sample_state());
        Bgk::collide::<f64, true>(&mut a, 0.0, 0.0, &r);
        Bgk::collide::<f64, false>(&mut b, 0.0, 0.0, &r);
        assert_eq!(a, b);
    }

    /// Populations kept apart, as the kernel's source and destination runs are: reads always
    /// see the pre-collision values; reading a direction already written panics.
    struct Split {
        pre: [f64; 9],
        post: [f64; 9],
        written: [bool; 9],
    }

    impl Populations<f64> for Split {
        fn get(&self, q: usize) -> f64 {
            assert!(!self.written[q], "direction {q} read after it was written");
            self.pre[q]
        }
        fn set(&mut self, q: usize, v: f64) {
            assert!(!self.written[q], "direction {q} written twice");
            self.written[q] = true;
            self.post[q] = v;
        }
    }

    #[test]
    fn collisions_read_each_direction_before_writing_it_so_in_place_equals_split() {
        // The `Populations` contract: the array form overwrites in place, the kernel's
        // `Streams` reads the source runs and writes the destination. They agree only if no
        // direction is read after it is written; then every direction is written once and the
        // results are equal to the bit.
        for kind in [CollisionKind::Bgk, CollisionKind::Trt { magic: 3.0 / 16.0 }] {
            let r = Rates::<f64>::new(kind, 0.8);
            for forced in [false, true] {
                let h0 = sample_state();
                let mut split = Split { pre: h0, post: [f64::NAN; 9], written: [false; 9] };
                let mut inplace = h0;
                let (fx, fy) = if forced { (1e-5, -2e-5) } else { (0.0, 0.0) };
                let (us, ui) = match (kind, forced) {
                    (CollisionKind::Bgk, true) => (
                        Bgk::collide_with::<f64, _, true>(&mut split, fx, fy, &r),
                        Bgk::collide::<f64, true>(&mut inplace, fx, fy, &r),
                    ),
                    (CollisionKind::Bgk, false) => (
                        Bgk::collide_with::<f64, _, false>(&mut split, fx, fy, &r),
                        Bgk::collide::<f64, false>(&mut inplace, fx, fy, &r),
                    ),
                    (_, true) => (
                        Trt::collide_with::<f64, _, true>(&mut split, fx, fy, &r),
                        Trt::collide::<f64, true>(&mut inplace, fx, fy, &r),
                    ),
                    (_, false) => (
                        Trt::collide_with::<f64, _, false>(&mut split, fx, fy, &r),
                        Trt::collide::<f64, false>(&mut inplace, fx, fy, &r),
                    ),
                };
                assert_eq!(split.written, [true; 9], "{kind:?} forced={forced}: every direction written");
                assert_eq!(split.post.map(f64::to_bits), inplace.map(f64::to_bits), "{kind:?} forced={forced}");
                assert_eq!(us, ui);
            }
        }
    }
}
