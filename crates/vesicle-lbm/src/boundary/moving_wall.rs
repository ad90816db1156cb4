//! Halfway bounce-back at a wall moving with velocity (u_w, 0) — Ladd's correction
//! (Ladd, J. Fluid Mech. 271, 285 (1994); numerics.md §4):
//!
//! f_ī(x, t+1) = f_i*(x, t) − 2 w_i ρ0 (c_i·u_w)/c_s², with i the outgoing direction.
//!
//! With ī = q incoming, c_i = −c_q, so the added term is +6 w_q c_qx u_w (ρ0 = 1: the wall
//! density is the reference density; the local-ρ variant differs at O(Ma² δρ)).
use super::Link;
use crate::lattice::d2q9::{opposite, CX, W};

/// Source of the incoming population `q` at row `y` next to the wall moving at `u_wall`.
pub fn ladd(q: usize, y: usize, u_wall: f64) -> Link {
    Link { src_q: opposite(q), src_y: y, dx: 0, add: 6.0 * W[q] * CX[q] as f64 * u_wall, wall: true }
}
