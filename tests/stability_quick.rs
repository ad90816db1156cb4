//! The CI version of `rheosweep bench stability` (issue "Robustness"): 20 corner cases of the
//! grid at R0 = 10, each capped at γt = 30 or 2·10⁵ steps. Checked against formulas computed
//! here, independently of the parameter code:
//! - a case is rejected exactly when Ma = √3·Re·ν·Ly/R0² exceeds 0.3 or κ = Re·ν²·R0/Ca
//!   exceeds the kernel's limit (3 for peskin4, 0.1 for linear2), and the reason names the key
//!   (`re` or `ca`);
//! - every other case completes (measured: no corner of this set goes unstable once it passes
//!   the checks; a regression here means a check is too loose or the numerics got worse), ran
//!   the capped number of steps, and kept its invariants: finite η* > 1 (vesicles thicken the
//!   fluid), area drift below the 5 % guard, Mach below the 0.5 guard;
//! - except the one case the full map found to blow up, linear2 at τ_in = 0.501 (below
//!   `TAU_IN_WARN`, so it carries the warning): it must end `unstable` with a named guard before
//!   the cap, which pins the path from a blow-up to a reported reason. Should it ever complete,
//!   the map and the warning need revisiting.
use rheosweep::bench::stability::{quick_grid, run, Verdict, STEP_CAP, STRAIN_CAP};
use vesicle_lbm::params::TAU_IN_WARN;
use vesicle_lbm::DeltaKernel;

#[test]
fn every_quick_case_is_rejected_for_its_reason_or_completes_with_its_invariants() {
    let cases = quick_grid();
    assert_eq!(cases.len(), 21);
    let verdicts: Vec<Verdict> = std::thread::scope(|s| {
        let half = cases.len() / 2;
        let (a, b) = cases.split_at(half);
        let ha = s.spawn(|| a.iter().map(run).collect::<Vec<_>>());
        let hb = s.spawn(|| b.iter().map(run).collect::<Vec<_>>());
        let mut v = ha.join().unwrap();
        v.extend(hb.join().unwrap());
        v
    });
    let (r0, ly) = (10.0f64, 100.0f64);
    let (mut completed, mut unstable) = (0, 0);
    for (c, v) in cases.iter().zip(&verdicts) {
        let nu = (c.tau_out - 0.5) / 3.0;
        let mach = 3f64.sqrt() * c.re * nu * ly / (r0 * r0);
        let kappa = c.re * nu * nu * r0 / c.ca;
        let kappa_limit = match c.kernel {
            DeltaKernel::Linear2 => 0.1,
            _ => 3.0,
        };
        let (too_fast, too_stiff) = (mach > 0.3, kappa > kappa_limit);
        match v {
            Verdict::Rejected { reason } => {
                assert!(too_fast || too_stiff, "{c:?} rejected without cause: {reason}");
                if too_fast {
                    assert!(reason.contains("re:") && reason.contains("Mach"), "{c:?}: {reason}");
                }
                if too_stiff {
                    assert!(reason.contains("ca:"), "{c:?}: {reason}");
                }
            }
            Verdict::Completed { steps, eta_star, area_drift, max_mach } => {
                assert!(!too_fast && !too_stiff, "{c:?} should have been rejected (Ma {mach}, κ {kappa})");
                let gamma = c.re * nu / (r0 * r0);
                let want = ((STRAIN_CAP / gamma).round() as u64).min(STEP_CAP);
                assert!((*steps as i64 - want as i64).abs() <= 1, "{c:?}: {steps} steps, cap {want}");
                assert!(eta_star.is_finite() && *eta_star > 1.0, "{c:?}: η* = {eta_star}");
                assert!(*area_drift < 0.05, "{c:?}: area drift {area_drift}");
                assert!(*max_mach < 0.5, "{c:?}: Ma {max_mach}");
                completed += 1;
            }
            Verdict::Unstable { reason, step } => {
                let tau_in = 0.5 + c.lambda * (c.tau_out - 0.5);
                assert!(
                    c.kernel == DeltaKernel::Linear2 && tau_in < TAU_IN_WARN,
                    "{c:?} went unstable ({reason} at step {step})"
                );
                let gamma = c.re * nu / (r0 * r0);
                assert!(
                    *step > 0 && (*step as f64) < STRAIN_CAP / gamma,
                    "{c:?}: unstable at step {step}, past the cap"
                );
                assert!(
                    ["non_finite", "mach", "area_drift", "perimeter_drift", "membranes_crossed", "wall_crossed"]
                        .contains(&reason.as_str()),
                    "{c:?}: reason {reason}"
                );
                unstable += 1;
            }
        }
    }
    assert!(completed >= 10, "the set must exercise running cases, not only rejections");
    assert_eq!(unstable, 1, "the known blow-up must be reported as unstable");
}
