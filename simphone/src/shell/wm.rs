//! `wm size` and `wm density`.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// `wm ARGS`.
pub fn run(phone: &Phone, args: &[&str]) -> CommandOutput {
    let c = phone.config();
    match args.first() {
        Some(&"size") => CommandOutput::ok(format!("Physical size: {}x{}\n", c.width, c.height)),
        Some(&"density") => CommandOutput::ok(format!("Physical density: {}\n", c.density)),
        _ => CommandOutput::fail(
            255,
            "Error: unknown command; try 'wm size' or 'wm density'\n",
        ),
    }
}
