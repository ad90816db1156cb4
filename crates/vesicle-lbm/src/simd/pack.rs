//! `Pack<T, N>`: N lanes of a real number that behave as one `Real`.
//!
//! The collision operators are written once, generic over `Real`. Instantiated with a pack they
//! collide N neighbouring nodes at once: every arithmetic operation is a lane-wise loop over a
//! fixed-size array, which LLVM turns into whole-register vector instructions (checked in the
//! assembly, docs/performance.md). The kernel loads a pack straight from each source run and
//! stores it straight into each destination run, so no staging copy and no aliasing question
//! stands between the loads and the stores (the reason the earlier chunked kernel needed a
//! stack buffer).
//!
//! Lane-wise IEEE operations in the same order as the scalar code give the same bits as the
//! scalar code (Rust contracts nothing into fused multiply-adds; the explicit `Real::mul_add`
//! is one correctly rounded operation per lane, in the pack as in the scalar), so a pack
//! kernel agrees with the reference path to the last bit.
use crate::collision::Rates;
use crate::precision::Real;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// N lanes of `T`.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
#[repr(transparent)]
pub struct Pack<T, const N: usize>(pub [T; N]);

impl<T: Real, const N: usize> Pack<T, N> {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: T) -> Self {
        Pack([v; N])
    }

    /// Loads N consecutive values.
    #[inline(always)]
    pub fn load(s: &[T]) -> Self {
        let a: &[T; N] = s[..N].try_into().expect("N values");
        Pack(*a)
    }

    /// Every lane converted (exactly) to f64: for f32, one widening conversion per register.
    #[inline(always)]
    pub fn widen(self) -> Pack<f64, N> {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = self.0[i].to_f64();
        }
        Pack(r)
    }

    /// Whether every lane of `a` and of `b` is zero (±0): a pack of nodes without force.
    #[inline(always)]
    pub fn both_zero(a: Self, b: Self) -> bool {
        // Folded with `|` rather than short-circuited, so it compiles to compares and one test.
        let mut any = false;
        for i in 0..N {
            any |= (a.0[i] != T::ZERO) | (b.0[i] != T::ZERO);
        }
        !any
    }

    /// Lane-wise `if mask { a } else { b }` (a blend).
    #[inline(always)]
    pub fn select(mask: &[bool; N], a: Self, b: Self) -> Self {
        let mut r = b;
        for i in 0..N {
            if mask[i] {
                r.0[i] = a.0[i];
            }
        }
        r
    }

    /// Scalar relaxation rates broadcast to every lane.
    #[inline(always)]
    pub fn rates(r: &Rates<T>) -> Rates<Self> {
        Rates {
            plus: Pack::splat(r.plus),
            minus: Pack::splat(r.minus),
            force_plus: Pack::splat(r.force_plus),
            force_minus: Pack::splat(r.force_minus),
            tau_plus: r.tau_plus,
        }
    }

    /// Per lane, the rates `inside` where `flags` is non-zero and `outside` elsewhere (the
    /// two-viscosity nodes of a pack). `tau_plus` is the outside one: the kernel never reads it.
    #[inline(always)]
    pub fn select_rates(flags: &[u8; N], inside: &Rates<Self>, outside: &Rates<Self>) -> Rates<Self> {
        let mut mask = [false; N];
        for k in 0..N {
            mask[k] = flags[k] != 0;
        }
        Rates {
            plus: Pack::select(&mask, inside.plus, outside.plus),
            minus: Pack::select(&mask, inside.minus, outside.minus),
            force_plus: Pack::select(&mask, inside.force_plus, outside.force_plus),
            force_minus: Pack::select(&mask, inside.force_minus, outside.force_minus),
            tau_plus: outside.tau_plus,
        }
    }
}

impl<T: Real, const N: usize> Default for Pack<T, N> {
    fn default() -> Self {
        Pack([T::ZERO; N])
    }
}

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<T: Real, const N: usize> $tr for Pack<T, N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // A plain loop over the fixed array (from_fn's closure did not always inline).
                let mut r = self;
                for i in 0..N {
                    r.0[i] = self.0[i] $op o.0[i];
                }
                r
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<T: Real, const N: usize> Neg for Pack<T, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self;
        for i in 0..N {
            r.0[i] = -self.0[i];
        }
        r
    }
}

impl<T: Real, const N: usize> AddAssign for Pack<T, N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        for i in 0..N {
            self.0[i] += o.0[i];
        }
    }
}

impl<T: Real, const N: usize> Real for Pack<T, N> {
    const NAME: &'static str = T::NAME;
    const ZERO: Self = Pack([T::ZERO; N]);
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        Pack::splat(T::from_f64(v))
    }
    /// The first lane (diagnostics, and constants derived from a splat; the kernel never
    /// reduces a pack).
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self.0[0].to_f64()
    }
    fn is_finite(self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
    /// Lane-wise: one vector FMA where the kernel is compiled with FMA (`kernel::dispatch`).
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        let mut r = self;
        for i in 0..N {
            r.0[i] = self.0[i].mul_add(a.0[i], b.0[i]);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{bgk::Bgk, trt::Trt, Collide, CollisionKind};

    /// A pack collision equals N scalar collisions bit for bit (the premise of the pack kernel).
    #[test]
    fn a_pack_collides_like_its_lanes() {
        const N: usize = 8;
        let lane_state = |k: usize| -> [f64; 9] {
            std::array::from_fn(|q| 1e-3 * ((q * 7 + k * 3) as f64).sin() + if q == 0 { 2e-3 } else { 0.0 })
        };
        for kind in [CollisionKind::Bgk, CollisionKind::Trt { magic: 0.1875 }] {
            let r = Rates::<f64>::new(kind, 0.83);
            let rp = Pack::<f64, N>::rates(&r);
            let mut hp: [Pack<f64, N>; 9] = std::array::from_fn(|q| Pack(std::array::from_fn(|k| lane_state(k)[q])));
            let fx = Pack(std::array::from_fn(|k| 1e-5 * k as f64));
            let fy = Pack(std::array::from_fn(|k| -2e-5 * k as f64));
            match kind {
                CollisionKind::Bgk => Bgk::collide::<_, true>(&mut hp, fx, fy, &rp),
                _ => Trt::collide::<_, true>(&mut hp, fx, fy, &rp),
            };
            for k in 0..N {
                let mut h = lane_state(k);
                match kind {
                    CollisionKind::Bgk => Bgk::collide::<f64, true>(&mut h, fx.0[k], fy.0[k], &r),
                    _ => Trt::collide::<f64, true>(&mut h, fx.0[k], fy.0[k], &r),
                };
                for q in 0..9 {
                    assert_eq!(hp[q].0[k].to_bits(), h[q].to_bits(), "{kind:?} lane {k} q {q}");
                }
            }
        }
    }
}
