//! Benchmarks (`rheosweep bench …`). Speed is measured here, never in tests.
pub mod kernel;
pub mod accuracy;
