//! Every fast kernel path equals the reference node-by-node path cell by cell, to the last bit
//! (waLBerla's SweepEquivalenceTest idea): f64 and f32, TRT and BGK, with walls, a body force,
//! a force field on parts of some rows, and a two-viscosity region; in a channel and in a
//! periodic box, with the one-buffer (in-place) sweep, the two-buffer one, and one-buffer steps
//! followed by two-buffer ones (the rows moved back to their canonical slots in between); the
//! reference path always sweeps with two buffers. The wall stress (momentum exchange) of every
//! step is compared too.
use vesicle_lbm::precision::Real;
use vesicle_lbm::{Boundary, CollisionKind, Fluid, FluidConfig, KernelPath, NodeInit};

/// Which sweep the fast paths take.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sweep {
    OneBuffer,
    TwoBuffers,
    /// 21 one-buffer steps (an odd number, so the rows are off their canonical slots, unless
    /// the ring has a multiple of 21 slots), then two-buffer ones.
    OneThenTwo,
}

/// One scene: the grid, walls or not, and which sweep the fast paths take.
#[derive(Clone, Copy, Debug)]
struct Scene {
    nx: usize,
    ny: usize,
    boundary: Boundary,
    sweep: Sweep,
}

/// The populations after 40 steps, and the wall stress of every step (bits).
fn run<T: Real>(path: KernelPath, collision: CollisionKind, sc: Scene, body: bool) -> Option<(Vec<T>, Vec<[u64; 2]>)> {
    let Scene { nx, ny, boundary, sweep } = sc;
    let cfg = FluidConfig {
        nx,
        ny,
        boundary,
        collision,
        tau_out: 0.9,
        tau_in: 4.0,
        // Without a body force only rows 4, 10, 11 take the forced path (the others the
        // force-free fast path of DESIGN.md §6).
        lat_body_force: if body { [2e-6, -1e-6] } else { [0.0, 0.0] },
        threads: 1,
    };
    let mut f = Fluid::<T>::new(cfg).unwrap();
    f.set_kernel_path(path).ok()?;
    f.set_in_place(sweep != Sweep::TwoBuffers);
    // The sweep asked for is the one taken (one thread, a fast path).
    assert_eq!(f.in_place(), sweep != Sweep::TwoBuffers && path != KernelPath::Reference);
    let g = f.grid();
    for y in (6..15).filter(|y| *y < ny) {
        for x in 3..(nx / 2) {
            f.inside_mut()[g.cell(x, y)] = 1;
        }
    }
    f.flags_changed();
    f.init_with(|x, y| NodeInit {
        rho: 1.0 + 1e-3 * ((x * 7 + y * 3) as f64).sin(),
        u: [0.02 * ((y as f64) * 0.3).sin(), 0.01 * ((x as f64) * 0.2).cos()],
        grad: [[0.0; 2]; 2],
    });
    let mut stress = Vec::new();
    for step in 0..40 {
        if step == 21 && sweep == Sweep::OneThenTwo {
            f.set_in_place(false);
        }
        f.force_mut().clear();
        // Forced rows are forced only in places (as near a membrane): some packs of them have
        // no force and take the force-free collision inside a forced row (x % 13 == 5 puts
        // forced nodes in lanes other than the first; it skips columns 16 … 31, 80 … 95, …,
        // so that packs of sixteen lanes have force-free ones too).
        for y in [4usize, 10, 11].map(|y| y % ny) {
            for x in (0..nx).filter(|x| *x < 3 || (x / 8) % 3 == 1 || (x % 13 == 5 && (x / 16) % 4 != 1)) {
                f.force_mut().add(x, y, 1e-5 * ((x + step) as f64).sin(), -1e-5);
            }
        }
        let w = f.step();
        stress.push([w.bottom.to_bits(), w.top.to_bits()]);
    }
    Some((f.populations().to_vec(), stress))
}

