//! `simphone --listen 127.0.0.1:PORT [--size WxH] [--density DPI] [--state FILE]
//! [--adb-keyboard false] [--animations [--transition-ms N]]`

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::Parser;
use simphone::{PhoneConfig, SimPhone, SimPhoneConfig};

/// A simulated Android phone that the real adb server takes for a device.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Address to listen on (port 0 picks one; avoid 5555-5585, which adb probes).
    #[arg(long, env = "SIMPHONE_LISTEN", default_value = "127.0.0.1:6520")]
    listen: SocketAddr,
    /// Screen size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1080x2400")]
    size: String,
    /// Screen density in dpi.
    #[arg(long, default_value_t = 420)]
    density: u32,
    /// State JSON to load at start (as printed by `simctl state`).
    #[arg(long)]
    state: Option<PathBuf>,
    /// `ro.serialno` of the phone (adb itself names TCP devices IP:PORT).
    #[arg(long)]
    serial_name: Option<String>,
    /// `ro.product.model`.
    #[arg(long)]
    model: Option<String>,
    /// Whether the ADB keyboard is installed (`--adb-keyboard false`: a phone without it).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    adb_keyboard: bool,
    /// Animate screens: transitions, a spinner while an app loads, a blinking caret (also
    /// `simctl animations on|off`).
    #[arg(long)]
    animations: bool,
    /// How long a screen transition takes with `--animations`.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    transition_ms: u32,
    /// Fault: drop the connection on the command after the next N.
    #[arg(long)]
    drop_after: Option<u64>,
    /// Fault: delay every response by this many milliseconds.
    #[arg(long)]
    delay_ms: Option<u64>,
    /// Fault: start with the screen frozen.
    #[arg(long)]
    frozen: bool,
}

fn parse_size(size: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = size
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {size}: want WIDTHxHEIGHT"))?;
    let (w, h): (u32, u32) = (
        w.parse().context("--size width")?,
        h.parse().context("--size height")?,
    );
    if !(100..=8192).contains(&w) || !(100..=8192).contains(&h) {
        bail!("--size {size}: each side must be within 100..=8192");
    }
    Ok((w, h))
}

#[tokio::main]
async fn main() -> anyhow::Result<()> {
    // A phone serves 10 MB screenshots several times a second: keep their buffers for reuse.
    mobileuse_runtime::memory::keep_freed_buffers();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    let (width, height) = parse_size(&args.size)?;
    let mut phone = PhoneConfig {
        width,
        height,
        density: args.density,
        adb_keyboard: args.adb_keyboard,
        animations: simphone::phone::Animations {
            on: args.animations,
            transition_ms: args.transition_ms,
        },
        ..PhoneConfig::default()
    };
    if let Some(serial) = args.serial_name {
        phone.serial_number = serial;
    }
    if let Some(model) = args.model {
        phone.model = model;
    }
    let config = SimPhoneConfig {
        listen: args.listen,
        phone,
        state_file: args.state,
    };
    let sim = SimPhone::spawn(config)
        .await
        .context("starting the simulated phone")?;
    if let Some(n) = args.drop_after {
        sim.faults().drop_after_commands(n);
    }
    if let Some(ms) = args.delay_ms {
        sim.faults().set_delay_ms(ms);
    }
    sim.faults().set_frozen(args.frozen);
    println!(
        "simphone listening on {} (adb connect {})",
        sim.addr(),
        sim.serial()
    );
    shutdown_signal().await;
    sim.shutdown().await;
    Ok(())
}

async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}
