//! `PopulationBuffer`: one aligned allocation per population array.
//!
//! Why not a `Vec`: glibc returns large blocks 16 bytes past a page boundary, so every run of
//! the SoA layout started mid cache line and every vector store of the kernel split across two
//! lines. Here the buffer starts on a 64-byte line (and on a 2 MiB boundary once it is that
//! large), and on Linux large buffers are marked `MADV_HUGEPAGE`: with transparent huge pages
//! in `madvise` mode that is what makes the kernel get 2 MiB pages, worth 10–45 % on
//! bandwidth-bound grids (issue "Speed"; docs/performance.md). With THP `always` (some of the
//! hosts of this project) the advice changes nothing; with `never` the kernel ignores it. The
//! Zen 4 of the twenty-third session runs `madvise`, and there the population buffer of a 200²
//! f64 run is in huge pages (`AnonHugePages` in `/proc/PID/smaps`).
use crate::precision::Real;
use std::alloc::{alloc_zeroed, dealloc, handle_alloc_error, Layout};
use std::ops::{Deref, DerefMut};

const LINE: usize = 64;
const HUGE: usize = 2 << 20;

/// A zero-initialised, aligned array of `len` reals.
pub struct PopulationBuffer<T: Real> {
    ptr: *mut T,
    len: usize,
    layout: Layout,
}

// SAFETY: the buffer owns its memory exclusively, like a Vec<T>.
unsafe impl<T: Real> Send for PopulationBuffer<T> {}
// SAFETY: shared access only hands out &[T].
unsafe impl<T: Real> Sync for PopulationBuffer<T> {}

impl<T: Real> PopulationBuffer<T> {
    /// `len` zeros (the bit pattern 0 is +0.0 for f32 and f64, the only `Real`s).
    ///
    /// Both buffers of a fluid start on the same alignment: skewing the second by 1, 3, 8 or
    /// 32 cache lines (against 4K aliasing between the loads of one and the stores of the
    /// other) measured 5–25 % slower at 200², not faster.
    pub fn zeros(len: usize) -> Self {
        let bytes = (len * std::mem::size_of::<T>()).max(LINE);
        let align = if bytes >= HUGE { HUGE } else { LINE };
        let size = bytes.div_ceil(align) * align;
        let layout = Layout::from_size_align(size, align).expect("population buffer layout");
        // SAFETY: size > 0.
        let base = unsafe { alloc_zeroed(layout) };
        if base.is_null() {
            handle_alloc_error(layout);
        }
        #[cfg(target_os = "linux")]
        if align == HUGE {
            // SAFETY: [ptr, ptr + size) is our allocation; the advice only affects paging.
            // Failure (an old kernel, THP disabled) leaves ordinary pages: nothing to handle.
            unsafe {
                libc::madvise(base as *mut libc::c_void, size, libc::MADV_HUGEPAGE);
            }
        }
        debug_assert!(T::ZERO.to_f64().to_bits() == 0);
        let ptr = base as *mut T;
        PopulationBuffer { ptr, len, layout }
    }
}

impl<T: Real> Drop for PopulationBuffer<T> {
    fn drop(&mut self) {
        // SAFETY: allocated in `zeros` with this layout.
        unsafe { dealloc(self.ptr as *mut u8, self.layout) }
    }
}

impl<T: Real> Deref for PopulationBuffer<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        // SAFETY: `len` initialised values (zeroed, then written through `deref_mut`).
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

impl<T: Real> DerefMut for PopulationBuffer<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        // SAFETY: as above, and `&mut self` is exclusive.
        unsafe { std::slice::from_raw_parts_mut(self.ptr, self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_are_zero_and_line_aligned() {
        for len in [1, 9 * 200 * 200, 9 * 1000 * 1000] {
            let b = PopulationBuffer::<f64>::zeros(len);
            assert_eq!(b.len(), len);
            assert_eq!(b.as_ptr() as usize % LINE, 0);
            assert!(b.iter().all(|v| v.to_bits() == 0));
        }
        let mut b = PopulationBuffer::<f32>::zeros(10);
        b[9] = 1.5;
        assert_eq!(b[9], 1.5);
    }
}
