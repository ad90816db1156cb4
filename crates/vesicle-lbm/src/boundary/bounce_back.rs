//! Halfway bounce-back at a wall at rest: a population leaving the node towards the wall comes
//! back to the same node reversed one step later, f_ī(x, t+1) = f_i*(x, t).
use super::Link;
use crate::lattice::d2q9::opposite;

/// Source of the incoming population `q` at row `y` next to a wall at rest.
pub fn rest_wall(q: usize, y: usize) -> Link {
    Link { src_q: opposite(q), src_y: y, dx: 0, add: 0.0, wall: true }
}
