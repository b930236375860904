//! `getprop`: the system properties of the simulated build (model, SDK, fingerprint, ...).

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// The properties, sorted by name.
fn props(phone: &Phone) -> Vec<(&'static str, String)> {
    let c = phone.config();
    vec![
        ("ro.build.characteristics", "phone".to_owned()),
        (
            "ro.build.display.id",
            format!(
                "UP1A.231005.007 release-keys (simphone {})",
                env!("CARGO_PKG_VERSION")
            ),
        ),
        (
            "ro.build.fingerprint",
            format!(
                "{}/{}/{}:{}/UP1A.231005.007/1:user/release-keys",
                c.manufacturer, c.product, c.device, c.release
            ),
        ),
        ("ro.build.type", "user".to_owned()),
        ("ro.build.version.release", c.release.clone()),
        ("ro.build.version.sdk", c.sdk.to_string()),
        ("ro.product.brand", c.manufacturer.clone()),
        ("ro.product.cpu.abi", "x86_64".to_owned()),
        ("ro.product.device", c.device.clone()),
        ("ro.product.locale", "en-US".to_owned()),
        ("ro.product.manufacturer", c.manufacturer.clone()),
        ("ro.product.model", c.model.clone()),
        ("ro.product.name", c.product.clone()),
        ("ro.serialno", c.serial_number.clone()),
        ("ro.sf.lcd_density", c.density.to_string()),
        ("sys.boot_completed", "1".to_owned()),
    ]
}

/// `getprop [NAME [DEFAULT]]`.
pub fn run(phone: &Phone, args: &[&str]) -> CommandOutput {
    let props = props(phone);
    match args.first() {
        Some(name) => {
            let value = props
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
                .or_else(|| args.get(1).map(|d| (*d).to_owned()));
            CommandOutput::ok(format!("{}\n", value.unwrap_or_default()))
        }
        None => CommandOutput::ok(
            props
                .iter()
                .map(|(k, v)| format!("[{k}]: [{v}]\n"))
                .collect::<String>(),
        ),
    }
}
