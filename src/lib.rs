//! rheosweep: the sweep service and CLI around the `vesicle-lbm` core.
pub mod bench;
pub mod cli;
