//! Floating-point storage types of the populations (`f64` or `f32`).
//!
//! Populations are always stored *shifted*, h_i = f_i − w_i ρ0 with ρ0 = 1 (Chopard, "How to
//! improve the accuracy of lattice Boltzmann calculations", LBMethod.org 2008): the O(1) rest
//! part is removed so the O(Ma) and O(γ τ) parts keep their relative precision. This matters in
//! f32, where the wall stress (~1e-5) would otherwise sit at the last digits of f ~ 0.1, and is
//! free in f64.
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A floating-point type the kernels are generic over.
pub trait Real:
    Copy
    + Send
    + Sync
    + Default
    + Debug
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + 'static
{
    /// Name used in provenance (`"f64"` or `"f32"`).
    const NAME: &'static str;
    /// Zero.
    const ZERO: Self;
    /// Converts (rounding) from f64.
    fn from_f64(v: f64) -> Self;
    /// Converts (exactly) to f64.
    fn to_f64(self) -> f64;
    /// Whether the value is finite.
    fn is_finite(self) -> bool;
    /// `self · a + b` rounded once (IEEE 754 fused multiply-add). Correctly rounded on every
    /// path: one instruction where the kernel is compiled with FMA, libm's `fma` elsewhere
    /// (the scalar reference path, the baseline build), so every path gives the same bits.
    fn mul_add(self, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    const NAME: &'static str = "f64";
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f64::mul_add(self, a, b)
    }
}

impl Real for f32 {
    const NAME: &'static str = "f32";
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        f32::mul_add(self, a, b)
    }
}
