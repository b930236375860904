//! `cargo bench -p simphone --bench screencap`: time of `adb exec-out screencap` (raw) and
//! `screencap -p` at 1080x2400 through a real adb server. Prints a table; asserts nothing.
//!
//! Each run changes the screen first (`simctl clock`), so every capture renders and encodes
//! a fresh frame; the "cached" rows repeat the capture without a change.

use std::process::Command;
use std::time::{Duration, Instant};

use simphone::{SimPhone, SimPhoneConfig};

const RUNS: usize = 15;

fn adb(port: u16, args: &[&str]) -> Vec<u8> {
    let out = Command::new("adb")
        .arg("-P")
        .arg(port.to_string())
        .args(args)
        .output()
        .expect("adb runs (apt-get install -y adb)");
    assert!(
        out.status.success(),
        "adb {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn stats(mut samples: Vec<Duration>) -> (f64, f64) {
    samples.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1000.0;
    let median = ms(samples[samples.len() / 2]);
    let mean = samples.iter().map(|d| ms(*d)).sum::<f64>() / samples.len() as f64;
    (median, mean)
}

fn main() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime");
    let sim = rt
        .block_on(SimPhone::spawn(SimPhoneConfig::default()))
        .expect("phone");
    let serial = sim.serial();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("port")
        .port();
    adb(port, &["start-server"]);
    adb(port, &["connect", &serial]);
    for _ in 0..100 {
        if String::from_utf8_lossy(&adb(port, &["-s", &serial, "get-state"])).trim() == "device" {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    adb(
        port,
        &[
            "-s",
            &serial,
            "shell",
            "am start -n com.android.settings/.Settings",
        ],
    );

    let mut rows = Vec::new();
    for (label, args, fresh) in [
        (
            "exec-out screencap (raw), fresh frame",
            vec!["exec-out", "screencap"],
            true,
        ),
        (
            "exec-out screencap -p (PNG), fresh frame",
            vec!["exec-out", "screencap", "-p"],
            true,
        ),
        (
            "exec-out screencap (raw), cached frame",
            vec!["exec-out", "screencap"],
            false,
        ),
        (
            "exec-out screencap -p (PNG), cached frame",
            vec!["exec-out", "screencap", "-p"],
            false,
        ),
    ] {
        let mut samples = Vec::new();
        let mut bytes = 0;
        for i in 0..RUNS {
            if fresh {
                sim.shell(&format!("simctl clock 10:{:02}", i % 60));
            }
            let mut full = vec!["-s", serial.as_str()];
            full.extend(&args);
            let start = Instant::now();
            bytes = adb(port, &full).len();
            samples.push(start.elapsed());
        }
        let (median, mean) = stats(samples);
        rows.push((label, bytes, median, mean));
    }
    adb(port, &["kill-server"]);
    rt.block_on(sim.shutdown());

    println!("\nscreencap at 1080x2400 through adb (N = {RUNS} runs each)\n");
    println!("| capture | bytes | median ms | mean ms |");
    println!("|---|---:|---:|---:|");
    for (label, bytes, median, mean) in rows {
        println!("| {label} | {bytes} | {median:.1} | {mean:.1} |");
    }
}
