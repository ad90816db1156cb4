//! vesicle-lbm: a 2D lattice-Boltzmann fluid (D2Q9, TRT or BGK, Guo forcing) sheared between
//! walls, coupled by the immersed-boundary method to vesicle membranes, after Kaoui, Jonk &
//! Harting, Soft Matter 2014. Synchronous and deterministic: no async, no I/O, no printing.
//!
//! The fluid step (`fluid::Fluid::step`) is one fused sweep per row (`kernel`): pull-stream
//! along the links of `boundary` (periodic x, halfway bounce-back, Ladd's moving wall),
//! collide (`collision::trt` or `collision::bgk`, with `forcing::guo`), and accumulate the
//! momentum exchanged with each wall (the wall stress).
#![warn(missing_docs)]

pub mod boundary;
pub mod collision;
pub mod field;
pub mod fluid;
pub mod forcing;
pub(crate) mod kernel;
pub mod lattice;
pub mod precision;

pub use boundary::Boundary;
pub use collision::CollisionKind;
pub use fluid::{Fluid, FluidConfig, FluidError, NodeInit, WallStress};
pub mod membrane;
