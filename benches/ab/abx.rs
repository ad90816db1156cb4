//! In-process A/B of two versions of vesicle-lbm (`new`: this checkout, `old`: a base commit;
//! benches/ab/ab.sh builds it): the same run stepped by each in alternating sample blocks, in
//! ABBA order so that a drift of the host's speed cancels. Prints the total time of each, their
//! ratio, the median of the block pairs' ratios, and whether both ended in the same state.
//! abx ROUNDS 'PARAMS_JSON'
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

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let rounds: usize = a[0].parse().unwrap();
    let json = &a[1];
    let pn: new::Params = serde_json::from_str(json).unwrap();
    let po: old::Params = serde_json::from_str(json).unwrap();
    let mut sn = new::Simulation::new(pn).unwrap();
    let mut so = old::Simulation::new(po).unwrap();
    let (mut tn, mut to) = (0.0, 0.0);
    let mut ratios = vec![];
    let (mut cn, mut co) = (0.0, 0.0);
    for r in 0..rounds + 1 {
        let order = if r % 2 == 0 { [true, false] } else { [false, true] };
        for is_new in order {
            let t = Instant::now();
            if is_new {
                let _ = sn.run(&mut One);
            } else {
                let _ = so.run(&mut One);
            }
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
    let a = sn.checkpoint();
    let b = so.checkpoint();
    let same = a.populations.len() == b.populations.len()
        && a.populations.iter().zip(&b.populations).all(|(x, y)| x.to_bits() == y.to_bits());
    println!(
        "new {:.2} s, old {:.2} s: new/old speed {:.4} (median pair {:.4}, min {:.3}, max {:.3}), {} rounds; same state: {same}",
        tn, to, to / tn, ratios[ratios.len() / 2], ratios[0], ratios[ratios.len() - 1], rounds
    );
}
