//! `input [SOURCE] [-d DISPLAY] tap|swipe|draganddrop|keyevent|text|press`.

use crate::adb::CommandOutput;
use crate::phone::{keycode, Phone};

/// Input sources `input` accepts (and ignores) before the command.
const SOURCES: &[&str] = &[
    "touchscreen",
    "touchpad",
    "keyboard",
    "mouse",
    "stylus",
    "dpad",
    "gamepad",
    "trackball",
    "joystick",
    "touchnavigation",
    "rotaryencoder",
];

/// `input ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let mut rest = args;
    if let Some(first) = rest.first() {
        if SOURCES.contains(first) {
            rest = &rest[1..];
        }
    }
    if rest.first() == Some(&"-d") {
        rest = rest.get(2..).unwrap_or(&[]);
    }
    match rest {
        ["tap", x, y, ..] => match (coordinate(x), coordinate(y)) {
            (Some(x), Some(y)) => {
                phone.tap(x, y);
                CommandOutput::default()
            }
            _ => usage("tap"),
        },
        ["swipe" | "draganddrop", x1, y1, x2, y2, more @ ..] => {
            swipe(phone, [x1, y1, x2, y2], more)
        }
        ["keyevent", keys @ ..] => keyevent(phone, keys),
        ["text", text, ..] => {
            // `%s` is a space; characters outside ASCII do not map to key events on a real
            // phone, so they are dropped (use the ADB keyboard for them).
            let text: String = text
                .replace("%s", " ")
                .chars()
                .filter(|c| c.is_ascii() && !c.is_ascii_control())
                .collect();
            phone.text(&text);
            CommandOutput::default()
        }
        ["press", ..] => {
            phone.key(23);
            CommandOutput::default()
        }
        [cmd, ..] => CommandOutput::fail(1, format!("Error: Unknown command: {cmd}\n")),
        [] => CommandOutput::fail(
            1,
            "Usage: input [<source>] [-d DISPLAY_ID] <command> [<arg>...]\n",
        ),
    }
}

/// A coordinate, rounded to a pixel.
fn coordinate(s: &str) -> Option<i32> {
    s.parse::<f64>().ok().map(|v| v.round() as i32)
}

fn usage(what: &str) -> CommandOutput {
    CommandOutput::fail(1, format!("Error: Invalid arguments for command: {what}\n"))
}

/// `input swipe X1 Y1 X2 Y2 [DURATION_MS]`.
fn swipe(phone: &mut Phone, [x1, y1, x2, y2]: [&&str; 4], more: &[&str]) -> CommandOutput {
    let duration = more
        .first()
        .and_then(|d| d.parse::<u64>().ok())
        .unwrap_or(300);
    match (
        coordinate(x1),
        coordinate(y1),
        coordinate(x2),
        coordinate(y2),
    ) {
        (Some(x1), Some(y1), Some(x2), Some(y2)) => {
            phone.swipe(x1, y1, x2, y2, duration);
            CommandOutput::default()
        }
        _ => usage("swipe"),
    }
}

/// `input keyevent [--longpress] KEY...` (a long press does nothing more here).
fn keyevent(phone: &mut Phone, keys: &[&str]) -> CommandOutput {
    let codes: Vec<u32> = keys
        .iter()
        .filter(|k| !k.starts_with("--"))
        .map(|k| keycode::parse(k))
        .collect();
    if codes.is_empty() {
        return usage("keyevent");
    }
    for code in codes {
        phone.key(code);
    }
    CommandOutput::default()
}
