//! One simulation end to end (issue "One simulation end to end"): results, stop modes,
//! checkpoints. Short windows at small R0 so each case runs in seconds in an optimised build.
use std::ops::ControlFlow;
use vesicle_lbm::observables::regime::Regime;
use vesicle_lbm::params::StopMode;
use vesicle_lbm::{Checkpoint, CoreError, Observer, Params, Progress, Simulation};

#[test]
fn pure_couette_has_eta_star_one_and_null_vesicle_observables() {
    let p = Params { n_vesicles: Some(0), r0: 10.0, strain_skip: 5.0, strain_end: 15.0, ..Params::default() };
    let out = Simulation::new(p).unwrap().run(&mut ()).unwrap();
    let r = &out.result;
    // init = shear is the exact discrete steady state (fluid tests: 1e-10 per step); the
    // window mean of η*/η0 carries only round-off.
    assert!((r.eta_star - 1.0).abs() < 1e-9, "eta_star = {}", r.eta_star);
    assert!(r.eta.is_none() && r.eta_stderr.is_none());
    assert!(r.theta_mean.is_none() && r.tumbling_fraction.is_none() && r.free_layer.is_none());
    assert_eq!(r.regime, Regime::None);
    assert_eq!(r.phi, 0.0);
    let json = serde_json::to_value(r).unwrap();
    for key in ["eta", "eta_stderr", "theta_mean", "tumbling_fraction", "free_layer"] {
        assert!(json[key].is_null(), "{key} should be null");
    }
    assert_eq!(json["regime"], "none");
}

fn single(lambda: f64) -> Params {
    Params { lambda, r0: 10.0, strain_skip: 30.0, strain_end: 90.0, ..Params::default() }
}

#[test]
fn a_single_vesicle_at_lambda_1_tank_treads_with_a_finite_eta() {
    let out = Simulation::new(single(1.0)).unwrap().run(&mut ()).unwrap();
    let r = &out.result;
    assert_eq!(r.regime, Regime::TankTreading, "{r:#?}");
    let (eta, se) = (r.eta.unwrap(), r.eta_stderr.unwrap());
    // A TT vesicle raises the viscosity: η > 0 (2D dilute limit ~2, the study's Fig. 2 ~2.5–3
    // at Λ = 1), and its steady state is known far better than 10 %.
    assert!(eta.is_finite() && eta > 0.5 && eta < 6.0, "eta = {eta}");
    assert!(se.is_finite() && se > 0.0 && se < 0.1 * eta, "stderr = {se}");
    let th = r.theta_mean.unwrap();
    assert!(th > 0.0 && th < 45.0, "theta_mean = {th}");
    assert_eq!(r.tumbling_fraction, Some(0.0));
    assert!(r.free_layer.unwrap() > 0.5, "free layer {:?}", r.free_layer);
    assert!(r.area_drift < 0.01 && r.perimeter_drift < 0.01);
    assert_eq!(out.series.strain.len(), out.series.eta_star.len());
    assert_eq!(out.series.theta.len(), out.series.strain.len());
}

#[test]
fn a_single_vesicle_at_lambda_16_tumbles() {
    let out = Simulation::new(single(16.0)).unwrap().run(&mut ()).unwrap();
    let r = &out.result;
    assert_eq!(r.regime, Regime::Tumbling, "{r:#?}");
    assert_eq!(r.tumbling_fraction, Some(1.0));
    assert!(r.theta_mean.is_none());
    assert!(r.eta.unwrap().is_finite() && r.eta_stderr.unwrap().is_finite());
    // η(t) of a tumbling vesicle oscillates: the window was cut to whole periods.
    assert!(r.period.is_some(), "no period found");
}

/// Checkpoints at sample `at` and then cancels.
struct CheckpointThenStop {
    at: usize,
    seen: usize,
    cp: Option<Checkpoint>,
}

