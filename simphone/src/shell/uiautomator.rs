//! `uiautomator dump [FILE]`: writes the focused window's `window_dump.xml`.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// Where `uiautomator dump` writes by default.
pub const DEFAULT_DUMP_PATH: &str = "/sdcard/window_dump.xml";

/// `uiautomator ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    match args {
        ["dump", rest @ ..] => {
            let path = rest
                .iter()
                .find(|a| !a.starts_with('-'))
                .copied()
                .unwrap_or(DEFAULT_DUMP_PATH);
            let xml = phone.ui_dump();
            if path == "/dev/tty" || path == "/dev/stdout" {
                return CommandOutput::ok(format!("{xml}UI hierchary dumped to: {path}\n"));
            }
            phone.write_file(path, xml.into_bytes());
            CommandOutput::ok(format!("UI hierchary dumped to: {path}\n"))
        }
        _ => CommandOutput::fail(1, "Usage: uiautomator dump [--compressed] [file]\n"),
    }
}
