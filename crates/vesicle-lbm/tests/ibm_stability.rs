//! Explicit-coupling stability limits (issue "Vesicles"): the largest stable bending modulus κ
//! and spring constant κ_P for each kernel, node spacing 1 and 0.5, τ_out = 1 and 0.6.
//! Long: run with `cargo test --release -p vesicle-lbm --test ibm_stability -- --ignored --nocapture`;
//! the printed table is docs/stability.md §1.
//!
//! Set-up (as numerics.md §7.2 / ibm_stability.py, there a 14×9 ellipse): a Δ = 0.9 ellipse of
//! R0 = 12 (≈ 14.1 × 9.6) in its own rest state, in a 64² periodic box at rest, TRT, 3000 steps;
//! "unstable" = max |u| > 0.05 or a non-finite value.
use vesicle_lbm::membrane::shape::ellipse_nodes;
use vesicle_lbm::{
    Boundary, CollisionKind, DeltaKernel, FluidConfig, FluidInit, Mechanics, Membrane, Repulsion, Suspension,
    SuspensionConfig,
};

fn stable(kernel: DeltaKernel, spacing: f64, tau: f64, kappa: f64, kappa_p: f64) -> bool {
    let cfg = SuspensionConfig {
        fluid: FluidConfig {
            nx: 64,
            ny: 64,
            boundary: Boundary::PeriodicBox,
            collision: CollisionKind::Trt { magic: 3.0 / 16.0 },
            tau_out: tau,
            tau_in: tau,
            lat_body_force: [0.0, 0.0],
            threads: 1,
        },
        kernel,
        mechanics: Mechanics { kappa, kappa_p, kappa_a: 0.01 },
        repulsion: Repulsion { strength: 0.0, cutoff: 2.0, wall_strength: 0.0, wall_cutoff: 2.0 },
    };
    // The ellipse is its own rest state (springs and area at rest); bending drives the flow and
    // any unstable mode grows from round-off, as in ibm_stability.py. (A start away from A0 or
    // l0 measures the size of the transient, not the explicit-coupling limit.)
    let m = Membrane::from_nodes(ellipse_nodes(12.0, 0.9, spacing, [32.0, 32.0], 0.3));
    let mut s = Suspension::<f64>::new(cfg, vec![m], FluidInit::Rest).expect("valid case");
    for step in 0..3000 {
        s.step();
        if step % 20 == 19 {
            let u = s.fluid().max_speed();
            if !u.is_finite() || u > 0.05 || !s.fluid().all_finite() {
                return false;
            }
        }
    }
    true
}

#[test]
#[ignore = "long: measures the stability map for docs/stability.md"]
fn explicit_coupling_stability_limits() {
    let kappas = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0];
    let kps = [0.3, 1.0, 3.0, 10.0, 30.0, 100.0];
    println!("| kernel | ds | τ_out | largest stable κ (κ_P = 1) | first unstable κ | largest stable κ_P (κ = 0.1) | first unstable κ_P |");
    println!("|---|---|---|---|---|---|---|");
    for kernel in [DeltaKernel::Peskin4, DeltaKernel::Peskin3, DeltaKernel::Cosine4, DeltaKernel::Linear2] {
        for spacing in [1.0, 0.5] {
            for tau in [1.0, 0.6] {
                let scan = |vals: &[f64], f: &dyn Fn(f64) -> bool| {
                    let mut last_ok = None;
                    for &v in vals {
                        if f(v) {
                            last_ok = Some(v);
                        } else {
                            return (last_ok, Some(v));
                        }
                    }
                    (last_ok, None)
                };
                let (k_ok, k_bad) = scan(&kappas, &|k| stable(kernel, spacing, tau, k, 1.0));
                let (p_ok, p_bad) = scan(&kps, &|p| stable(kernel, spacing, tau, 0.1, p));
                let show = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x}"));
                println!(
                    "| {} | {spacing} | {tau} | {} | {} | {} | {} |",
                    kernel.name(),
                    show(k_ok),
                    show(k_bad),
                    show(p_ok),
                    show(p_bad)
                );
            }
        }
    }
}
