//! `am start` (a component or an intent), `am force-stop` and `am broadcast` (which the
//! ADB keyboard receives while it is the current input method).

use std::fmt::Write as _;

use base64::Engine as _;

use crate::adb::CommandOutput;
use crate::phone::{keycode, Phone, PhoneError, ADB_IME};

/// `am ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    match args.first() {
        Some(&("start" | "start-activity")) => start(phone, &args[1..]),
        Some(&("force-stop" | "kill")) => {
            for pkg in args[1..].iter().filter(|a| !a.starts_with('-')) {
                phone.force_stop(pkg);
            }
            CommandOutput::default()
        }
        Some(&"broadcast") => broadcast(phone, &args[1..]),
        Some(other) => CommandOutput::fail(255, format!("Error: Unknown command: {other}\n")),
        None => CommandOutput::fail(255, "usage: am [subcommand] [options]\n"),
    }
}

/// What `am start` was asked to start.
#[derive(Debug, Default)]
struct StartArgs<'a> {
    component: Option<&'a str>,
    action: Option<&'a str>,
    data: Option<&'a str>,
    wait: bool,
}

impl<'a> StartArgs<'a> {
    fn parse(args: &[&'a str]) -> Self {
        let mut parsed = Self::default();
        let mut i = 0;
        while i < args.len() {
            match args[i] {
                "-n" => parsed.component = args.get(i + 1).copied(),
                "-a" => parsed.action = args.get(i + 1).copied(),
                "-d" => parsed.data = args.get(i + 1).copied(),
                "-W" => {
                    parsed.wait = true;
                    i += 1;
                    continue;
                }
                "-c" | "-t" | "-f" | "--user" | "--es" | "--ei" | "--ez" => {
                    // Value-taking options we accept and ignore (`--es` takes two).
                    i += if matches!(args[i], "--es" | "--ei" | "--ez") {
                        3
                    } else {
                        2
                    };
                    continue;
                }
                a if a.starts_with('-') => {
                    i += 1;
                    continue;
                }
                _ => {
                    // A bare argument is a URI (`am start URI`).
                    parsed.data = parsed.data.or(Some(args[i]));
                    i += 1;
                    continue;
                }
            }
            i += 2;
        }
        parsed
    }
}

/// `am start ARGS`.
fn start(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let start = StartArgs::parse(args);
    let was = phone.focus_component();
    let (description, result) = if let Some(comp) = start.component {
        let Some((pkg, act)) = comp.split_once('/') else {
            return CommandOutput::fail(1, format!("Error: Bad component name: {comp}\n"));
        };
        let mut desc = String::new();
        if let Some(a) = start.action {
            let _ = write!(desc, "act={a} ");
        }
        if let Some(d) = start.data {
            let _ = write!(desc, "dat={d} ");
        }
        let _ = write!(desc, "cmp={comp}");
        let started = phone.start_component(pkg, act).map(|()| pkg.to_owned());
        (desc, started)
    } else {
        let a = start.action.unwrap_or("android.intent.action.VIEW");
        let desc = match start.data {
            Some(d) => format!("act={a} dat={d}"),
            None => format!("act={a}"),
        };
        (desc, phone.view(a, start.data.unwrap_or("")))
    };
    report_start(phone, &description, result, &was, start.wait)
}

/// What `am start` prints once the phone started `result` (the package, or why not);
/// `was` is the focused `(package, component)` before.
fn report_start(
    phone: &Phone,
    description: &str,
    result: Result<String, PhoneError>,
    was: &(String, String),
    wait: bool,
) -> CommandOutput {
    let starting = format!("Starting: Intent {{ {description} }}\n");
    let stderr = match result {
        Ok(pkg) => {
            let mut text = starting;
            let (_, comp) = phone.focus_component();
            if was.0 == pkg && was.1 == comp && pkg != "com.android.chrome" {
                text.push_str("Warning: Activity not started, intent has been delivered to currently running top-most instance.\n");
            }
            if wait {
                let _ = write!(text, "Status: ok\nLaunchState: COLD\nActivity: {comp}\nTotalTime: 312\nWaitTime: 318\nComplete\n");
            }
            return CommandOutput::ok(text);
        }
        Err(PhoneError::UnknownActivity(c) | PhoneError::UnknownPackage(c)) => {
            format!("Error type 3\nError: Activity class {{{c}}} does not exist.\n")
        }
        Err(_) => format!("Error: Activity not started, unable to resolve Intent {{ {description} flg=0x10000000 }}\n"),
    };
    CommandOutput {
        stdout: starting.into_bytes().into(),
        stderr: stderr.into_bytes(),
        exit_code: 1,
    }
}

/// `am broadcast ARGS`.
fn broadcast(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let mut action = None;
    let mut component = None;
    let mut extras: Vec<(&str, &str)> = Vec::new();
    let mut i = 0;
    while i < args.len() {
        match args[i] {
            "-a" => action = args.get(i + 1).copied(),
            "-n" => component = args.get(i + 1).copied(),
            "--es" | "--ei" | "--ez" | "--esa" | "--eia" => {
                if let (Some(k), Some(v)) = (args.get(i + 1), args.get(i + 2)) {
                    extras.push((k, v));
                }
                i += 3;
                continue;
            }
            "-p" | "--user" | "-f" | "-c" => {}
            _ => {
                i += 1;
                continue;
            }
        }
        i += 2;
    }
    let mut desc = String::new();
    if let Some(a) = action {
        let _ = write!(desc, "act={a} ");
    }
    desc.push_str("flg=0x400000");
    if let Some(c) = component {
        let _ = write!(desc, " cmp={c}");
    }
    if !extras.is_empty() {
        desc.push_str(" (has extras)");
    }
    // The ADB keyboard's receiver only exists while it is the current input method.
    if phone.state().ime.current == ADB_IME {
        adb_keyboard_receive(phone, action, &extras);
    }
    CommandOutput::ok(format!(
        "Broadcasting: Intent {{ {desc} }}\nBroadcast completed: result=0\n"
    ))
}

/// What the ADB keyboard does with a broadcast `action` and its `extras`: type text (plain
/// or base64), send a key code, press the editor action, or clear the field.
fn adb_keyboard_receive(phone: &mut Phone, action: Option<&str>, extras: &[(&str, &str)]) {
    let extra = |key: &str| extras.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
    match action {
        Some("ADB_INPUT_TEXT") => {
            if let Some(msg) = extra("msg") {
                phone.text(msg);
            }
        }
        Some("ADB_INPUT_B64") => {
            if let Some(msg) = extra("msg") {
                if let Ok(bytes) = base64::engine::general_purpose::STANDARD.decode(msg.trim()) {
                    phone.text(&String::from_utf8_lossy(&bytes));
                }
            }
        }
        Some("ADB_INPUT_CODE") => {
            if let Some(code) = extra("code").and_then(|c| c.parse().ok()) {
                phone.key(code);
            }
        }
        Some("ADB_EDITOR_CODE") => phone.key(keycode::ENTER),
        Some("ADB_CLEAR_TEXT") => phone.clear_text(),
        _ => {}
    }
}
