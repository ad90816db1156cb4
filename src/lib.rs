//! rheosweep: the sweep service and CLI around the `vesicle-lbm` core.
pub mod api;
pub mod bench;
pub mod cli;
pub mod config;
pub mod input;
pub mod metrics;
pub mod output;
pub mod presets;
pub mod queue;
pub mod reproduce;
pub mod server;
pub mod store;
pub mod sweep;
pub mod time;
pub mod worker;
