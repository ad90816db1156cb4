//! Data-parallel building blocks of the fast kernel.
pub mod pack;

pub use pack::Pack;
