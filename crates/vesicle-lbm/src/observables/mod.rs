//! Observables measured from the state: the inclination angle (more follow with the run layer).
pub mod inclination;
pub mod statistics;
