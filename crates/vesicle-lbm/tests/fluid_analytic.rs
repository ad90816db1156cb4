//! The fluid core against analytic solutions (issue "Fluid core"). Every tolerance states where
//! it comes from. Geometry: fluid rows y = 0 … ny−1, walls at y = −½ and ny − ½, H = ny.
use vesicle_lbm::{Boundary, CollisionKind, Fluid, FluidConfig, NodeInit};

const TRT: CollisionKind = CollisionKind::Trt { magic: 3.0 / 16.0 };
const BGK: CollisionKind = CollisionKind::Bgk;

fn nu(tau: f64) -> f64 {
    (tau - 0.5) / 3.0
}

fn channel(nx: usize, ny: usize, tau: f64, collision: CollisionKind, u_wall: f64) -> FluidConfig {
    FluidConfig {
        nx,
        ny,
        boundary: Boundary::Channel { lat_u_wall: u_wall },
        collision,
        tau_out: tau,
        tau_in: tau,
        lat_body_force: [0.0, 0.0],
        threads: 1,
    }
}

fn column_ux(f: &Fluid<f64>) -> Vec<f64> {
    (0..f.grid().ny).map(|y| f.macroscopic(0, y).1).collect()
}

/// Steps until the velocity column changes by less than `tol` (absolute) over `chunk` steps.
/// With `chunk` ≳ the slowest decay time H²/(π²ν), the remaining error is then ≲ 2·`tol`;
/// `tol` = 1e-15 sits just above the round-off floor (~1e-16) of u ~ 1e-2.
fn run_to_steady<T: vesicle_lbm::precision::Real>(f: &mut Fluid<T>, chunk: usize, tol: f64, max_steps: usize) {
    let col = |f: &Fluid<T>| (0..f.grid().ny).map(|y| f.macroscopic(0, y).1).collect::<Vec<_>>();
    let mut prev = col(f);
    let mut steps = 0;
    loop {
        for _ in 0..chunk {
            f.step();
        }
        steps += chunk;
        let now = col(f);
        let change = prev.iter().zip(&now).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prev = now;
        assert!(steps <= max_steps, "no steady state after {steps} steps (change {change:e})");
        if change < tol {
            return;
        }
    }
}

#[test]
fn couette_wall_stress_is_eta_gamma_at_both_walls_and_profile_is_linear() {
    let (nx, ny, u_wall) = (3, 20, 0.02);
    let gamma = u_wall / ny as f64; // H = ny fluid rows (halfway bounce-back)
    for collision in [TRT, BGK] {
        for tau in [0.8, 1.0, 1.5, 10.5] {
            let mut f = Fluid::<f64>::new(channel(nx, ny, tau, collision, u_wall)).unwrap();
            f.init_rest();
            run_to_steady(&mut f, 500, 1e-15, 400_000);
            let s = f.wall_stress();
            let exact = nu(tau) * gamma;
            // Linear Couette is an exact solution of D2Q9 with halfway bounce-back (numerics.md
            // §4, [VN] to all digits); 1e-10 leaves room for round-off in a 1e-5 stress.
            for (wall, v) in [("bottom", s.bottom), ("top", s.top)] {
                assert!((v / exact - 1.0).abs() < 1e-10, "{collision:?} tau={tau} {wall}: {v:e} vs {exact:e}");
            }
            for (y, u) in column_ux(&f).iter().enumerate() {
                let ue = gamma * (y as f64 + 0.5);
                assert!((u - ue).abs() < 1e-10 * u_wall, "{collision:?} tau={tau} y={y}: {u} vs {ue}");
            }
            // The non-equilibrium stress of any row is the same number (cross-check).
            for y in [0, ny / 2, ny - 1] {
                let sr = f.row_shear_stress(y);
                assert!((sr / exact - 1.0).abs() < 1e-9, "row {y}: {sr:e} vs {exact:e}");
            }
        }
    }
}

#[test]
fn couette_with_init_shear_is_steady_from_the_first_step() {
    let (nx, ny, u_wall) = (4, 40, 0.04166);
    let gamma = u_wall / ny as f64;
    for collision in [TRT, BGK] {
        for tau in [0.8, 1.0, 1.5, 10.5] {
            let mut f = Fluid::<f64>::new(channel(nx, ny, tau, collision, u_wall)).unwrap();
            f.init_shear();
            let exact = nu(tau) * gamma;
            for step in 1..=10 {
                let s = f.step();
                // Same exactness as the converged test: the Chapman–Enskog initial state is the
                // discrete steady state (its O(γ²) parts are even in c_x and carry no shear).
                for v in [s.bottom, s.top] {
                    assert!((v / exact - 1.0).abs() < 1e-10, "{collision:?} tau={tau} step {step}: {v:e} vs {exact:e}");
                }
            }
            for (y, u) in column_ux(&f).iter().enumerate() {
                assert!((u - gamma * (y as f64 + 0.5)).abs() < 1e-10 * u_wall);
            }
        }
    }
}

