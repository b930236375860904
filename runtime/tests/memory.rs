//! `keep_freed_buffers`: a frame-sized buffer freed on one thread is reused by the next
//! thread that asks for one, without the kernel faulting in and zeroing it again.
//!
//! Its own test binary without the test harness, so the allocator is set up before any other
//! thread exists (glibc fixes how many heaps there are as threads first allocate). It answers
//! the harness's `--list` as libtest does, so `cargo nextest` finds its one test.

#![allow(unsafe_code)]

const FRAME: usize = 1080 * 2400 * 4;

/// Minor page faults of this process so far.
fn minor_faults() -> i64 {
    // SAFETY: getrusage writes the struct it is given and nothing else.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    assert_eq!(rc, 0, "getrusage failed");
    usage.ru_minflt
}

/// Faults while filling a frame-sized buffer, then dropping it.
fn fill(byte: u8) -> i64 {
    let before = minor_faults();
    let frame = vec![byte; FRAME];
    std::hint::black_box(&frame);
    drop(frame);
    minor_faults() - before
}

/// Four threads alive at once, as a runtime's workers are, each filling and freeing one
/// frame in turn after the process has freed two: the faults of each thread's fill.
fn fill_on_live_threads() -> Vec<i64> {
    use std::sync::mpsc::channel;
    const THREADS: usize = 4;
    let (turns, faults): (Vec<_>, Vec<_>) = (0..THREADS).map(|_| channel::<u8>()).unzip();
    let (counted_tx, counted_rx) = channel::<i64>();
    let workers: Vec<_> = faults
        .into_iter()
        .map(|turn| {
            let counted = counted_tx.clone();
            std::thread::spawn(move || {
                // Every worker takes memory before any fills a frame (it is given its heap).
                std::hint::black_box(vec![0u8; 64]);
                for byte in turn {
                    counted.send(fill(byte)).expect("send");
                }
            })
        })
        .collect();
    // Two frames at once: the heap holds room for a frame whatever small blocks land in it.
    let warm = (vec![1u8; FRAME], vec![2u8; FRAME]);
    std::hint::black_box(&warm);
    drop(warm);
    let mut counts = Vec::new();
    for (i, turn) in turns.iter().enumerate() {
        turn.send(i as u8 + 3).expect("send");
        counts.push(counted_rx.recv().expect("recv"));
    }
    drop(turns);
    for worker in workers {
        worker.join().expect("worker");
    }
    counts
}

const NAME: &str = "keep_freed_buffers_reuses_frames_across_threads";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--list") {
        // No ignored tests; the one test otherwise.
        if !args.iter().any(|a| a == "--ignored") {
            println!("{NAME}: test");
        }
        return;
    }
    mobileuse_runtime::memory::keep_freed_buffers();
    let pages = (FRAME / 4096) as i64;
    let faults = fill_on_live_threads();
    println!("frame of {pages} pages: faults per thread's fill {faults:?}");
    if cfg!(all(target_os = "linux", target_env = "gnu")) {
        for (thread, n) in faults.iter().enumerate() {
            assert!(
                *n < pages / 10,
                "thread {thread} faulted in a fresh frame ({n} faults for {pages} pages) \
                 instead of reusing the one freed before it"
            );
        }
    }
    println!("test {NAME} ... ok");
}
