//! The image codec on real frames of the simulated phone, one thread:
//! `cargo bench -p mobileuse-perception --bench encode` prints a Markdown table (recorded in
//! BENCH.md, "Encoding a frame"). Each frame is a 1080x2400 screen `simphone` rendered after a
//! typical action; [`encode::jpeg`] and [`encode::png`] are timed next to the image crate's own
//! JPEG encoder at the same quality (the baseline), and the decoders the action reflector uses.

use std::hint::black_box;
use std::time::Instant;

use mobileuse_perception::encode;

#[path = "../tests/common/phone.rs"]
mod phone;

/// p50 of `runs` timings of `f` (milliseconds), after one warm-up.
fn p50(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut samples: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// The image crate's JPEG encoder (4:2:0, standard tables), the baseline.
fn image_crate_jpeg(rgba: &[u8], width: u32, height: u32, quality: u8) -> Vec<u8> {
    let rgb: Vec<u8> = rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .encode(&rgb, width, height, image::ExtendedColorType::Rgb8)
        .expect("the image crate encodes");
    out
}

fn main() {
    let runs: usize = std::env::var("PERCEPTION_BENCH_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(15);
    let quality = 80;
    let simd = if cfg!(target_arch = "x86_64") && std::is_x86_feature_detected!("avx2") {
        "AVX2 detected"
    } else {
        "no AVX2"
    };
    println!(
        "1080x2400 frames of the simulated phone, one thread, p50 of {runs} runs, JPEG quality {quality}; {simd}\n"
    );
    println!("| frame (after) | encode::jpeg ms | KB | image crate JPEG ms (baseline) | KB | encode::png ms | KB | decode PNG ms | decode JPEG ms |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for pair in phone::pairs() {
        let f = &pair.after;
        let (rgba, w, h) = (f.rgba.as_slice(), f.width, f.height);
        let jpeg = encode::jpeg(rgba, w, h, quality).expect("jpeg");
        let baseline = image_crate_jpeg(rgba, w, h, quality);
        let png = encode::png(rgba, w, h).expect("png");
        let ours = p50(runs, || {
            black_box(encode::jpeg(rgba, w, h, quality).expect("jpeg"));
        });
        let theirs = p50(runs, || {
            black_box(image_crate_jpeg(rgba, w, h, quality));
        });
        let png_ms = p50(runs, || {
            black_box(encode::png(rgba, w, h).expect("png"));
        });
        let png_read = p50(runs, || {
            black_box(encode::decode(&png).expect("png decodes"));
        });
        let jpeg_read = p50(runs, || {
            black_box(encode::decode(&jpeg).expect("jpeg decodes"));
        });
        let kb = |b: &[u8]| b.len() as f64 / 1000.0;
        println!(
            "| {} | {ours:.1} | {:.0} | {theirs:.1} | {:.0} | {png_ms:.1} | {:.0} | {png_read:.1} | {jpeg_read:.1} |",
            pair.name,
            kb(&jpeg),
            kb(&baseline),
            kb(&png),
        );
    }
}
