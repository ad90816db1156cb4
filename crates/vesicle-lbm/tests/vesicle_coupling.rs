//! Vesicles coupled to the fluid (issue "Vesicles"): IBM invariants, relaxation, advection,
//! tank-treading and tumbling. Lattice values are set directly here (no dimensionless front end).
use vesicle_lbm::field::Grid;
use vesicle_lbm::forcing::ForceField;
use vesicle_lbm::ibm::{interpolate::interpolate, spread::spread};
use vesicle_lbm::membrane::shape::ellipse_nodes;
use vesicle_lbm::observables::inclination::inclination_deg;
use vesicle_lbm::{
    Boundary, CollisionKind, DeltaKernel, FluidConfig, FluidInit, Mechanics, Membrane, Repulsion, Suspension,
    SuspensionConfig,
};

const KERNELS: [DeltaKernel; 4] =
    [DeltaKernel::Peskin4, DeltaKernel::Peskin3, DeltaKernel::Linear2, DeltaKernel::Cosine4];
const TRT: CollisionKind = CollisionKind::Trt { magic: 3.0 / 16.0 };
const NO_REPULSION: Repulsion = Repulsion { strength: 0.0, cutoff: 2.0, wall_strength: 0.0, wall_cutoff: 2.0 };

/// Nodes scattered over the channel (fluid rows 0 … 19, wall planes at −½ and 19.5): across the
/// periodic seam and within a kernel width of both walls (where weights are clipped and
/// renormalised).
fn test_membrane() -> Membrane {
    let pos: Vec<[f64; 2]> = (0..60)
        .map(|k| {
            let t = k as f64 * 0.37;
            [-3.0 + 37.0 * (t.sin() * 0.5 + 0.5), -0.4 + 19.8 * ((1.3 * t).cos() * 0.5 + 0.5)]
        })
        .collect();
    let mut m = Membrane::from_nodes(pos);
    for (k, f) in m.force.iter_mut().enumerate() {
        *f = [(k as f64 * 0.9).sin() * 1e-3, (k as f64 * 1.7).cos() * 1e-3];
    }
    m
}

#[test]
fn spreading_conserves_the_total_force_exactly_for_every_kernel() {
    let grid = Grid { nx: 32, ny: 20 };
    for boundary in [Boundary::Channel { lat_u_wall: 0.0 }, Boundary::PeriodicBox] {
        for k in KERNELS {
            let m = test_membrane();
            let mut field = ForceField::<f64>::new(grid);
            spread(&m, k, &grid, &boundary, &mut field);
            let (sx, sy) = field.total();
            let ex: f64 = m.force.iter().map(|f| f[0]).sum();
            let ey: f64 = m.force.iter().map(|f| f[1]).sum();
            let scale: f64 = m.force.iter().map(|f| f[0].abs() + f[1].abs()).sum();
            // Σ_x W = 1 for every node (also after clipping at the walls): round-off only.
            assert!((sx - ex).abs() < 1e-14 * scale && (sy - ey).abs() < 1e-14 * scale, "{k:?} {boundary:?}");
        }
    }
}

#[test]
fn interpolating_a_uniform_flow_is_exact_for_every_kernel() {
    let grid = Grid { nx: 32, ny: 20 };
    let (u0, v0) = (0.0123, -0.0045);
    let ux = vec![u0; grid.cells()];
    let uy = vec![v0; grid.cells()];
    for boundary in [Boundary::Channel { lat_u_wall: 0.0 }, Boundary::PeriodicBox] {
        for k in KERNELS {
            let mut m = test_membrane();
            interpolate(&mut m, k, &grid, &boundary, |x, y| (ux[grid.cell(x, y)], uy[grid.cell(x, y)]));
            for v in &m.vel {
                assert!((v[0] - u0).abs() < 1e-16 && (v[1] - v0).abs() < 1e-16, "{k:?} {boundary:?}: {v:?}");
            }
        }
    }
}

fn periodic_box(n: usize, tau: f64) -> FluidConfig {
    FluidConfig {
        nx: n,
        ny: n,
        boundary: Boundary::PeriodicBox,
        collision: TRT,
        tau_out: tau,
        tau_in: tau,
        lat_body_force: [0.0, 0.0],
        threads: 1,
    }
}

