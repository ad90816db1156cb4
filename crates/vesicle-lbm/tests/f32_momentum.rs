//! f32 collisions must not bias the momentum (vesicle-lbm 0.4.0; docs/performance.md, "f32
//! momentum bias"). Up to 0.3.0 every f32 collision scaled the momentum by about 1 + ε/2
//! (ε = 2⁻²⁴ ≈ 6e-8, the unit round-off): the odd equilibrium was 3wρ (c·u) with u = J·fl(1/ρ),
//! and 2·fl(1/3) + 4·fl(1/12) ≠ 1. Over the H²/ν steps of a channel this acted like a body
//! force ∝ u and moved the f32 η of a vesicle by 1.8 % at R0 = 20.
use vesicle_lbm::precision::Real;
use vesicle_lbm::{Boundary, CollisionKind, Fluid, FluidConfig, NodeInit};

const TRT: CollisionKind = CollisionKind::Trt { magic: 3.0 / 16.0 };

/// Relative change of the total x momentum per step of a periodic shear wave
/// u_x = u0 + 0.01 sin(2πy/n) with density ripples, over `steps` steps.
fn momentum_drift_per_step<T: Real>(collision: CollisionKind, tau: f64, steps: usize) -> f64 {
    let n = 96;
    let cfg = FluidConfig {
        nx: n,
        ny: n,
        boundary: Boundary::PeriodicBox,
        collision,
        tau_out: tau,
        tau_in: tau,
        lat_body_force: [0.0, 0.0],
        threads: 1,
    };
    let mut f = Fluid::<T>::new(cfg).unwrap();
    let k = std::f64::consts::TAU / n as f64;
    f.init_with(|x, y| NodeInit {
        rho: 1.0 + 1e-4 * (0.3 * x as f64).sin() + 2e-4 * (k * y as f64).cos(),
        u: [0.02 + 0.01 * (k * y as f64).sin(), 0.0],
        grad: [[0.0; 2]; 2],
    });
    let momentum = |f: &Fluid<T>| {
        let g = f.grid();
        let mut s = 0.0;
        for y in 0..g.ny {
            for x in 0..g.nx {
                let (rho, ux, _) = f.macroscopic(x, y);
                s += rho * ux;
            }
        }
        s
    };
    let m0 = momentum(&f);
    for _ in 0..steps {
        f.step();
    }
    (momentum(&f) - m0) / m0 / steps as f64
}

#[test]
fn f32_collisions_keep_the_momentum_of_a_shear_wave() {
    for collision in [TRT, CollisionKind::Bgk] {
        for tau in [0.6, 0.8, 1.0, 1.5] {
            let b32 = momentum_drift_per_step::<f32>(collision, tau, 300);
            // A wrong constant or ρ·fl(1/ρ) ≠ 1 biases every collision by a fixed fraction of
            // ε = 6e-8 (0.3.0: +0.11ε to +0.45ε per step here, i.e. 6.9e-9 to 2.7e-8). The
            // rounding of the products by the fixed factors 1/3 and 1/12 that remains is not
            // zero on average either, but smaller: measured at most 0.05ε (2.8e-9). The bound
            // ε/16 lies between the two.
            let eps = f32::EPSILON as f64 / 2.0; // unit round-off 2⁻²⁴
            let bound = eps / 16.0;
            assert!(
                b32.abs() < bound,
                "{collision:?} τ = {tau}: f32 momentum drifts by {b32:e} per step (bound {bound:e})"
            );
        }
    }
}

#[test]
fn f32_and_f64_agree_on_the_wall_stress_of_a_sheared_vesicle() {
    use vesicle_lbm::params::{Params, Precision};
    use vesicle_lbm::simulation::Simulation;
    // One vesicle at R0 = 10 (100² channel), Λ = 1, 2400 steps (γt = 2).
    let run = |precision| {
        let p = Params { lambda: 1.0, r0: 10.0, strain_skip: 1.0, strain_end: 2.0, precision, ..Params::default() };
        let mut s = Simulation::new(p).unwrap();
        let out = s.run(&mut ()).unwrap();
        (out.result.eta_star, out.result.steps as f64)
    };
    let (e64, steps) = run(Precision::F64);
    let (e32, _) = run(Precision::F32);
    let rel = (e32 / e64 - 1.0).abs();
    // A momentum bias b per step shifts the flow, and with it the wall stress, by about b·N
    // over N steps. 0.3.0's bias (≈ ε/2 per step) gave 1.0e-4 here; the bound allows ε/8 per
    // step (twice the shear-wave test's bound), 1.8e-5; measured 1.3e-5.
    let bound = steps * (f32::EPSILON as f64 / 2.0) / 8.0;
    assert!(rel < bound, "f32 η* = {e32}, f64 η* = {e64}: {rel:e} apart (bound {bound:e})");
}
