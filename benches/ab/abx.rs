//! In-process A/B of two versions of vesicle-lbm (`new`: this checkout, `old`: a base commit;
//! benches/ab/ab.sh builds it): the same run stepped by each in alternating sample blocks, in
//! ABBA order so that a drift of the host's speed cancels. Prints the total time of each, their
//! ratio, the median of the block pairs' ratios, and whether both ended in the same state.
//! abx ROUNDS 'PARAMS_JSON'
//! abx ROUNDS box:PRECISION:COLLISION:NX:NY:STEPS[:PATH] — the fluid alone, the periodic box of
//! `bench kernel` (STEPS steps per block), for changes to the kernel; PATH (avx512, avx2,
//! portable) forces a kernel path in both, else each takes the CPU's widest.
use std::ops::ControlFlow;
use std::time::Instant;

struct One;
impl new::Observer for One {
    fn on_sample(&mut self, _: &new::Progress) -> ControlFlow<()> {
        ControlFlow::Break(())
    }
}
impl old::Observer for One {
    fn on_sample(&mut self, _: &old::Progress) -> ControlFlow<()> {
        ControlFlow::Break(())
    }
}

/// Times `block(true)` (new) and `block(false)` (old) in `rounds` pairs, alternately first
/// (ABBA), after one pair not counted (warm-up). Returns the total seconds of each and the
/// pairs' old/new ratios, sorted.
fn abba(rounds: usize, mut block: impl FnMut(bool)) -> (f64, f64, Vec<f64>) {
    let (mut tn, mut to) = (0.0, 0.0);
    let mut ratios = vec![];
    for r in 0..rounds + 1 {
        let order = if r % 2 == 0 { [true, false] } else { [false, true] };
        let (mut cn, mut co) = (0.0, 0.0);
        for is_new in order {
            let t = Instant::now();
            block(is_new);
            let dt = t.elapsed().as_secs_f64();
            if is_new {
                cn = dt
            } else {
                co = dt
            }
        }
        if r > 0 {
            tn += cn;
            to += co;
            ratios.push(co / cn);
        }
    }
    ratios.sort_by(f64::total_cmp);
    (tn, to, ratios)
}

/// The periodic box of `bench kernel` (τ = 0.8, a gentle initial flow) in both versions.
macro_rules! fluid_box {
    ($krate:ident, $t:ty, $coll:expr, $nx:expr, $ny:expr, $path:expr) => {{
        let collision =
            if $coll == "bgk" { $krate::CollisionKind::Bgk } else { $krate::CollisionKind::Trt { magic: 0.1875 } };
        let cfg = $krate::FluidConfig {
            nx: $nx,
            ny: $ny,
            boundary: $krate::Boundary::PeriodicBox,
            collision,
            tau_out: 0.8,
            tau_in: 0.8,
            lat_body_force: [0.0, 0.0],
            threads: 1,
        };
        let mut f = $krate::Fluid::<$t>::new(cfg).unwrap();
        match $path {
            Some("avx2") => f.set_kernel_path($krate::KernelPath::Avx2).unwrap(),
            Some("portable") => f.set_kernel_path($krate::KernelPath::Portable).unwrap(),
            Some("avx512") => f.set_kernel_path($krate::KernelPath::Avx512).unwrap(),
            _ => {}
        }
        f.init_with(|x, y| $krate::NodeInit {
            rho: 1.0,
            u: [0.01 * ((y as f64) * 0.1).sin(), 0.01 * ((x as f64) * 0.1).cos()],
            grad: [[0.0; 2]; 2],
        });
        f
    }};
}

macro_rules! box_ab {
    ($t:ty, $coll:expr, $nx:expr, $ny:expr, $steps:expr, $rounds:expr, $path:expr) => {{
        let mut fnew = fluid_box!(new, $t, $coll, $nx, $ny, $path);
        let mut fold = fluid_box!(old, $t, $coll, $nx, $ny, $path);
        println!("kernel path: {:?}", fnew.kernel_path());
        let (tn, to, ratios) = abba($rounds, |is_new| {
            for _ in 0..$steps {
                if is_new {
                    fnew.step();
                } else {
                    fold.step();
                }
            }
        });
        let cells = ($nx * $ny * $steps * $rounds) as f64;
        let same = fnew.populations().iter().zip(&fold.populations()).all(|(x, y)| x.to_bits() == y.to_bits());
        println!(
            "box: new {:.1} MLUPS, old {:.1} MLUPS: new/old speed {:.4} (median pair {:.4}, min {:.3}, max {:.3}), {} rounds; same state: {same}",
            cells / tn / 1e6, cells / to / 1e6, to / tn, ratios[ratios.len() / 2], ratios[0], ratios[ratios.len() - 1], $rounds
        );
    }};
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let rounds: usize = a[0].parse().unwrap();
    let json = &a[1];
    if let Some(spec) = json.strip_prefix("box:") {
        let f: Vec<&str> = spec.split(':').collect();
        let (nx, ny, steps): (usize, usize, usize) =
            (f[2].parse().unwrap(), f[3].parse().unwrap(), f[4].parse().unwrap());
        match f[0] {
            "f64" => box_ab!(f64, f[1], nx, ny, steps, rounds, f.get(5).copied()),
            _ => box_ab!(f32, f[1], nx, ny, steps, rounds, f.get(5).copied()),
        }
        return;
    }
    let pn: new::Params = serde_json::from_str(json).unwrap();
    let po: old::Params = serde_json::from_str(json).unwrap();
    let mut sn = new::Simulation::new(pn).unwrap();
    let mut so = old::Simulation::new(po).unwrap();
    let (tn, to, ratios) = abba(rounds, |is_new| {
        if is_new {
            let _ = sn.run(&mut One);
        } else {
            let _ = so.run(&mut One);
        }
    });
    let a = sn.checkpoint();
    let b = so.checkpoint();
    let same = a.populations.len() == b.populations.len()
        && a.populations.iter().zip(&b.populations).all(|(x, y)| x.to_bits() == y.to_bits());
    println!(
        "new {:.2} s, old {:.2} s: new/old speed {:.4} (median pair {:.4}, min {:.3}, max {:.3}), {} rounds; same state: {same}",
        tn, to, to / tn, ratios[ratios.len() / 2], ratios[0], ratios[ratios.len() - 1], rounds
    );
}
