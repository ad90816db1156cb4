//! Where each pre-collision population comes from: streaming (periodic in x, and in y for the
//! periodic box) or halfway bounce-back at the channel walls.
//!
//! The channel has fluid rows y = 0 … ny−1, a wall at rest at y = −½ (`bounce_back`) and a wall
//! moving along x at y = ny − ½ (`moving_wall`, Ladd's term). The channel width is H = ny
//! (numerics.md §4: using ny − 1 biases γ by O(1/ny)). This module is the only place that
//! knows the streaming and wall rules; the kernel and the diagnostics both ask it.
pub mod bounce_back;
pub mod moving_wall;

use crate::field::Grid;
use crate::lattice::d2q9::{CX, CY, Q};
use serde::{Deserialize, Serialize};

/// The boundaries of the fluid domain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Periodic in x and y (analytic tests).
    PeriodicBox,
    /// Periodic in x, halfway bounce-back walls: bottom at rest, top moving at `lat_u_wall`.
    Channel {
        /// Top wall velocity along x (lattice units).
        lat_u_wall: f64,
    },
}

/// Source of population `q` at the nodes of a row: the value is
/// `f*[idx(src_q, x − dx, src_y)] + add` (post-collision populations of the previous step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Direction read.
    pub src_q: usize,
    /// Row read.
    pub src_y: usize,
    /// x offset: the node x reads column x − dx (periodic).
    pub dx: i32,
    /// Constant added (Ladd's moving-wall term; 0 elsewhere).
    pub add: f64,
    /// Whether this population was reflected at a wall.
    pub wall: bool,
}

impl Boundary {
    /// Source of population `q` in row `y`.
    pub fn link(&self, grid: &Grid, q: usize, y: usize) -> Link {
        let ys = y as i64 - CY[q] as i64;
        let streamed = |src_y: usize| Link { src_q: q, src_y, dx: CX[q], add: 0.0, wall: false };
        match *self {
            Boundary::PeriodicBox => streamed(ys.rem_euclid(grid.ny as i64) as usize),
            Boundary::Channel { lat_u_wall } => {
                if ys < 0 {
                    bounce_back::rest_wall(q, y)
                } else if ys >= grid.ny as i64 {
                    moving_wall::ladd(q, y, lat_u_wall)
                } else {
                    streamed(ys as usize)
                }
            }
        }
    }

    /// Sources of all 9 directions of row `y`.
    pub fn row_links(&self, grid: &Grid, y: usize) -> [Link; Q] {
        std::array::from_fn(|q| self.link(grid, q, y))
    }

    /// Whether row `y` touches a wall.
    pub fn is_wall_row(&self, grid: &Grid, y: usize) -> bool {
        matches!(self, Boundary::Channel { .. }) && (y == 0 || y + 1 == grid.ny)
    }
}