#[test]
fn a_vesicle_relaxing_at_rest_loses_energy_and_keeps_area_and_perimeter() {
    // An ellipse with a three-fold bump relaxes in a fluid at rest (κ well inside the φ4
    // stability range of docs/stability.md).
    let r0 = 10.0;
    let base = ellipse_nodes(r0, 0.8, 1.0, [32.0, 32.0], 0.4);
    let pos: Vec<[f64; 2]> = base
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - 32.0, p[1] - 32.0);
            let s = 1.0 + 0.06 * (3.0 * dy.atan2(dx)).cos();
            [32.0 + s * dx, 32.0 + s * dy]
        })
        .collect();
    let cfg = SuspensionConfig {
        fluid: periodic_box(64, 1.0),
        kernel: DeltaKernel::Peskin4,
        mechanics: Mechanics { kappa: 0.05, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: NO_REPULSION,
    };
    let e_ellipse = Membrane::from_nodes(base.clone()).energy(&cfg.mechanics);
    let mut s = Suspension::<f64>::new(cfg, vec![Membrane::from_nodes(pos)], FluidInit::Rest).unwrap();
    let (a0, p0) = (s.membranes()[0].area0, s.membranes()[0].perimeter0);
    let e0 = s.membrane_energy();
    let mut prev = e0;
    let mut worst_rise: f64 = 0.0;
    for _ in 0..100 {
        for _ in 0..100 {
            s.step();
        }
        let e = s.membrane_energy();
        worst_rise = worst_rise.max((e - prev) / e0);
        prev = e;
    }
    // The fluid's kinetic energy is not in E, so inertia may push E up by acoustic amounts;
    // anything above 1e-9 of E0 is a sign or gradient error.
    assert!(worst_rise < 1e-9, "energy rose by {worst_rise:e} of E0");
    eprintln!("relaxation: E0 = {e0:e}, E_end = {prev:e}, E(unperturbed ellipse) = {e_ellipse:e}");
    // Falls overall: most of the bump's excess over the plain ellipse is gone.
    assert!(prev - e_ellipse < 0.5 * (e0 - e_ellipse), "energy fell only from {e0:e} to {prev:e}");
    let m = &s.membranes()[0];
    let (da, dp) = ((m.area() / a0 - 1.0).abs(), (m.perimeter() / p0 - 1.0).abs());
    assert!(da < 5e-3 && dp < 5e-3, "area drift {da:e}, perimeter drift {dp:e}");
}

