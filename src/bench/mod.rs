//! Benchmarks (`rheosweep bench …`). Speed is measured here, never in tests.
pub mod accuracy;
pub mod coupled;
pub mod kernel;
pub mod stability;
pub mod stability_report;
