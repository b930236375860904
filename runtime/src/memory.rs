//! How the C allocator treats freed frame-sized buffers. Every screenshot here is a 10 MB
//! buffer (1080x2400 RGBA) or several: read from adb, decoded, drawn on, encoded. glibc
//! serves blocks of that size with `mmap` and hands each back to the kernel when it is freed
//! (and trims the heap's free top beyond 128 KB), so the next buffer of the same size is
//! faulted in and zeroed page by page again. Measured in the scale bench (50 phones, 2 cores):
//! that page-fault work was over a third of simphone's CPU and a large share of the bridge's
//! and the action reflector's, and keeping freed blocks for reuse took the stack from 69% to
//! 78% of the ideal step rate. glibc also gives each thread that allocates while others do a
//! heap of its own (up to eight per core), and a block freed in one heap is not reused by a
//! thread of another: every tokio worker faulted in its own copies of the same frames, still
//! about half of simphone's CPU. One heap for the process took simphone's CPU at 50 phones
//! from 16.6 to 4.4-6.7 s and the stack from 76-78% to 85-88% of the ideal (BENCH.md, "Scale").

#![allow(unsafe_code)]

/// Blocks up to this size come from the heap (glibc's largest allowed threshold on 64-bit).
const MMAP_THRESHOLD: i32 = 32 << 20;
/// Free memory kept at the top of a heap before it is given back to the kernel.
const TRIM_THRESHOLD: i32 = 256 << 20;
/// One heap for all threads: a buffer freed on one thread is reused on the next, whichever
/// thread asks (glibc's default of up to eight heaps per core let each tokio worker fault in
/// its own copies of the same 10 MB buffers).
const ARENA_MAX: i32 = 1;

/// Keeps freed frame-sized buffers in the process for reuse instead of returning them to the
/// kernel at once, by any thread (glibc on Linux; elsewhere the allocator is left as it is).
/// Call once, first thing in `main`, before any other thread starts. Costs resident memory:
/// a process keeps what its busiest moment freed, up to [`TRIM_THRESHOLD`]. Threads then share
/// the heap's lock, which costs less than the faults here: the whole-step bench was unchanged
/// (67 ms outside the model per step, 71 before).
pub fn keep_freed_buffers() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes three of the allocator's tunables (glibc takes its own
    // locks for it), and a refused value (it returns 0) leaves the default in place.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
        libc::mallopt(libc::M_ARENA_MAX, ARENA_MAX);
    }
}
