//! rheosweep: the sweep service and CLI around the `vesicle-lbm` core.
pub mod bench;
pub mod cli;
pub mod input;
pub mod output;
pub mod presets;
