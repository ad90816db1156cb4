//! The coupled time step allocates nothing (issue "Vesicles", item 5): a counting global
//! allocator around 200 steps of three vesicles with contrast, repulsion and walls.
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use vesicle_lbm::membrane::shape::ellipse_nodes;
use vesicle_lbm::{
    Boundary, CollisionKind, DeltaKernel, FluidConfig, FluidInit, Mechanics, Membrane, Repulsion, Suspension,
    SuspensionConfig,
};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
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
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..200 {
        s.step();
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "{} allocations in 200 steps", after - before);
}
