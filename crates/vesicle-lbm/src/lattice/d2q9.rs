//! The D2Q9 velocity set with a frozen ordering (never reorder: checkpoints, the kernel's pair
//! table and the wall-link lists depend on it).
//!
//! ```text
//!        y
//!        ^
//!    6   2   5          q :  0   1   2   3   4   5   6   7   8
//!      \ | /            cx:  0   1   0  -1   0   1  -1  -1   1
//!    3 - 0 - 1  -> x    cy:  0   0   1   0  -1   1   1  -1  -1
//!      / | \            w : 4/9 1/9 1/9 1/9 1/9 1/36 1/36 1/36 1/36
//!    7   4   8          opp: 0   3   4   1   2   7   8   5   6
//! ```
//!
//! Opposite directions come in the pairs (1,3), (2,4), (5,7), (6,8): the TRT collision works on
//! these pairs (`PAIRS`). Sound speed c_s² = 1/3 (lattice units).

/// Number of discrete velocities.
pub const Q: usize = 9;

/// x components of the lattice velocities.
pub const CX: [i32; Q] = [0, 1, 0, -1, 0, 1, -1, -1, 1];
/// y components of the lattice velocities.
pub const CY: [i32; Q] = [0, 0, 1, 0, -1, 1, 1, -1, -1];
/// Lattice weights.
pub const W: [f64; Q] =
    [4.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 9.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0];
/// Index of the opposite velocity, c[OPP[q]] = −c[q].
pub const OPP: [usize; Q] = [0, 3, 4, 1, 2, 7, 8, 5, 6];
/// The four pairs (q, OPP[q]) with q the first of its pair.
pub const PAIRS: [(usize, usize); 4] = [(1, 3), (2, 4), (5, 7), (6, 8)];
/// Squared lattice sound speed.
pub const CS2: f64 = 1.0 / 3.0;

/// Directions that cross the bottom wall (c_y = −1) when leaving row 0.
pub const DOWN: [usize; 3] = [4, 7, 8];
/// Directions that cross the top wall (c_y = +1) when leaving the last row.
pub const UP: [usize; 3] = [2, 5, 6];

/// The opposite of direction `q` (c[opposite(q)] = −c[q]).
#[inline]
pub const fn opposite(q: usize) -> usize {
    OPP[q]
}

#[cfg(test)]
mod tests {
    use super::*;

    // Exact identities of the D2Q9 set: every sum below is a rational number with a
    // denominator of 36, so 4 ulp of 1.0 is the honest tolerance.
    const EPS: f64 = 4.0 * f64::EPSILON;

    #[test]
    fn weights_sum_to_one() {
        assert!((W.iter().sum::<f64>() - 1.0).abs() < EPS);
    }

    #[test]
    fn first_moment_of_weights_vanishes() {
        let sx: f64 = (0..Q).map(|q| W[q] * CX[q] as f64).sum();
        let sy: f64 = (0..Q).map(|q| W[q] * CY[q] as f64).sum();
        assert!(sx.abs() < EPS && sy.abs() < EPS);
    }

    #[test]
    fn second_moment_is_isotropic_with_cs2() {
        let c = |q: usize| [CX[q] as f64, CY[q] as f64];
        for a in 0..2 {
            for b in 0..2 {
                let m: f64 = (0..Q).map(|q| W[q] * c(q)[a] * c(q)[b]).sum();
                let expect = if a == b { CS2 } else { 0.0 };
                assert!((m - expect).abs() < EPS, "sum w c_{a} c_{b} = {m}");
            }
        }
    }

    #[test]
    fn third_moment_vanishes_and_fourth_is_isotropic() {
        // Needed for Navier–Stokes: Σ w c_a c_b c_c = 0 and Σ w c_a c_b c_c c_d = c_s⁴ (δδ + δδ + δδ).
        let c = |q: usize| [CX[q] as f64, CY[q] as f64];
        for a in 0..2 {
            for b in 0..2 {
                for d in 0..2 {
                    let m: f64 = (0..Q).map(|q| W[q] * c(q)[a] * c(q)[b] * c(q)[d]).sum();
                    assert!(m.abs() < EPS);
                    for e in 0..2 {
                        let m4: f64 = (0..Q).map(|q| W[q] * c(q)[a] * c(q)[b] * c(q)[d] * c(q)[e]).sum();
                        let k = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
                        let expect = CS2 * CS2 * (k(a, b) * k(d, e) + k(a, d) * k(b, e) + k(a, e) * k(b, d));
                        assert!((m4 - expect).abs() < EPS);
                    }
                }
            }
        }
    }

    #[test]
    fn opposite_reverses_velocity_and_is_an_involution() {
        for q in 0..Q {
            assert_eq!(CX[opposite(q)], -CX[q]);
            assert_eq!(CY[opposite(q)], -CY[q]);
            assert_eq!(opposite(opposite(q)), q);
            assert_eq!(W[opposite(q)], W[q]);
        }
        for (a, b) in PAIRS {
            assert_eq!(opposite(a), b);
        }
        for q in DOWN {
            assert_eq!(CY[q], -1);
            assert!(UP.contains(&opposite(q)));
        }
    }
}
