//! Two kernel paths (instruction sets) compared in one process, block-interleaved, on the
//! paper-size coupled scene (one vesicle, R0 = 20, 200 × 200 channel, Λ = 8) and on the bare
//! periodic box: this VM's speed drifts by ±20 % between runs, so separate commands cannot
//! resolve a 5 % difference; alternating blocks of a few hundred steps and taking the median
//! of the per-pair ratios can (docs/performance.md).
//!
//! cargo run --release -p vesicle-lbm --example path_ab -- [f32|f64] [ROUNDS] [A B] [trt|bgk]
//! (paths: avx512, avx2, portable, reference; default f32 40 avx512 avx2 trt)
use std::time::Instant;
use vesicle_lbm::membrane::shape::ellipse_nodes;
use vesicle_lbm::precision::Real;
use vesicle_lbm::{
    Boundary, CollisionKind, DeltaKernel, Fluid, FluidConfig, FluidInit, KernelPath, Mechanics, Membrane, Repulsion,
    Suspension, SuspensionConfig,
};

const BLOCK: usize = 240;

fn path(name: &str) -> KernelPath {
    match name {
        "avx512" => KernelPath::Avx512,
        "avx2" => KernelPath::Avx2,
        "portable" => KernelPath::Portable,
        "reference" => KernelPath::Reference,
        _ => panic!("unknown path {name}"),
    }
}

/// The scene of `rheosweep bench run` at Λ = 8 (the derived lattice values of R0 = 20, χ = 0.2,
/// Re = 0.5, Ca = 10, τ_out = 1).
fn coupled<T: Real>(p: KernelPath, collision: CollisionKind) -> Suspension<T> {
    let (r0, tau_out, lambda) = (20.0, 1.0, 8.0);
    let nu = (tau_out - 0.5) / 3.0;
    let gamma = 0.5 * nu / (r0 * r0);
    let cfg = SuspensionConfig {
        fluid: FluidConfig {
            nx: 200,
            ny: 200,
            boundary: Boundary::Channel { lat_u_wall: gamma * 200.0 },
            collision,
            tau_out,
            tau_in: 0.5 + lambda * (tau_out - 0.5),
            lat_body_force: [0.0, 0.0],
            threads: 1,
        },
        kernel: DeltaKernel::Peskin4,
        mechanics: Mechanics { kappa: 0.027777777777777773, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: Repulsion {
            strength: 0.006944444444444444,
            cutoff: 2.0,
            wall_strength: 0.006944444444444444,
            wall_cutoff: 2.0,
        },
    };
    let m = Membrane::from_nodes(ellipse_nodes(r0, 0.8, 1.0, [100.0, 100.0], 0.5));
    let mut s = Suspension::<T>::new(cfg, vec![m], FluidInit::Shear).unwrap();
    s.fluid_mut().set_kernel_path(p).unwrap();
    s
}

fn bare<T: Real>(p: KernelPath, collision: CollisionKind) -> Fluid<T> {
    let cfg = FluidConfig {
        nx: 200,
        ny: 200,
        boundary: Boundary::PeriodicBox,
        collision,
        tau_out: 0.8,
        tau_in: 0.8,
        lat_body_force: [0.0, 0.0],
        threads: 1,
    };
    let mut f = Fluid::<T>::new(cfg).unwrap();
    f.set_kernel_path(p).unwrap();
    f
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn timed(mut step: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..BLOCK {
        step();
    }
    t.elapsed().as_secs_f64()
}

fn compare<T: Real>(rounds: usize, a: KernelPath, b: KernelPath, c: CollisionKind) {
    let (mut ca, mut cb) = (coupled::<T>(a, c), coupled::<T>(b, c));
    let (mut ka, mut kb) = (bare::<T>(a, c), bare::<T>(b, c));
    let mlups = |dt: f64| 40_000.0 * BLOCK as f64 / dt / 1e6;
    let (mut rc, mut rk, mut ma, mut mb) = (vec![], vec![], vec![], vec![]);
    for r in 0..=rounds {
        // Alternate which goes first, so that a drift within a pair does not favour one side.
        let (ta, tb) = if r % 2 == 0 {
            let ta = timed(|| {
                ca.step();
            });
            (
                ta,
                timed(|| {
                    cb.step();
                }),
            )
        } else {
            let tb = timed(|| {
                cb.step();
            });
            (
                timed(|| {
                    ca.step();
                }),
                tb,
            )
        };
        let (ua, ub) = (
            timed(|| {
                ka.step();
            }),
            timed(|| {
                kb.step();
            }),
        );
        if r > 0 {
            rc.push(ta / tb);
            rk.push(ua / ub);
            ma.push(mlups(ta));
            mb.push(mlups(tb));
        }
    }
    println!(
        "{} {} {} vs {}: coupled time ratio a/b median {:.3} (MLUPS {:.1} / {:.1}); bare kernel time ratio {:.3}; {rounds} pairs of {BLOCK} steps",
        T::NAME,
        c.name(),
        a.name(),
        b.name(),
        median(rc),
        median(ma),
        median(mb),
        median(rk)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let prec = args.first().map_or("f32", |s| s.as_str());
    let rounds = args.get(1).map_or(40, |s| s.parse().unwrap());
    let a = path(args.get(2).map_or("avx512", |s| s.as_str()));
    let b = path(args.get(3).map_or("avx2", |s| s.as_str()));
    let c = match args.get(4).map(|s| s.as_str()) {
        Some("bgk") => CollisionKind::Bgk,
        _ => CollisionKind::Trt { magic: 3.0 / 16.0 },
    };
    match prec {
        "f64" => compare::<f64>(rounds, a, b, c),
        _ => compare::<f32>(rounds, a, b, c),
    }
}
