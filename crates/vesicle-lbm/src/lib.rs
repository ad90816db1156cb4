//! vesicle-lbm: a 2D lattice-Boltzmann fluid (D2Q9, TRT or BGK, Guo forcing) sheared between
//! walls, coupled by the immersed-boundary method to vesicle membranes, after Kaoui, Jonk &
//! Harting, Soft Matter 2014. Synchronous and deterministic: no async, no I/O, no printing.
//!
//! One coupled time step (`suspension::Suspension::step`, DESIGN.md §3), in order:
//!
//! 1. membrane forces from the node positions — `membrane::forces` (exact gradient of the
//!    discrete bending, spring and area energy) and `membrane::repulsion`;
//! 2. spread them to the lattice — `ibm::spread` with a kernel of `ibm::kernel`;
//! 3. collide and stream — `fluid::Fluid::step`, one fused sweep per row (`kernel`): pull along
//!    the links of `boundary` (periodic x, halfway bounce-back, Ladd's moving wall), collide
//!    (`collision::trt` or `collision::bgk`, with `forcing::guo`), τ per node from the inside
//!    flag, and accumulate the momentum exchanged with each wall (the wall stress);
//! 4. interpolate the half-force velocity to the nodes and move them — `ibm::interpolate`;
//! 5. refill the inside/outside flags — `flags` (scanline even–odd).
#![warn(missing_docs)]
// Index loops mirror the equations (q, k, j are the indices of the formulas).
#![allow(clippy::needless_range_loop)]

pub mod boundary;
pub mod buffer;
pub mod collision;
pub mod field;
pub mod flags;
pub mod fluid;
pub mod forcing;
pub mod ibm;
pub(crate) mod kernel;
pub mod lattice;
pub mod membrane;
pub mod observables;
pub mod params;
pub mod placement;
pub mod precision;
pub mod rounding;
pub mod simd;
pub mod simulation;
pub mod suspension;
#[cfg(test)]
mod test_rng;

pub use boundary::Boundary;
pub use collision::CollisionKind;
pub use fluid::{Fluid, FluidConfig, FluidError, NodeInit, WallStress};
pub use ibm::DeltaKernel;
pub use kernel::KernelPath;
pub use membrane::{repulsion::Repulsion, Mechanics, Membrane};
pub use params::Params;
pub use simulation::{Checkpoint, CoreError, Observer, Outcome, Progress, RunResult, Simulation};
pub use suspension::{FluidInit, Suspension, SuspensionConfig};
