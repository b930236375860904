use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the device bridge on the MobileUse bus: serves the phones of an adb server.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
    #[command(flatten)]
    bridge: mobileuse_device_bridge::BridgeArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let resolve = |common: &mobileuse_runtime::Common| {
        mobileuse_device_bridge::config::resolve(&args.bridge, common)
    };
    mobileuse_runtime::start(
        Role::DeviceBridge,
        &args.common,
        resolve,
        mobileuse_device_bridge::config::print,
        mobileuse_device_bridge::run,
    )
    .await
}
