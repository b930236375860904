//! Perception on 1080x2400 RGBA pairs, one thread: the floor of reading two frames, the
//! reference implementation and the fast one, side by side. `cargo bench -p
//! mobileuse-perception` prints a Markdown table (recorded in BENCH.md).

#[path = "../tests/common/scenes.rs"]
mod scenes;

use std::hint::black_box;
use std::time::{Duration, Instant};

use mobileuse_perception::{changed_regions, reference, DiffParams, FrameView, PixelLayout};

fn time(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    f(); // warm up
    let mut samples: Vec<Duration> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    samples.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let median = ms(samples[runs / 2]);
    let mean = samples.iter().map(|&d| ms(d)).sum::<f64>() / runs as f64;
    (median, mean)
}

/// Reads every byte of both frames (XOR of all 64-bit words).
fn read_both(a: &[u8], b: &[u8]) -> u64 {
    fn fold(bytes: &[u8]) -> u64 {
        let mut acc = [0u64; 4];
        for c in bytes.chunks_exact(32) {
            for (i, lane) in acc.iter_mut().enumerate() {
                let w = &c[i * 8..i * 8 + 8];
                *lane ^= u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]);
            }
        }
        acc.iter().fold(0, |x, y| x ^ y)
    }
    fold(a) ^ fold(b)
}

fn main() {
    let fast_runs: usize = std::env::var("PERCEPTION_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(101);
    let reference_runs = 3;
    let params = DiffParams::default();
    let cases = [
        scenes::no_change(),
        scenes::small_text_change(),
        scenes::keyboard_appears(),
        scenes::dialog_appears(),
        scenes::full_screen_change(),
    ];
    println!("1080x2400 RGBA pair, one thread; fast: {fast_runs} runs, reference: {reference_runs} runs\n");
    println!("| case | read 2 frames | copy 2 frames | reference | fast | fast boxes |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let mut copy_a = vec![0u8; cases[0].before.rgba.len()];
    let mut copy_b = copy_a.clone();
    for case in &cases {
        let (w, h) = (case.before.width, case.before.height);
        let (Ok(before), Ok(after)) = (
            FrameView::new(&case.before.rgba, w, h, PixelLayout::Rgba8),
            FrameView::new(&case.after.rgba, w, h, PixelLayout::Rgba8),
        ) else {
            panic!("scene buffers have the wrong size");
        };
        let read = time(fast_runs, || {
            black_box(read_both(
                black_box(&case.before.rgba),
                black_box(&case.after.rgba),
            ));
        });
        let copy = time(fast_runs, || {
            copy_a.copy_from_slice(black_box(&case.before.rgba));
            copy_b.copy_from_slice(black_box(&case.after.rgba));
            black_box((&copy_a, &copy_b));
        });
        let slow = time(reference_runs, || {
            black_box(reference::changed_regions(&before, &after, &params));
        });
        let fast = time(fast_runs, || {
            black_box(changed_regions(
                black_box(&before),
                black_box(&after),
                &params,
            ));
        });
        let changes = changed_regions(&before, &after, &params);
        assert_eq!(
            changes,
            reference::changed_regions(&before, &after, &params)
        );
        let boxes = if changes.whole_screen {
            "whole screen".to_string()
        } else {
            changes
                .boxes
                .iter()
                .map(|b| format!("{}x{}@{},{}", b.width, b.height, b.x, b.y))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let cell = |(median, mean): (f64, f64)| format!("{median:.2} / {mean:.2}");
        println!(
            "| {} | {} | {} | {} | {} | {} |",
            case.name,
            cell(read),
            cell(copy),
            cell(slow),
            cell(fast),
            if boxes.is_empty() {
                "none".into()
            } else {
                boxes
            }
        );
    }
    println!("\nCells are median / mean milliseconds per pair.");
}
