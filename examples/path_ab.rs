//! Two kernel paths (instruction sets) compared in one process, block-interleaved, on the
//! paper-size coupled scene (one vesicle, R0 = 20, 200 × 200 channel, Λ = 8) and on the bare
//! periodic box: this VM's speed drifts by ±20 % between runs, so separate commands cannot
//! resolve a 5 % difference; alternating blocks of a few hundred steps and taking the median
//! of the per-pair ratios can (docs/performance.md).
//!
//! cargo run --release --example path_ab -- [f32|f64] [ROUNDS] [A B] [trt|bgk]
//! (paths: avx512, avx2, portable, reference; default f32 40 avx512 avx2 trt; a path with
//! `:2buf` appended sweeps with two population buffers instead of one, e.g. `avx2 avx2:2buf`)
//!
//! The coupled scene is `rheosweep bench coupled`'s (default parameters, Λ = 8), built from the
//! parameters as a run builds it; the box is `bench kernel`'s.
use rheosweep::bench::kernel::periodic_box;
use std::time::Instant;
use vesicle_lbm::precision::Real;
use vesicle_lbm::simulation::suspension_config;
use vesicle_lbm::{params::Collision, placement, Fluid, KernelPath, Params, Suspension};

const BLOCK: usize = 240;

/// One side of the comparison: a kernel path, and whether it sweeps in place.
#[derive(Clone, Copy)]
struct Side {
    path: KernelPath,
    in_place: bool,
}

impl Side {
    fn parse(spec: &str) -> Side {
        let (name, two) = spec.strip_suffix(":2buf").map_or((spec, false), |n| (n, true));
        Side { path: path(name), in_place: !two }
    }

    fn name(&self) -> String {
        format!("{}{}", self.path.name(), if self.in_place { "" } else { ":2buf" })
    }
}

fn path(name: &str) -> KernelPath {
    match name {
        "avx512" => KernelPath::Avx512,
        "avx2" => KernelPath::Avx2,
        "portable" => KernelPath::Portable,
        "reference" => KernelPath::Reference,
        _ => panic!("unknown path {name}"),
    }
}

fn coupled<T: Real>(p: Side, params: &Params) -> Suspension<T> {
    let d = params.derive().expect("valid parameters");
    let ms = placement::place(params, &d).expect("placement");
    let mut s = Suspension::<T>::new(suspension_config(params, &d), ms, params.init).unwrap();
    s.fluid_mut().set_kernel_path(p.path).unwrap();
    s.fluid_mut().set_in_place(p.in_place);
    s
}

fn bare<T: Real>(p: Side, params: &Params) -> Fluid<T> {
    let d = params.derive().expect("valid parameters");
    let mut f = periodic_box::<T>(d.lx, d.ly, params.collision_kind(), 1).unwrap();
    f.set_kernel_path(p.path).unwrap();
    f.set_in_place(p.in_place);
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

fn compare<T: Real>(rounds: usize, a: Side, b: Side, params: &Params) {
    let (mut ca, mut cb) = (coupled::<T>(a, params), coupled::<T>(b, params));
    let (mut ka, mut kb) = (bare::<T>(a, params), bare::<T>(b, params));
    let cells = (ka.grid().nx * ka.grid().ny) as f64;
    let mlups = |dt: f64| cells * BLOCK as f64 / dt / 1e6;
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
        params.collision_kind().name(),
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
    let a = Side::parse(args.get(2).map_or("avx512", |s| s.as_str()));
    let b = Side::parse(args.get(3).map_or("avx2", |s| s.as_str()));
    let mut params = Params { lambda: 8.0, ..Params::default() };
    if args.get(4).map(|s| s.as_str()) == Some("bgk") {
        params.collision = Collision::Bgk;
    }
    match prec {
        "f64" => compare::<f64>(rounds, a, b, &params),
        _ => compare::<f32>(rounds, a, b, &params),
    }
}
