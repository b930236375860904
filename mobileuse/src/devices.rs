//! `mobileuse devices`: the phones the bridges serve, from their `device/*/info` queryables.

use std::time::Duration;

use mobileuse_protocol::{list_devices, Bus, DeviceInfo};

#[derive(Debug, clap::Args)]
pub struct DevicesArgs {
    /// One JSON object per device instead of a table.
    #[arg(long)]
    pub json: bool,
    /// How long to collect answers from bridges.
    #[arg(long, default_value_t = 3000)]
    pub timeout_ms: u64,
}

/// Asks every bridge for the info of every device it serves.
pub async fn list(bus: &Bus, timeout: Duration) -> anyhow::Result<Vec<DeviceInfo>> {
    Ok(list_devices(bus, "mobileuse devices", timeout).await?)
}

pub async fn run(bus: &Bus, args: DevicesArgs) -> anyhow::Result<()> {
    let devices = list(bus, Duration::from_millis(args.timeout_ms)).await?;
    if args.json {
        for d in &devices {
            println!("{}", serde_json::to_string(d)?);
        }
        return Ok(());
    }
    if devices.is_empty() {
        eprintln!("no devices: is a device bridge running (`mobileuse-device-bridge`) and does `adb devices` list a phone?");
        return Ok(());
    }
    println!(
        "{:<24} {:<8} {:<20} {:<8} {:<10} {:<8} {:<14} {:<5} BRIDGE",
        "SERIAL", "STATE", "MODEL", "ANDROID", "SCREEN", "DENSITY", "CAPTURE", "APPS"
    );
    for d in &devices {
        println!(
            "{:<24} {:<8} {:<20} {:<8} {:<10} {:<8} {:<14} {:<5} {}",
            d.serial.as_str(),
            format!("{:?}", d.state).to_lowercase(),
            d.model,
            format!("{} ({})", d.android_version, d.sdk),
            format!("{}x{}", d.screen.width, d.screen.height),
            d.density,
            d.capture_method,
            d.apps
                .iter()
                .filter(|a| a.launch_activity.is_some())
                .count(),
            d.bridge
        );
    }
    Ok(())
}
