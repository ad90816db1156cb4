//! Steps the `bench coupled` scene (default parameters, Λ = 8, f64) for a fixed number of
//! steps after a warm-up, for instruction counts under cachegrind (`valgrind --tool=cachegrind
//! --branch-sim=yes target/release/examples/coupled_steps 1500`): repeatable where timings on
//! this shared host are not. With `box`, the bare periodic box of `bench kernel` instead.
//!
//! cargo run --release --example coupled_steps -- [STEPS] [box]   (or `sample`: the per-sample checks)
use rheosweep::bench::kernel::periodic_box;
use vesicle_lbm::simulation::suspension_config;
use vesicle_lbm::{placement, Params, Suspension};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().is_some_and(|a| a == "sample") {
        return sample_costs();
    }
    let steps: usize = args.first().map_or(1500, |s| s.parse().expect("STEPS"));
    let params = Params { lambda: 8.0, ..Params::default() };
    let d = params.derive().expect("valid parameters");
    if args.get(1).is_some_and(|a| a == "box") {
        let mut f = periodic_box::<f64>(d.lx, d.ly, params.collision_kind(), 1).expect("box");
        for _ in 0..steps {
            f.step();
        }
        println!("box {} steps, mass {}", steps, f.total_mass());
        return;
    }
    let ms = placement::place(&params, &d).expect("placement");
    let mut s = Suspension::<f64>::new(suspension_config(&params, &d), ms, params.init).expect("scene");
    // Warm-up: the flags and stencils of the first steps differ from the steady state.
    for _ in 0..200 {
        s.step();
    }
    let mut sum = 0.0;
    for _ in 0..steps {
        sum += s.step().bottom;
    }
    println!("coupled {} steps, wall stress sum {sum:e}, pos0 {:?}", steps, s.membranes()[0].pos[0]);
}

/// The per-sample checks of a run (`Fluid::all_finite`, `Fluid::max_speed_memo`) on the box.
fn sample_costs() {
    let params = Params { lambda: 8.0, ..Params::default() };
    let d = params.derive().expect("valid parameters");
    let mut f = periodic_box::<f64>(d.lx, d.ly, params.collision_kind(), 1).expect("box");
    f.step();
    let t = std::time::Instant::now();
    let mut ok = true;
    for _ in 0..200 {
        ok &= std::hint::black_box(&f).all_finite();
    }
    let a = t.elapsed().as_secs_f64() / 200.0;
    let t = std::time::Instant::now();
    let mut m = 0.0;
    for _ in 0..200 {
        m += std::hint::black_box(&mut f).max_speed_memo();
    }
    let b = t.elapsed().as_secs_f64() / 200.0;
    println!("all_finite {:.1} µs ({ok}), max_speed_memo {:.1} µs ({m})", a * 1e6, b * 1e6);
}