#[test]
fn layered_couette_with_a_sharp_lambda_20_layer_matches_the_series_resistance() {
    // Middle layer rows 10..29 have τ_in = ½ + 20(τ_out − ½); interfaces sit halfway between
    // rows (y = 9.5 and 29.5). σ = U / Σ h_k/μ_k, profile piecewise linear.
    let (nx, ny, u_wall, tau_out) = (2, 40, 0.04, 1.0);
    let tau_in = 0.5 + 20.0 * (tau_out - 0.5);
    let (lo, hi) = (10usize, 30usize);
    for collision in [TRT, BGK] {
        let mut cfg = channel(nx, ny, tau_out, collision, u_wall);
        cfg.tau_in = tau_in;
        let mut f = Fluid::<f64>::new(cfg).unwrap();
        let g = f.grid();
        for y in lo..hi {
            for x in 0..nx {
                f.inside_mut()[g.cell(x, y)] = 1;
            }
        }
        f.flags_changed();
        assert!(f.contrast_active());
        f.init_rest();
        run_to_steady(&mut f, 1000, 1e-15, 2_000_000);
        let (mu_out, mu_in) = (nu(tau_out), nu(tau_in));
        let h_in = (hi - lo) as f64;
        let h_out = ny as f64 - h_in;
        let sigma = u_wall / (h_out / mu_out + h_in / mu_in);
        let s = f.wall_stress();
        // Exact for a planar jump mid-way between rows (numerics.md §3.3, [VN] 5e-14).
        for v in [s.bottom, s.top] {
            assert!((v / sigma - 1.0).abs() < 1e-8, "{collision:?}: {v:e} vs {sigma:e}");
        }
        let (y1, y2) = (lo as f64 - 0.5, hi as f64 - 0.5);
        let exact = |y: f64| {
            if y < y1 {
                sigma / mu_out * (y + 0.5)
            } else if y < y2 {
                sigma / mu_out * (y1 + 0.5) + sigma / mu_in * (y - y1)
            } else {
                sigma / mu_out * (y1 + 0.5) + sigma / mu_in * (y2 - y1) + sigma / mu_out * (y - y2)
            }
        };
        for (y, u) in column_ux(&f).iter().enumerate() {
            let ue = exact(y as f64);
            assert!((u - ue).abs() < 1e-8 * u_wall, "{collision:?} y={y}: {u} vs {ue}");
        }
    }
}

fn poiseuille(tau: f64, collision: CollisionKind) -> (Vec<f64>, Vec<f64>, f64) {
    let ny = 40;
    let h = ny as f64;
    let g = 0.08 * nu(tau) / (h * h); // u_max = g H²/(8ν) = 0.01
    let mut cfg = channel(2, ny, tau, collision, 0.0);
    cfg.lat_body_force = [g, 0.0];
    let mut f = Fluid::<f64>::new(cfg).unwrap();
    f.init_rest();
    run_to_steady(&mut f, 2000, 1e-15, 3_000_000);
    let exact: Vec<f64> = (0..ny)
        .map(|y| {
            let d = y as f64 + 0.5;
            g / (2.0 * nu(tau)) * d * (h - d)
        })
        .collect();
    (column_ux(&f), exact, g * h * h / (8.0 * nu(tau)))
}

#[test]
fn poiseuille_is_exact_with_trt_3_16_at_any_tau() {
    for tau in [0.8, 1.5, 20.5] {
        let (u, ue, umax) = poiseuille(tau, TRT);
        let err = u.iter().zip(&ue).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / umax;
        // Λ_TRT = 3/16 puts the halfway wall exactly mid-link for parabolic profiles
        // (numerics.md §3.3: 1e-11 [VN]); 1e-8 bounds the steady-state cut-off as well.
        assert!(err < 1e-8, "TRT tau={tau}: rel. error {err:e}");
    }
}

