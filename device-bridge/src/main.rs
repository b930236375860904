//! `mobileuse-device-bridge`: the device bridge as a process of its own.

fn main() -> anyhow::Result<()> {
    mobileuse_runtime::role_main::<mobileuse_device_bridge::BridgeArgs>()
}
