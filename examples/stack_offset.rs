//! The fluid kernel's speed against where its caller's stack frame sits within a page: the
//! `bench kernel` box stepped from 16 stack offsets 256 bytes apart, interleaved in rounds,
//! medians per offset (docs/performance.md, twelfth session).
//!
//! cargo run --release --example stack_offset -- [f64|f32] [trt|bgk] [ROUNDS]
//!
//! A spread between offsets means the kernel's speed depends on the stack's placement, which
//! the OS randomises per process: every run then draws its own speed. Flat rows mean it does
//! not. The offsets are made the same in every process by calling from a page-aligned frame,
//! so two runs of one binary give the same pattern.
use rheosweep::bench::kernel::periodic_box;
use std::hint::black_box;
use std::time::Instant;
use vesicle_lbm::precision::Real;
use vesicle_lbm::{CollisionKind, Fluid};

const STEPS: usize = 200;

#[repr(C, align(4096))]
struct PageAligned([u8; 64]);

/// Steps `f` from a frame lowered by N bytes.
#[inline(never)]
fn padded<T: Real, const N: usize>(f: &mut Fluid<T>) -> (f64, usize) {
    let pad = [0u8; N];
    // Through `black_box`, so that the pad (and with it the lowered frame) is kept.
    let offset = black_box(&pad) as *const [u8; N] as usize % 4096;
    let t = Instant::now();
    for _ in 0..STEPS {
        f.step();
    }
    let dt = t.elapsed().as_secs_f64();
    black_box(&pad);
    (dt, offset)
}

/// Seconds for `STEPS` steps with the caller's frame `k` × 256 bytes below a page boundary
/// (and the page offset of the pad).
#[inline(never)]
fn timed<T: Real>(f: &mut Fluid<T>, k: usize) -> (f64, usize) {
    let page = PageAligned([0; 64]);
    black_box(&page);
    macro_rules! arms {
        ($($n:literal),*) => { match k { $( $n => padded::<T, { $n * 256 }>(f), )* _ => unreachable!() } }
    }
    let r = arms!(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    black_box(&page);
    r
}

fn scan<T: Real>(collision: CollisionKind, rounds: usize) {
    let mut f = Box::new(periodic_box::<T>(200, 200, collision, 1).expect("a 200² box"));
    let mut times = vec![Vec::new(); 16];
    let mut offsets = [0; 16];
    for r in 0..rounds {
        for i in 0..16 {
            let k = (i + r) % 16;
            let (dt, off) = timed(&mut *f, k);
            times[k].push(dt);
            offsets[k] = off;
        }
    }
    let mlups: Vec<f64> = times
        .iter_mut()
        .map(|v| {
            v.sort_by(f64::total_cmp);
            (STEPS * 200 * 200) as f64 / v[v.len() / 2] / 1e6
        })
        .collect();
    println!("200² {} {} ({}), medians of {rounds} rounds:", T::NAME, collision.name(), f.kernel_path().name());
    for k in 0..16 {
        println!("  caller frame {:5} B lower (page offset {:4}): {:6.1} MLUPS", k * 256, offsets[k], mlups[k]);
    }
    let (lo, hi) = mlups.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &m| (lo.min(m), hi.max(m)));
    println!("  slowest/fastest {:.3}", lo / hi);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let collision = match args.get(1).map(String::as_str) {
        Some("bgk") => CollisionKind::Bgk,
        _ => CollisionKind::Trt { magic: 3.0 / 16.0 },
    };
    let rounds = args.get(2).map_or(12, |s| s.parse().expect("ROUNDS is a number"));
    match args.first().map(String::as_str) {
        Some("f32") => scan::<f32>(collision, rounds),
        _ => scan::<f64>(collision, rounds),
    }
}
