//! Frame acquisition through the bridge vs `adb exec-out screencap -p`, and the settle wait
//! vs the reference implementation's fixed 2-second sleep per action, on one simulated phone
//! behind the real adb server. Run: `cargo bench -p mobileuse-device-bridge --bench frames`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::{assert_executed, Rig};
use mobileuse_protocol::{
    Action, CaptureRequest, DeviceSerial, Frame, FrameMeta, FrameRequest, ImageFormat, SystemButton,
};

const FRAMES: usize = 10;
const ACTIONS: usize = 4;

fn stats(samples: &mut [f64]) -> (f64, f64) {
    samples.sort_by(f64::total_cmp);
    let median = samples[samples.len() / 2];
    let mean = samples.iter().sum::<f64>() / samples.len() as f64;
    (median, mean)
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1000.0
}

#[tokio::main(flavor = "multi_thread", worker_threads = 4)]
async fn main() {
    let phone = common::phone().await;
    let serial = phone.serial();
    let rig = Rig::start("bench", &[&phone], |_| {}).await;
    let dev = DeviceSerial::new(serial.clone()).unwrap();
    let port = rig.adb.port.to_string();

    // 1. `adb exec-out screencap -p` (a process per frame, PNG made on the device).
    let mut reference = Vec::new();
    for _ in 0..FRAMES {
        let t = Instant::now();
        let out = Command::new("adb")
            .args(["-P", &port, "-s", &serial, "exec-out", "screencap", "-p"])
            .output()
            .expect("adb");
        assert!(
            out.stdout.starts_with(b"\x89PNG"),
            "adb exec-out gave no PNG"
        );
        reference.push(ms(t.elapsed()));
    }

    // 2. Through the bridge: capture (raw screencap, metadata back) and capture + fetch PNG.
    let mut capture_only = Vec::new();
    let mut capture_png = Vec::new();
    let mut capture_jpeg = Vec::new();
    for i in 0..FRAMES * 3 {
        let t = Instant::now();
        let meta = rig
            .bus
            .query::<CaptureRequest, FrameMeta>(
                &rig.bus.keys().capture(&dev),
                CaptureRequest { settle: None },
                common::STEP,
            )
            .await
            .expect("capture")
            .body;
        let captured = ms(t.elapsed());
        let kind = i % 3;
        if kind == 0 {
            capture_only.push(captured);
            continue;
        }
        let (format, max_side) = if kind == 1 {
            (ImageFormat::Png, None)
        } else {
            (ImageFormat::Jpeg, Some(1280))
        };
        let frame = rig
            .bus
            .query::<FrameRequest, Frame>(
                &rig.bus.keys().frame(&dev, &meta.frame_id),
                FrameRequest {
                    format,
                    max_side,
                    quality: None,
                    size: None,
                },
                common::STEP,
            )
            .await
            .expect("frame")
            .body;
        assert!(!frame.bytes.is_empty());
        if kind == 1 {
            capture_png.push(ms(t.elapsed()));
        } else {
            capture_jpeg.push(ms(t.elapsed()));
        }
    }

    // 2b. The same with a screen that changes before every frame (the clock ticks), so the
    //     phone renders again and `screencap -p` encodes again, as a real phone always does.
    let mut reference_changing = Vec::new();
    let mut bridge_changing = Vec::new();
    for i in 0..FRAMES {
        phone.with_phone(|p| p.set_clock(10, (i * 2) as u8));
        let t = Instant::now();
        let out = Command::new("adb")
            .args(["-P", &port, "-s", &serial, "exec-out", "screencap", "-p"])
            .output()
            .expect("adb");
        assert!(out.stdout.starts_with(b"\x89PNG"));
        reference_changing.push(ms(t.elapsed()));
        phone.with_phone(|p| p.set_clock(10, (i * 2 + 1) as u8));
        let t = Instant::now();
        let meta = rig
            .bus
            .query::<CaptureRequest, FrameMeta>(
                &rig.bus.keys().capture(&dev),
                CaptureRequest { settle: None },
                common::STEP,
            )
            .await
            .expect("capture")
            .body;
        let frame = rig
            .bus
            .query::<FrameRequest, Frame>(
                &rig.bus.keys().frame(&dev, &meta.frame_id),
                FrameRequest::png(),
                common::STEP,
            )
            .await
            .expect("frame")
            .body;
        assert!(frame.bytes.starts_with(b"\x89PNG"));
        bridge_changing.push(ms(t.elapsed()));
    }

    // 3. Per action: the bridge's settle wait vs `adb shell input` + a fixed 2 s sleep.
    let mut settle = Vec::new();
    let mut bridge_action = Vec::new();
    for i in 0..ACTIONS {
        let action = if i % 2 == 0 {
            Action::Open {
                text: "Settings".into(),
            }
        } else {
            Action::SystemButton {
                button: SystemButton::Home,
            }
        };
        let t = Instant::now();
        let o = rig.act(&serial, action).await;
        assert_executed(&o);
        bridge_action.push(ms(t.elapsed()));
        settle.push(f64::from(o.settle_ms));
    }
    let mut fixed_action = Vec::new();
    for i in 0..ACTIONS {
        let key = if i % 2 == 0 { "3" } else { "4" };
        let t = Instant::now();
        let out = Command::new("adb")
            .args([
                "-P", &port, "-s", &serial, "shell", "input", "keyevent", key,
            ])
            .output()
            .expect("adb");
        assert!(out.status.success());
        tokio::time::sleep(Duration::from_secs(2)).await;
        let out = Command::new("adb")
            .args(["-P", &port, "-s", &serial, "exec-out", "screencap", "-p"])
            .output()
            .expect("adb");
        assert!(out.stdout.starts_with(b"\x89PNG"));
        fixed_action.push(ms(t.elapsed()));
    }

    type Row<'a> = (&'a str, &'a str, (f64, f64), (f64, f64));
    let rows: Vec<Row> = vec![
        (
            "frame, screen unchanged",
            "bridge capture + fetch PNG  vs  adb exec-out screencap -p",
            stats(&mut capture_png),
            stats(&mut reference.clone()),
        ),
        (
            "frame, model-sized",
            "bridge capture + JPEG<=1280  vs  adb exec-out screencap -p",
            stats(&mut capture_jpeg),
            stats(&mut reference.clone()),
        ),
        (
            "frame, screen changed",
            "bridge capture + fetch PNG  vs  adb exec-out screencap -p",
            stats(&mut bridge_changing),
            stats(&mut reference_changing),
        ),
        (
            "frame id only",
            "bridge capture (raw, frame id back)  vs  adb exec-out screencap -p",
            stats(&mut capture_only),
            stats(&mut reference),
        ),
        (
            "wait after action",
            "bridge settle_ms  vs  fixed sleep",
            stats(&mut settle),
            (2000.0, 2000.0),
        ),
        (
            "whole action + frame",
            "bridge act  vs  adb shell input + sleep 2 s + screencap -p",
            stats(&mut bridge_action),
            stats(&mut fixed_action),
        ),
    ];
    println!();
    println!("simulated phone 1080x2400 via adb {} (debug build of the bridge), {FRAMES} frames / {ACTIONS} actions each", rig.adb.address());
    println!(
        "{:<24} | {:<60} | {:>16} | {:>16} | {:>7}",
        "what", "compared", "bridge med/mean", "reference med/mean", "speedup"
    );
    println!("{}", "-".repeat(24 + 60 + 16 + 18 + 7 + 12));
    for (what, compared, (bm, bmean), (rm, rmean)) in rows {
        println!(
            "{what:<24} | {compared:<60} | {:>7.1}/{:>7.1} ms | {:>7.1}/{:>7.1} ms | {:>6.1}x",
            bm,
            bmean,
            rm,
            rmean,
            rm / bm
        );
    }
    rig.stop().await;
    phone.shutdown().await;
}