#[test]
fn poiseuille_with_bgk_slips_by_the_known_amount() {
    // BGK is TRT with Λ = (τ − ½)²; halfway bounce-back then gives the parabola plus a uniform
    // slip u_s/u_max = (16/3)(Λ − 3/16)/H² (numerics.md §3.3: 1.33 at τ = 20.5, H = 40). This
    // is why TRT is the default.
    let h = 40.0;
    for tau in [0.8, 1.5, 20.5] {
        let (u, ue, umax) = poiseuille(tau, BGK);
        let slips: Vec<f64> = u.iter().zip(&ue).map(|(a, b)| (a - b) / umax).collect();
        let lam = (tau - 0.5) * (tau - 0.5);
        let predicted = 16.0 / 3.0 * (lam - 3.0 / 16.0) / (h * h);
        for s in &slips {
            // The slip is uniform and equal to the prediction to round-off-level relative error
            // (both are exact solutions of the discrete problem; 1e-6 covers the steady cut-off).
            assert!((s - predicted).abs() < 1e-6 * predicted.abs().max(1e-3), "tau={tau}: slip {s:e} vs {predicted:e}");
        }
    }
}

fn taylor_green_error(n: usize) -> f64 {
    let tau = 0.8;
    let nu = nu(tau);
    let u0 = 0.04 * 16.0 / n as f64; // diffusive scaling: u ∝ Δx
    let k = 2.0 * std::f64::consts::PI / n as f64;
    let steps = n * n / 16; // t ∝ N², decay factor exp(−2νk²t) = e^(−0.49)
    let cfg = FluidConfig {
        nx: n,
        ny: n,
        boundary: Boundary::PeriodicBox,
        collision: TRT,
        tau_out: tau,
        tau_in: tau,
        lat_body_force: [0.0, 0.0],
        threads: 1,
    };
    let mut f = Fluid::<f64>::new(cfg).unwrap();
    f.init_with(|x, y| {
        let (x, y) = (x as f64, y as f64);
        let (cx, sx, cy, sy) = ((k * x).cos(), (k * x).sin(), (k * y).cos(), (k * y).sin());
        let p = -0.25 * u0 * u0 * ((2.0 * k * x).cos() + (2.0 * k * y).cos());
        NodeInit {
            rho: 1.0 + 3.0 * p,
            u: [-u0 * cx * sy, u0 * sx * cy],
            grad: [[u0 * k * sx * sy, u0 * k * cx * cy], [-u0 * k * cx * cy, -u0 * k * sx * sy]],
        }
    });
    for _ in 0..steps {
        f.step();
    }
    let decay = (-2.0 * nu * k * k * steps as f64).exp();
    let (mut num, mut den) = (0.0, 0.0);
    for y in 0..n {
        for x in 0..n {
            let (_, ux, uy) = f.macroscopic(x, y);
            let (xf, yf) = (x as f64, y as f64);
            let ex = -u0 * (k * xf).cos() * (k * yf).sin() * decay;
            let ey = u0 * (k * xf).sin() * (k * yf).cos() * decay;
            num += (ux - ex).powi(2) + (uy - ey).powi(2);
            den += ex * ex + ey * ey;
        }
    }
    (num / den).sqrt()
}

#[test]
fn taylor_green_decay_converges_at_second_order() {
    let ns = [16usize, 32, 64, 128];
    let errs: Vec<f64> = ns.iter().map(|&n| taylor_green_error(n)).collect();
    // Least-squares slope of log(error) against log(N).
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
    let slope = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    // LBM is second order in Δx under diffusive scaling; ±0.2 allows the pre-asymptotic
    // curvature of a four-point fit.
    assert!((-slope - 2.0).abs() < 0.2, "order {:.3} (errors {errs:?})", -slope);
}

#[test]
fn guo_corrected_stress_vanishes_under_a_homogeneous_force() {
    // A uniformly forced, uniform fluid has no deviatoric stress. Without the Guo correction
    // −½(1 − 1/2τ)(F u + u F) the f_neq estimate is off by O(τ F u) (−1e-7, numerics.md §4b).
    for collision in [TRT, BGK] {
        for tau in [0.8, 1.5] {
            let cfg = FluidConfig {
                nx: 3,
                ny: 3,
                boundary: Boundary::PeriodicBox,
                collision,
                tau_out: tau,
                tau_in: tau,
                lat_body_force: [3e-5, -2e-5],
                threads: 1,
            };
            let mut f = Fluid::<f64>::new(cfg).unwrap();
            f.init_with(|_, _| NodeInit { rho: 1.0, u: [0.03, 0.01], grad: [[0.0; 2]; 2] });
            for _ in 0..200 {
                f.step();
            }
            let s = f.row_shear_stress(1);
            // Compare with the size of the term the correction removes (~1e-7): round-off only.
            assert!(s.abs() < 1e-14, "{collision:?} tau={tau}: sigma = {s:e}");
        }
    }
}