#[test]
fn a_vesicle_in_a_uniformly_moving_periodic_box_moves_with_the_fluid() {
    let (u0, v0) = (0.01, -0.004);
    let cfg = SuspensionConfig {
        fluid: periodic_box(48, 0.8),
        kernel: DeltaKernel::Peskin4,
        mechanics: Mechanics { kappa: 0.02, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: NO_REPULSION,
    };
    let m = Membrane::from_nodes(ellipse_nodes(8.0, 0.9, 1.0, [24.0, 24.0], 0.3));
    let c0 = m.centroid();
    let mut s = Suspension::<f64>::new(cfg, vec![m], FluidInit::Rest).unwrap();
    s.fluid_mut().init_with(|_, _| vesicle_lbm::NodeInit { rho: 1.0, u: [u0, v0], grad: [[0.0; 2]; 2] });
    let steps = 4000; // 40 lu of travel: across the periodic seam in x
    for _ in 0..steps {
        s.step();
    }
    let c1 = s.membranes()[0].centroid();
    let (dx, dy) = (c1[0] - c0[0] - u0 * steps as f64, c1[1] - c0[1] - v0 * steps as f64);
    // Internal forces sum to zero, so the fluid keeps its mean momentum and the vesicle is
    // carried along; what remains is the slow relaxation of the Δ = 0.9 ellipse (centroid fixed
    // by symmetry up to O(Ma²) Galilean defects of D2Q9): 1e-3 of the 40 lu travelled.
    let travel = (u0 * u0 + v0 * v0).sqrt() * steps as f64;
    assert!(dx.hypot(dy) < 1e-3 * travel, "centroid off by ({dx:e}, {dy:e}) after {travel} lu");
}

/// One vesicle (R0 = 8, Δ = 0.8) in a χ = 0.2 channel (Ly = Lx = 40) at Re = 0.5, Ca = 10,
/// τ_out = 1 — the study's groups at a coarse resolution, lattice values derived by hand.
fn shear_case(lambda: f64) -> (Suspension<f64>, f64) {
    let (r0, ly, tau_out) = (8.0, 40usize, 1.0);
    let nu = (tau_out - 0.5) / 3.0;
    let gamma = 0.5 * nu / (r0 * r0);
    let kappa = nu * gamma * r0 * r0 * r0 / 10.0;
    let cfg = SuspensionConfig {
        fluid: FluidConfig {
            nx: ly,
            ny: ly,
            boundary: Boundary::Channel { lat_u_wall: gamma * ly as f64 },
            collision: TRT,
            tau_out,
            tau_in: 0.5 + lambda * (tau_out - 0.5),
            lat_body_force: [0.0, 0.0],
            threads: 1,
        },
        kernel: DeltaKernel::Peskin4,
        mechanics: Mechanics { kappa, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: Repulsion { strength: 0.0, cutoff: 2.0, wall_strength: 1e-3, wall_cutoff: 2.0 },
    };
    let m = Membrane::from_nodes(ellipse_nodes(r0, 0.8, 1.0, [20.0, 19.5], 45f64.to_radians()));
    (Suspension::new(cfg, vec![m], FluidInit::Shear).unwrap(), gamma)
}

/// θ(t) sampled every 0.5 strain units up to `strain`, unwrapped (θ is π-periodic).
fn angles(s: &mut Suspension<f64>, gamma: f64, strain: f64) -> Vec<f64> {
    let every = (0.5 / gamma).round() as usize;
    let samples = (strain / 0.5) as usize;
    let mut out: Vec<f64> = Vec::new();
    for _ in 0..samples {
        for _ in 0..every {
            s.step();
        }
        let th = inclination_deg(&s.membranes()[0].pos);
        let th = match out.last() {
            Some(&prev) => th + 180.0 * ((prev - th) / 180.0).round(),
            None => th,
        };
        out.push(th);
    }
    out
}

#[test]
fn a_vesicle_at_lambda_1_tank_treads_at_a_steady_positive_angle() {
    let (mut s, gamma) = shear_case(1.0);
    let th = angles(&mut s, gamma, 40.0);
    let window = &th[th.len() / 2..]; // strain 20 … 40
    let mean = window.iter().sum::<f64>() / window.len() as f64;
    let sd = (window.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / window.len() as f64).sqrt();
    // DESIGN.md §4: tank-treading = no half-turn and sd(θ) < 5°; steady TT angles in 2D lie in
    // (0°, 45°) (numerics.md §5).
    assert!(th.last().unwrap() - th[0] > -180.0, "it tumbled: {th:?}");
    assert!(sd < 5.0 && mean > 0.0 && mean < 45.0, "θ mean {mean:.2}°, sd {sd:.2}° ({window:?})");
}

#[test]
fn a_vesicle_at_lambda_16_tumbles() {
    let (mut s, gamma) = shear_case(16.0);
    let th = angles(&mut s, gamma, 60.0);
    let drop = th[0] - th.iter().cloned().fold(f64::INFINITY, f64::min);
    // Tumbling: the unwrapped angle keeps decreasing, through −90°, by at least a half turn
    // (DESIGN.md §4; the study's Λ_c ≈ 7.8 at χ = 0.2).
    assert!(drop >= 180.0, "θ fell only {drop:.1}° from 45°: {th:?}");
    let a = (0.25 * th.len() as f64) as usize;
    assert!(th[th.len() - 1] < th[a], "θ does not keep decreasing");
}

/// Regression: moving the nodes with the fused kernel's pre-collision velocity (which sees the
/// force of the step only by half, i.e. a one-step lag) made this case blow up within 120 steps
/// (|u| ~ 0.5); with the post-stream velocity of DESIGN.md §3 it relaxes quietly (|u| ~ 5e-4).
#[test]
fn lagged_velocity_regression_linear2_kernel_stays_stable() {
    let cfg = SuspensionConfig {
        fluid: periodic_box(64, 1.0),
        kernel: DeltaKernel::Linear2,
        mechanics: Mechanics { kappa: 0.03, kappa_p: 1.0, kappa_a: 0.01 },
        repulsion: NO_REPULSION,
    };
    let m = Membrane::from_nodes(ellipse_nodes(12.0, 0.9, 1.0, [32.0, 32.0], 0.3));
    let mut s = Suspension::<f64>::new(cfg, vec![m], FluidInit::Rest).unwrap();
    for _ in 0..1000 {
        s.step();
    }
    let u = s.fluid().max_speed();
    assert!(u < 2e-3, "max |u| = {u:e}");
}

/// Eight vesicles pressed together in a 48 × 40 channel (or periodic box) at Λ = 5 with
/// repulsion between them and from the walls, two of them across the periodic seam.
fn crowded<T: vesicle_lbm::precision::Real>(periodic: bool, kernel: DeltaKernel) -> Suspension<T> {
    let (r0, tau_out) = (5.0, 1.0);
    let nu = (tau_out - 0.5) / 3.0;
    let gamma = 0.5 * nu / (r0 * r0);
    let cfg = SuspensionConfig {
        fluid: FluidConfig {
            nx: 48,
            ny: 40,
            boundary: if periodic { Boundary::PeriodicBox } else { Boundary::Channel { lat_u_wall: gamma * 40.0 } },
            collision: TRT,
            tau_out,
            tau_in: 0.5 + 5.0 * (tau_out - 0.5),
            lat_body_force: [0.0, 0.0],
            threads: 1,
        },
        kernel,
        mechanics: Mechanics { kappa: 0.01, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: Repulsion { strength: 5e-3, cutoff: 2.0, wall_strength: 5e-3, wall_cutoff: 2.0 },
    };
    let centres =
        [[2.0, 8.0], [13.5, 8.5], [25.0, 7.5], [36.5, 8.0], [46.0, 19.0], [8.0, 19.5], [19.0, 31.0], [31.0, 30.5]];
    let ms = centres
        .iter()
        .enumerate()
        // In the periodic box the lowest row of vesicles also straddles the y seam.
        .map(|(k, c)| {
            let c = if periodic { [c[0], c[1] - 7.0] } else { *c };
            Membrane::from_nodes(ellipse_nodes(r0, 0.8, 1.0, c, (20.0 * k as f64).to_radians()))
        })
        .collect();
    Suspension::new(cfg, ms, FluidInit::Shear).unwrap()
}

#[test]
fn the_coupled_step_equals_its_reference_path_bit_for_bit() {
    // `step` culls the repulsion's node pairs, computes the stencils eight nodes at a time,
    // keeps them for the interpolation and prefills the velocities of the blocks the
    // spreading wrote (`Fluid::prefill_forced`); `step_reference` does none of that. 400
    // steps: the repulsion is active from the start
    // (centres 11.5 apart for axes of about 2 × 6.1) and the vesicles move by a node gap.
    // Channel and periodic box (rows wrap), f64 and f32.
    // Peskin4 stencils are 4 × 4 (the fixed spreading and interpolation loops); peskin3's
    // are 3 × 3 (the general loops of the kept-stencil path).
    same_as_reference::<f64>(false, DeltaKernel::Peskin4, true);
    same_as_reference::<f64>(true, DeltaKernel::Peskin4, true);
    same_as_reference::<f32>(false, DeltaKernel::Peskin4, true);
    same_as_reference::<f64>(false, DeltaKernel::Peskin3, true);
    same_as_reference::<f64>(true, DeltaKernel::Peskin4, false);
}

#[test]
fn the_mach_guard_s_max_speed_through_the_memo_equals_the_scalar_sweep() {
    // `Fluid::max_speed_memo` (the sample's Mach guard) prefills the whole velocity memo and
    // takes √ of the largest u²; `max_speed` computes every node's speed and takes the largest.
    // Equal to the bit, under forces, walls and the periodic seams, f64 and f32.
    fn check<T: vesicle_lbm::precision::Real>(periodic: bool) {
        let mut s = crowded::<T>(periodic, DeltaKernel::Peskin4);
        for _ in 0..50 {
            s.step();
        }
        let scalar = s.fluid().max_speed();
        assert!(scalar > 0.0);
        assert_eq!(s.fluid_mut().max_speed_memo().to_bits(), scalar.to_bits());
    }
    check::<f64>(false);
    check::<f64>(true);
    check::<f32>(false);
}

fn same_as_reference<T: vesicle_lbm::precision::Real>(periodic: bool, kernel: DeltaKernel, one_buffer: bool) {
    let (mut fast, mut slow) = (crowded::<T>(periodic, kernel), crowded::<T>(periodic, kernel));
    fast.fluid_mut().set_in_place(one_buffer);
    assert_eq!(fast.fluid().in_place(), one_buffer);
    for _ in 0..400 {
        let (a, b) = (fast.step(), slow.step_reference());
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    // Every node a full stencil read was prefilled: none computed on demand (the peskin3
    // stencils take the general loops, which do not count).
    if kernel == DeltaKernel::Peskin4 {
        assert_eq!(fast.fluid().prefill_misses(), 0, "stencil nodes outside the prefilled blocks");
    }
    let bits = |s: &Suspension<T>| -> Vec<u64> {
        let mut v: Vec<u64> = s.fluid().populations().iter().map(|x| x.to_f64().to_bits()).collect();
        for m in s.membranes() {
            v.extend(m.pos.iter().flat_map(|p| [p[0].to_bits(), p[1].to_bits()]));
        }
        v
    };
    assert!(
        bits(&fast) == bits(&slow),
        "the fast step left its reference path (periodic: {periodic}, {kernel:?}, one buffer: {one_buffer})"
    );
    // And the repulsion did act: some nodes are closer than the cut-off to another vesicle.
    let ms = fast.membranes();
    let close = ms.iter().enumerate().any(|(i, a)| {
        ms[i + 1..].iter().any(|b| {
            a.pos.iter().any(|p| {
                b.pos.iter().any(|q| {
                    ((p[0] - q[0]).rem_euclid(48.0).min((q[0] - p[0]).rem_euclid(48.0))).hypot(p[1] - q[1]) < 2.0
                })
            })
        })
    });
    assert!(close, "no two vesicles within the repulsion's reach");
}
