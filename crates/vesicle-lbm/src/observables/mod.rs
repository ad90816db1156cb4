//! Observables measured from the state: inclination, regimes, statistics of the time series.
pub mod inclination;
pub mod regime;
pub mod statistics;