#[test]
fn f32_couette_wall_stress_agrees_with_f64() {
    let (nx, ny, u_wall, tau) = (4, 40, 0.04166, 1.0);
    let cfg = channel(nx, ny, tau, TRT, u_wall);
    let mut a = Fluid::<f64>::new(cfg).unwrap();
    let mut b = Fluid::<f32>::new(cfg).unwrap();
    a.init_rest();
    b.init_rest();
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        let (sa, sb) = (a.step(), b.step());
        worst = worst.max((sa.mean() - sb.mean()).abs());
    }
    let exact = nu(tau) * u_wall / ny as f64;
    // Shifted f32 populations carry |h| ≲ 1e-2 with ε = 6e-8, i.e. ~1e-9 absolute per value;
    // the stress (1.7e-4) is a sum of a few such values: 1e-4 relative is ~20× that budget.
    assert!(worst / exact < 1e-4, "f32 vs f64 wall stress differ by {:e} relative", worst / exact);
    let final_rel = (b.wall_stress().mean() / exact - 1.0).abs();
    assert!(final_rel < 1e-4, "f32 steady stress off by {final_rel:e}");
}

#[test]
fn mass_is_conserved_to_round_off_over_10k_steps() {
    // Channel with a moving wall, a body force, a force field and a contrast layer: every
    // ingredient of the step. Collision conserves mass exactly, Ladd's term sums to zero over
    // the three links of a node, Guo's source has zero mass; only round-off remains
    // (~1e-18 per node per step, random walk over 1.6e7 updates ≪ 1e-13 relative).
    let mut cfg = channel(40, 40, 0.9, TRT, 0.05);
    cfg.tau_in = 5.0;
    cfg.lat_body_force = [1e-6, 0.0];
    let mut f = Fluid::<f64>::new(cfg).unwrap();
    let g = f.grid();
    for y in 12..25 {
        for x in 5..20 {
            f.inside_mut()[g.cell(x, y)] = 1;
        }
    }
    f.flags_changed();
    for y in 15..19 {
        f.force_mut().add(10, y, 1e-4, -2e-4);
        f.force_mut().add(11, y, -1e-4, 2e-4);
    }
    f.init_shear();
    let m0 = f.total_mass();
    for _ in 0..10_000 {
        f.step();
    }
    let m1 = f.total_mass();
    assert!(((m1 - m0) / m0).abs() < 1e-13, "mass drift {:e}", (m1 - m0) / m0);
}

#[test]
fn threads_do_not_change_a_single_bit() {
    let mut cfg = channel(33, 24, 0.9, TRT, 0.05);
    cfg.tau_in = 3.0;
    let run = |threads: usize| {
        let mut c = cfg;
        c.threads = threads;
        let mut f = Fluid::<f64>::new(c).unwrap();
        let g = f.grid();
        for y in 8..16 {
            for x in 3..12 {
                f.inside_mut()[g.cell(x, y)] = 1;
            }
        }
        f.flags_changed();
        f.force_mut().add(7, 12, 1e-4, 1e-4);
        f.init_shear();
        let mut s = Vec::new();
        for _ in 0..300 {
            s.push(f.step());
        }
        (f.populations().to_vec(), s)
    };
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert!(a == b && sa == sb, "threaded sweep differs from the serial one");
}

#[test]
fn flagged_path_with_all_nodes_inside_equals_the_uniform_path() {
    // The uniform-τ fast path and the two-viscosity path must agree bit for bit when every
    // node has the same τ (reference-path equivalence of the CONTRAST variant).
    let tau = 1.7;
    let mut a_cfg = channel(17, 12, 1.0, TRT, 0.03);
    a_cfg.tau_in = tau;
    let b_cfg = channel(17, 12, tau, TRT, 0.03);
    let mut a = Fluid::<f64>::new(a_cfg).unwrap();
    let mut b = Fluid::<f64>::new(b_cfg).unwrap();
    a.inside_mut().fill(1);
    a.flags_changed();
    assert!(a.contrast_active() && !b.contrast_active());
    for fl in [&mut a, &mut b] {
        fl.force_mut().add(4, 5, 2e-4, -1e-4);
        fl.init_shear();
    }
    for _ in 0..200 {
        assert_eq!(a.step(), b.step());
    }
    assert!(a.populations() == b.populations());
}
