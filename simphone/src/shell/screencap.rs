//! `screencap [-p] [FILE]`: the current frame, raw (with its 16-byte header) or PNG.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// `screencap ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let mut png = false;
    let mut file = None;
    let mut i = 0;
    while i < args.len() {
        match args[i] {
            "-p" => png = true,
            "-d" => i += 1,
            a if a.starts_with('-') => {}
            a => file = Some(a),
        }
        i += 1;
    }
    if file.is_some_and(|f| f.ends_with(".png")) {
        png = true;
    }
    let bytes = if png {
        phone.screencap_png()
    } else {
        phone.screencap_raw()
    };
    match (bytes, file) {
        (Ok(bytes), Some(path)) => {
            phone.write_file(path, bytes.to_vec());
            CommandOutput::default()
        }
        (Ok(bytes), None) => CommandOutput::ok(bytes),
        (Err(e), _) => CommandOutput::fail(1, format!("screencap: {e}\n")),
    }
}
