//! ⌊x⌋ and ⌈x⌉ as integers without libm: a portable x86-64 build has no rounding instruction,
//! and `f64::floor`/`ceil` are calls (they showed in profiles of the flags and IBM code).
//! Exact for |x| < 2⁶³.

/// ⌊x⌋.
#[inline]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
    }
}

/// ⌈x⌉.
#[inline]
pub fn ceil_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t + 1
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn they_equal_floor_and_ceil() {
        for k in -4000..=4000 {
            for x in [k as f64 * 0.25, k as f64 * 0.25 + 1e-9, k as f64 * 0.25 - 1e-9, k as f64 * 1e-3] {
                assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
                assert_eq!(ceil_i64(x), x.ceil() as i64, "{x}");
            }
        }
    }
}
