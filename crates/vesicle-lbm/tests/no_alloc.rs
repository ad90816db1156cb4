//! The coupled time step allocates nothing (issue "Vesicles", item 5): a counting global
//! allocator around 200 steps of three vesicles with contrast, repulsion and walls.
//!
//! Only allocations of the test's own thread are counted: the step runs there (threads = 1),
//! while the test harness's threads may allocate at any time (a cold CI run saw 4 such
//! allocations when every thread was counted).
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use vesicle_lbm::membrane::shape::ellipse_nodes;
use vesicle_lbm::{
    Boundary, CollisionKind, DeltaKernel, FluidConfig, FluidInit, Mechanics, Membrane, Repulsion, Suspension,
    SuspensionConfig,
};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_coupled_step_does_not_allocate() {
    let cfg = SuspensionConfig {
        fluid: FluidConfig {
            nx: 60,
            ny: 40,
            boundary: Boundary::Channel { lat_u_wall: 0.04 },
            collision: CollisionKind::Trt { magic: 3.0 / 16.0 },
            tau_out: 1.0,
            tau_in: 4.0,
            lat_body_force: [0.0, 0.0],
            threads: 1,
        },
        kernel: DeltaKernel::Peskin4,
        mechanics: Mechanics { kappa: 0.01, kappa_p: 3.0, kappa_a: 0.01 },
        repulsion: Repulsion { strength: 1e-3, cutoff: 2.0, wall_strength: 1e-3, wall_cutoff: 2.0 },
    };
    // Two vesicles close enough to repel (across the periodic seam) and one near a wall.
    let ms = vec![
        Membrane::from_nodes(ellipse_nodes(6.0, 0.8, 1.0, [5.0, 20.0], 0.0)),
        Membrane::from_nodes(ellipse_nodes(6.0, 0.8, 1.0, [5.0 - 16.2 + 60.0, 20.0], 0.0)),
        Membrane::from_nodes(ellipse_nodes(6.0, 0.8, 1.0, [30.0, 5.0], 0.0)),
    ];
    let mut s = Suspension::<f64>::new(cfg, ms, FluidInit::Shear).unwrap();
    s.step(); // first step may size scratch buffers
              // The counter works: an allocation on this thread while counting is seen.
    COUNTING.with(|c| c.set(true));
    let probe = ALLOCATIONS.load(Ordering::Relaxed);
    drop(std::hint::black_box(vec![1u8; 16]));
    assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), probe + 1);
    COUNTING.with(|c| c.set(false));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    for _ in 0..200 {
        s.step();
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "{} allocations in 200 steps", after - before);
}