impl Observer for CheckpointThenStop {
    fn on_sample(&mut self, _p: &Progress) -> ControlFlow<()> {
        if self.cp.is_some() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
    fn checkpoint_due(&mut self, _p: &Progress) -> bool {
        self.seen += 1;
        self.seen == self.at
    }
    fn on_checkpoint(&mut self, c: &Checkpoint) {
        self.cp = Some(c.clone());
    }
}

#[test]
fn a_resumed_checkpoint_continues_bit_identically() {
    // Two vesicles with contrast, so flags, repulsion and IBM all carry state across the cut.
    let p = Params {
        n_vesicles: Some(2),
        lambda: 4.0,
        r0: 6.0,
        confinement: 0.25,
        aspect: 2.0,
        strain_skip: 2.0,
        strain_end: 8.0,
        snapshots: vec![3.0, 6.5],
        ..Params::default()
    };
    let full = Simulation::new(p.clone()).unwrap().run(&mut ()).unwrap();
    let mut obs = CheckpointThenStop { at: 25, seen: 0, cp: None };
    let err = Simulation::new(p).unwrap().run(&mut obs).unwrap_err();
    assert!(matches!(err, CoreError::Cancelled { .. }));
    // Through JSON, as the service stores it.
    let cp: Checkpoint = serde_json::from_str(&serde_json::to_string(&obs.cp.unwrap()).unwrap()).unwrap();
    let resumed = Simulation::resume(&cp).unwrap().run(&mut ()).unwrap();
    assert_eq!(full.series, resumed.series, "series differ after resume");
    assert_eq!(full.snapshots, resumed.snapshots, "snapshots differ after resume");
    let strip = |r: &vesicle_lbm::RunResult| {
        let mut r = r.clone();
        r.wall_seconds = 0.0;
        r.mlups = 0.0;
        r
    };
    assert_eq!(strip(&full.result), strip(&resumed.result));
}

#[test]
fn stop_converged_agrees_with_the_fixed_window_in_fewer_steps() {
    let fixed = Simulation::new(single(1.0)).unwrap().run(&mut ()).unwrap().result;
    let p = Params { stop: StopMode::Converged, min_window: 10.0, tolerance: 0.01, ..single(1.0) };
    let conv = Simulation::new(p).unwrap().run(&mut ()).unwrap().result;
    assert!(conv.stopped_early && conv.steps < fixed.steps, "converged ran {} of {} steps", conv.steps, fixed.steps);
    let (a, b) = (conv.eta.unwrap(), fixed.eta.unwrap());
    let err = conv.eta_stderr.unwrap();
    // "η within its stated error of the fixed run": two estimates of the same quantity, each
    // with its stated error (blocking ⊕ trend), agree within twice their combined errors.
    let both = err.hypot(fixed.eta_stderr.unwrap());
    assert!((a - b).abs() <= 2.0 * both, "converged {a} ± {err} vs fixed {b} ± {:?}", fixed.eta_stderr);
    assert!(err < 0.01 * a.abs());
}

#[test]
fn stop_converged_on_a_tumbling_vesicle_stops_on_whole_periods_and_keeps_the_error_it_stopped_on() {
    // Regression (fig2 at R0 = 20): `stop = converged` stopped tumbling runs on a 0.1 %
    // error from two blocks of two periods, while the result's estimate, from a re-trimmed
    // window, said 3 %. Now the error comes from at least MIN_PERIODS per-period means, and
    // the result repeats the estimate the stop was decided on.
    let tol = 0.01;
    let p = Params { stop: StopMode::Converged, min_window: 10.0, tolerance: tol, ..single(16.0) };
    let conv = Simulation::new(p).unwrap().run(&mut ()).unwrap().result;
    assert_eq!(conv.regime, Regime::Tumbling);
    assert!(conv.stopped_early, "did not converge: {conv:#?}");
    let (eta, err, period) = (conv.eta.unwrap(), conv.eta_stderr.unwrap(), conv.period.unwrap());
    assert!(err < tol * eta, "stopped at η = {eta} ± {err}, above the tolerance {tol}");
    let w = conv.window;
    let periods = (w[1] - w[0]) / period;
    assert!(periods >= 4.0 - 0.05, "window {w:?} holds {periods:.2} periods of {period}");
    // The same quantity as the fixed 30–90 window: they agree within twice the combined error.
    let fixed = Simulation::new(single(16.0)).unwrap().run(&mut ()).unwrap().result;
    let both = err.hypot(fixed.eta_stderr.unwrap());
    assert!(
        (eta - fixed.eta.unwrap()).abs() <= 2.0 * both,
        "converged {eta} ± {err} vs fixed {:?} ± {:?}",
        fixed.eta,
        fixed.eta_stderr
    );
}