fn check<T: Real + PartialEq>() {
    let channel = Boundary::Channel { lat_u_wall: 0.05 };
    // In x — packs of eight lanes (f64 and f32 on AVX2 and portable, f64 on AVX-512): a row of at
    // least 16 columns has two edge packs (columns 0 … 7 and nx−8 … nx−1, their reads across
    // the seam staged) and interior packs between them from column 8; 200: 23 interior packs
    // on pack boundaries; 30: two, the last shifted left to overlap the first; 24: one; 17:
    // one at column 1, overlapping the left edge pack; 16: the edge packs alone; 10 and
    // below: column by column. Sixteen lanes (f32 on AVX-512) likewise from 32 columns: 200:
    // edge packs at 0 and 184, interior packs at 16, 32, …, 160 and the last one shifted left
    // to 168; 56: two, the second shifted to overlap the first; 48: one on pack boundaries;
    // 40: one at column 8, overlapping both edge packs; 33: one at column 1, overlapping the
    // left one; 32: the edge packs alone; 30 and below: column by column.
    // (Until the twenty-fifth session f64 on AVX2 took four lanes and a seam pack of the two
    // edge columns; the widths 9, 8, 6 and 5 were chosen for it.) TRT on AVX2 takes the
    // reloading form (`Streams`) in every pack, the edge packs included. In y — a
    // channel of 23 rows; a periodic box of 23 rows (rows 0 and ny − 1 pull across the
    // seam), of 3 (row 2 overwrites row 0, which it then reads across the seam from the
    // saved copy), of 2 and of 1 (every neighbour a seam row, nothing overwritten that is
    // still read); a channel of 3 (two wall rows around one) and of 2 (the fewest). The short
    // grids only at nx ≥ 10: the narrow ones add no row handling the 23-row grids do not
    // test. In the one-buffer sweep of the 23-row grids wider than 32 columns without body
    // force, the plain rows 1 … 3 and 15 … 21 (5 too, alone) go through the kernel in bands
    // (`kernel::update_band`), which the ring's wrap cuts at a different row in each of the
    // 40 steps.
    let mut scenes = Vec::new();
    for nx in [200usize, 56, 48, 40, 33, 32, 30, 24, 17, 16, 10, 9, 8, 6, 5, 2] {
        for (ny, boundary) in [
            (23, channel),
            (23, Boundary::PeriodicBox),
            (3, Boundary::PeriodicBox),
            (2, Boundary::PeriodicBox),
            (1, Boundary::PeriodicBox),
            (3, channel),
            (2, channel),
        ] {
            if nx < 10 && ny != 23 {
                continue;
            }
            scenes.push(Scene { nx, ny, boundary, sweep: Sweep::OneBuffer });
        }
    }
    // Rows of more than 256 columns hold their force field's block bits in more than one
    // word, and the kernel tests the force of every pack of a forced row (its mask all ones).
    scenes.push(Scene { nx: 300, ny: 23, boundary: channel, sweep: Sweep::OneBuffer });
    for collision in [CollisionKind::Trt { magic: 3.0 / 16.0 }, CollisionKind::Bgk] {
        for sc in &scenes {
            for body in [true, false] {
                let reference = run::<T>(KernelPath::Reference, collision, *sc, body).unwrap();
                for path in [KernelPath::Portable, KernelPath::Avx2, KernelPath::Avx512] {
                    for sweep in [Sweep::OneBuffer, Sweep::TwoBuffers, Sweep::OneThenTwo] {
                        let sc = Scene { sweep, ..*sc };
                        let Some(fast) = run::<T>(path, collision, sc, body) else { continue };
                        let diff = reference.0.iter().zip(&fast.0).position(|(a, b)| a != b);
                        // The wall stress (momentum exchange) too, step by step.
                        let step = reference.1.iter().zip(&fast.1).position(|(a, b)| a != b);
                        assert!(
                            diff.is_none() && step.is_none(),
                            "{} {collision:?} {sc:?} body={body} {}: first difference at {diff:?}, wall stress first differs at step {step:?}",
                            T::NAME,
                            path.name()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn fast_paths_equal_the_reference_f64() {
    check::<f64>();
}

#[test]
fn fast_paths_equal_the_reference_f32() {
    check::<f32>();
}
