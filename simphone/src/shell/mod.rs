//! The phone's `/system/bin/sh`: parses a command line ([`words`]) and runs each command
//! against the [`Phone`], printing what the real Android tools print (`input`, `am`, `pm`,
//! `cmd`, `dumpsys`, `wm`, `getprop`, `settings`, `ime`, `uiautomator`, `screencap`,
//! `monkey`, `date`, a few coreutils) plus `simctl` for tests.

pub mod words;

use std::fmt::Write as _;

use base64::Engine as _;

use crate::adb::CommandOutput;
use crate::fault::Faults;
use crate::phone::{
    keycode, Phone, ADB_IME, APPS, LATIN_IME, SYSTEM_PACKAGES, THIRD_PARTY_PACKAGES,
};
use words::{Connector, Target};

/// Where `uiautomator dump` writes by default.
pub const DEFAULT_DUMP_PATH: &str = "/sdcard/window_dump.xml";

const SH: &str = "/system/bin/sh";

/// What a command runs against.
#[derive(Debug)]
pub struct Shell<'a> {
    /// The phone.
    pub phone: &'a mut Phone,
    /// Fault switches (for `simctl fault`).
    pub faults: &'a Faults,
}

fn out(text: impl Into<String>) -> CommandOutput {
    CommandOutput::ok(text.into().into_bytes())
}

fn err(code: u8, text: impl Into<String>) -> CommandOutput {
    CommandOutput::fail(code, text.into().into_bytes())
}

impl Shell<'_> {
    /// Runs a whole command line.
    pub fn run_line(&mut self, line: &str) -> CommandOutput {
        let pipelines = match words::parse(line) {
            Ok(p) => p,
            Err(e) => return err(1, format!("{SH}: {e}\n")),
        };
        let mut total = CommandOutput::default();
        for (connector, pipeline) in pipelines {
            let run = match connector {
                Connector::Always => true,
                Connector::And => total.exit_code == 0,
                Connector::Or => total.exit_code != 0,
            };
            if !run {
                continue;
            }
            let mut stdin = Vec::new();
            let mut last = CommandOutput::default();
            let mut stderr = Vec::new();
            for command in &pipeline.commands {
                let mut input = std::mem::take(&mut stdin);
                for r in &command.redirects {
                    if let (0, Target::File(path)) = (r.fd, &r.target) {
                        input = self
                            .phone
                            .read_file(path)
                            .map(<[u8]>::to_vec)
                            .unwrap_or_default();
                    }
                }
                let mut result = if command.words.is_empty() {
                    CommandOutput::default()
                } else {
                    self.run(&command.words, &input)
                };
                self.redirect(&mut result, &command.redirects);
                stdin = std::mem::take(&mut result.stdout);
                stderr.extend(std::mem::take(&mut result.stderr));
                last = result;
            }
            last.stdout = stdin;
            last.stderr = stderr;
            total.append(last);
        }
        total
    }

    fn redirect(&mut self, result: &mut CommandOutput, redirects: &[words::Redirect]) {
        for r in redirects {
            match (&r.target, r.fd) {
                (Target::Fd(1), 2) => {
                    let e = std::mem::take(&mut result.stderr);
                    result.stdout.extend(e);
                }
                (Target::Fd(2), 1) => {
                    let o = std::mem::take(&mut result.stdout);
                    result.stderr.extend(o);
                }
                (Target::File(path), fd @ (1 | 2)) => {
                    let bytes = if fd == 1 {
                        std::mem::take(&mut result.stdout)
                    } else {
                        std::mem::take(&mut result.stderr)
                    };
                    if path != "/dev/null" {
                        let mut content = if r.append {
                            self.phone
                                .read_file(path)
                                .map(<[u8]>::to_vec)
                                .unwrap_or_default()
                        } else {
                            Vec::new()
                        };
                        content.extend(bytes);
                        self.phone.write_file(path, content);
                    }
                }
                _ => {}
            }
        }
    }

    /// Runs one command (argv) with `stdin`.
    pub fn run(&mut self, argv: &[String], stdin: &[u8]) -> CommandOutput {
        let name = argv[0].rsplit('/').next().unwrap_or(&argv[0]);
        let args: Vec<&str> = argv[1..].iter().map(String::as_str).collect();
        match name {
            "echo" => echo(&args),
            "true" => CommandOutput::default(),
            "false" => CommandOutput::fail(1, Vec::new()),
            "exit" => CommandOutput::fail(args.first().and_then(|a| a.parse().ok()).unwrap_or(0), Vec::new()),
            "sleep" => CommandOutput::default(),
            "id" => out("uid=2000(shell) gid=2000(shell) groups=2000(shell),1004(input),1007(log),1011(adb),1015(sdcard_rw),1028(sdcard_r),3003(inet) context=u:r:shell:s0\n"),
            "whoami" => out("shell\n"),
            "cat" => self.cat(&args, stdin),
            "ls" => self.ls(&args),
            "rm" => self.rm(&args),
            "grep" => grep(&args, stdin),
            "head" => head_tail(&args, stdin, true),
            "tail" => head_tail(&args, stdin, false),
            "wc" => out(format!("{}\n", stdin.iter().filter(|b| **b == b'\n').count())),
            "which" => which(&args),
            "sh" => match args.as_slice() {
                ["-c", line, ..] => self.run_line(line),
                _ => err(1, format!("{SH}: interactive sh is not supported here\n")),
            },
            "getprop" => self.getprop(&args),
            "date" => self.date(&args),
            "wm" => self.wm(&args),
            "input" => self.input(&args),
            "am" => self.am(&args),
            "monkey" => self.monkey(&args),
            "pm" => self.pm(&args),
            "cmd" => self.cmd(&args),
            "dumpsys" => self.dumpsys(&args),
            "settings" => self.settings(&args),
            "ime" => self.ime(&args),
            "uiautomator" => self.uiautomator(&args),
            "screencap" => self.screencap(&args),
            "simctl" => self.simctl(&args),
            _ => err(127, format!("{SH}: {}: not found\n", argv[0])),
        }
    }

    fn cat(&self, args: &[&str], stdin: &[u8]) -> CommandOutput {
        if args.is_empty() || args == ["-"] {
            return CommandOutput::ok(stdin.to_vec());
        }
        let mut result = CommandOutput::default();
        for path in args {
            match self.phone.read_file(path) {
                Some(bytes) => result.stdout.extend_from_slice(bytes),
                None => {
                    result
                        .stderr
                        .extend(format!("cat: {path}: No such file or directory\n").into_bytes());
                    result.exit_code = 1;
                }
            }
        }
        result
    }

    fn ls(&self, args: &[&str]) -> CommandOutput {
        let dir = args
            .iter()
            .find(|a| !a.starts_with('-'))
            .copied()
            .unwrap_or("/sdcard");
        let prefix = format!("{}/", dir.trim_end_matches('/'));
        let mut listing = String::new();
        for name in self.phone.file_names() {
            if let Some(rest) = name.strip_prefix(&prefix) {
                if !rest.contains('/') {
                    listing.push_str(rest);
                    listing.push('\n');
                }
            } else if name == dir {
                listing.push_str(&name);
                listing.push('\n');
            }
        }
        out(listing)
    }

    fn rm(&mut self, args: &[&str]) -> CommandOutput {
        let force = args.iter().any(|a| a.starts_with('-') && a.contains('f'));
        let mut result = CommandOutput::default();
        for path in args.iter().filter(|a| !a.starts_with('-')) {
            if !self.phone.remove_file(path) && !force {
                result
                    .stderr
                    .extend(format!("rm: {path}: No such file or directory\n").into_bytes());
                result.exit_code = 1;
            }
        }
        result
    }

    fn props(&self) -> Vec<(&'static str, String)> {
        let c = self.phone.config();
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

    fn getprop(&self, args: &[&str]) -> CommandOutput {
        let props = self.props();
        match args.first() {
            Some(name) => {
                let value = props
                    .iter()
                    .find(|(k, _)| k == name)
                    .map(|(_, v)| v.clone())
                    .or_else(|| args.get(1).map(|d| (*d).to_owned()));
                out(format!("{}\n", value.unwrap_or_default()))
            }
            None => out(props
                .iter()
                .map(|(k, v)| format!("[{k}]: [{v}]\n"))
                .collect::<String>()),
        }
    }

    fn date(&self, args: &[&str]) -> CommandOutput {
        let clock = &self.phone.state().clock;
        let (h, m) = clock.split_once(':').map_or((9, 30), |(h, m)| {
            (h.parse().unwrap_or(9), m.parse().unwrap_or(30))
        });
        let (h, m): (u64, u64) = (h, m);
        match args.first().and_then(|a| a.strip_prefix('+')) {
            Some(fmt) => {
                let epoch = 1_748_822_400 + h * 3600 + m * 60;
                let s = fmt
                    .replace("%Y", "2025")
                    .replace("%m", "06")
                    .replace("%d", "02")
                    .replace("%H", &format!("{h:02}"))
                    .replace("%M", &format!("{m:02}"))
                    .replace("%S", "00")
                    .replace("%s", &epoch.to_string());
                out(format!("{s}\n"))
            }
            None => out(format!("Mon Jun  2 {h:02}:{m:02}:00 UTC 2025\n")),
        }
    }

    fn wm(&self, args: &[&str]) -> CommandOutput {
        let c = self.phone.config();
        match args.first() {
            Some(&"size") => out(format!("Physical size: {}x{}\n", c.width, c.height)),
            Some(&"density") => out(format!("Physical density: {}\n", c.density)),
            _ => err(
                255,
                "Error: unknown command; try 'wm size' or 'wm density'\n",
            ),
        }
    }

    fn input(&mut self, args: &[&str]) -> CommandOutput {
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
        let mut rest = args;
        if let Some(first) = rest.first() {
            if SOURCES.contains(first) {
                rest = &rest[1..];
            }
        }
        if rest.first() == Some(&"-d") {
            rest = rest.get(2..).unwrap_or(&[]);
        }
        let num = |s: &str| s.parse::<f64>().ok().map(|v| v.round() as i32);
        let usage = |what: &str| err(1, format!("Error: Invalid arguments for command: {what}\n"));
        match rest {
            ["tap", x, y, ..] => match (num(x), num(y)) {
                (Some(x), Some(y)) => {
                    self.phone.tap(x, y);
                    CommandOutput::default()
                }
                _ => usage("tap"),
            },
            ["swipe" | "draganddrop", x1, y1, x2, y2, more @ ..] => {
                let duration = more
                    .first()
                    .and_then(|d| d.parse::<u64>().ok())
                    .unwrap_or(300);
                match (num(x1), num(y1), num(x2), num(y2)) {
                    (Some(x1), Some(y1), Some(x2), Some(y2)) => {
                        self.phone.swipe(x1, y1, x2, y2, duration);
                        CommandOutput::default()
                    }
                    _ => usage("swipe"),
                }
            }
            ["keyevent", keys @ ..] => {
                let long = keys.contains(&"--longpress");
                let codes: Vec<u32> = keys
                    .iter()
                    .filter(|k| !k.starts_with("--"))
                    .map(|k| keycode::parse(k))
                    .collect();
                if codes.is_empty() {
                    return usage("keyevent");
                }
                for code in codes {
                    self.phone.key(code);
                    if long && code == keycode::HOME {
                        // Long-pressing home opens the assistant on a real phone; here, nothing more.
                    }
                }
                CommandOutput::default()
            }
            ["text", text, ..] => {
                // `%s` is a space; characters outside ASCII do not map to key events on a real
                // phone, so they are dropped (use the ADB keyboard for them).
                let text: String = text
                    .replace("%s", " ")
                    .chars()
                    .filter(|c| c.is_ascii() && !c.is_ascii_control())
                    .collect();
                self.phone.text(&text);
                CommandOutput::default()
            }
            ["press", ..] => {
                self.phone.key(23);
                CommandOutput::default()
            }
            [cmd, ..] => err(1, format!("Error: Unknown command: {cmd}\n")),
            [] => err(
                1,
                "Usage: input [<source>] [-d DISPLAY_ID] <command> [<arg>...]\n",
            ),
        }
    }

    fn am(&mut self, args: &[&str]) -> CommandOutput {
        match args.first() {
            Some(&("start" | "start-activity")) => self.am_start(&args[1..]),
            Some(&("force-stop" | "kill")) => {
                for pkg in args[1..].iter().filter(|a| !a.starts_with('-')) {
                    self.phone.force_stop(pkg);
                }
                CommandOutput::default()
            }
            Some(&"broadcast") => self.am_broadcast(&args[1..]),
            Some(other) => err(255, format!("Error: Unknown command: {other}\n")),
            None => err(255, "usage: am [subcommand] [options]\n"),
        }
    }

    fn am_start(&mut self, args: &[&str]) -> CommandOutput {
        let mut component = None;
        let mut action = None;
        let mut data = None;
        let mut wait = false;
        let mut i = 0;
        while i < args.len() {
            match args[i] {
                "-n" => component = args.get(i + 1).copied(),
                "-a" => action = args.get(i + 1).copied(),
                "-d" => data = args.get(i + 1).copied(),
                "-W" => {
                    wait = true;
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
                    data = data.or(Some(args[i]));
                    i += 1;
                    continue;
                }
            }
            i += 2;
        }
        let was = self.phone.focus_component();
        let (description, result) = if let Some(comp) = component {
            let Some((pkg, act)) = comp.split_once('/') else {
                return err(1, format!("Error: Bad component name: {comp}\n"));
            };
            let mut desc = String::new();
            if let Some(a) = action {
                let _ = write!(desc, "act={a} ");
            }
            if let Some(d) = data {
                let _ = write!(desc, "dat={d} ");
            }
            let _ = write!(desc, "cmp={comp}");
            (
                desc,
                self.phone
                    .start_component(pkg, act)
                    .map(|()| pkg.to_owned()),
            )
        } else {
            let a = action.unwrap_or("android.intent.action.VIEW");
            let desc = match data {
                Some(d) => format!("act={a} dat={d}"),
                None => format!("act={a}"),
            };
            (desc, self.phone.view(a, data.unwrap_or("")))
        };
        match result {
            Ok(pkg) => {
                let mut text = format!("Starting: Intent {{ {description} }}\n");
                if was.0 == pkg && was.1 == self.phone.focus_component().1 && pkg != "com.android.chrome" {
                    text.push_str("Warning: Activity not started, intent has been delivered to currently running top-most instance.\n");
                }
                if wait {
                    let (_, comp) = self.phone.focus_component();
                    let _ = write!(text, "Status: ok\nLaunchState: COLD\nActivity: {comp}\nTotalTime: 312\nWaitTime: 318\nComplete\n");
                }
                out(text)
            }
            Err(crate::phone::PhoneError::UnknownActivity(c) | crate::phone::PhoneError::UnknownPackage(c)) => CommandOutput {
                stdout: format!("Starting: Intent {{ {description} }}\n").into_bytes(),
                stderr: format!("Error type 3\nError: Activity class {{{c}}} does not exist.\n").into_bytes(),
                exit_code: 1,
            },
            Err(_) => CommandOutput {
                stdout: format!("Starting: Intent {{ {description} }}\n").into_bytes(),
                stderr: format!("Error: Activity not started, unable to resolve Intent {{ {description} flg=0x10000000 }}\n").into_bytes(),
                exit_code: 1,
            },
        }
    }

    fn am_broadcast(&mut self, args: &[&str]) -> CommandOutput {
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
        let extra = |key: &str| extras.iter().find(|(k, _)| *k == key).map(|(_, v)| *v);
        // The ADB keyboard's receiver only exists while it is the current input method.
        if self.phone.state().ime.current == ADB_IME {
            match action {
                Some("ADB_INPUT_TEXT") => {
                    if let Some(msg) = extra("msg") {
                        self.phone.text(msg);
                    }
                }
                Some("ADB_INPUT_B64") => {
                    if let Some(msg) = extra("msg") {
                        if let Ok(bytes) =
                            base64::engine::general_purpose::STANDARD.decode(msg.trim())
                        {
                            self.phone.text(&String::from_utf8_lossy(&bytes));
                        }
                    }
                }
                Some("ADB_INPUT_CODE") => {
                    if let Some(code) = extra("code").and_then(|c| c.parse().ok()) {
                        self.phone.key(code);
                    }
                }
                Some("ADB_EDITOR_CODE") => self.phone.key(keycode::ENTER),
                Some("ADB_CLEAR_TEXT") => self.phone.clear_text(),
                _ => {}
            }
        }
        out(format!(
            "Broadcasting: Intent {{ {desc} }}\nBroadcast completed: result=0\n"
        ))
    }

    fn monkey(&mut self, args: &[&str]) -> CommandOutput {
        let pkg = args
            .iter()
            .position(|a| *a == "-p")
            .and_then(|i| args.get(i + 1));
        let Some(pkg) = pkg else {
            return err(1, "** Error: you must specify a package with -p\n");
        };
        match self.phone.launch(pkg) {
            Ok(_) => out(format!(
                "  bash arg: -p\n  bash arg: {pkg}\n  bash arg: -c\n  bash arg: android.intent.category.LAUNCHER\n  bash arg: 1\nargs: [-p, {pkg}, -c, android.intent.category.LAUNCHER, 1]\nEvents injected: 1\n## Network stats: elapsed time=14ms (0ms mobile, 0ms wifi, 14ms not connected)\n"
            )),
            Err(_) => err(251, "** No activities found to run, monkey aborted.\n"),
        }
    }

    fn all_packages() -> Vec<(&'static str, bool)> {
        let mut all: Vec<(&'static str, bool)> =
            APPS.iter().map(|a| (a.package, a.third_party)).collect();
        all.extend(SYSTEM_PACKAGES.iter().map(|p| (*p, false)));
        all.extend(THIRD_PARTY_PACKAGES.iter().map(|p| (*p, true)));
        all.sort_unstable();
        all.dedup();
        all
    }

    fn list_packages(args: &[&str]) -> CommandOutput {
        let third = args.contains(&"-3");
        let system = args.contains(&"-s");
        let paths = args.contains(&"-f");
        let filter = args.iter().rev().find(|a| !a.starts_with('-')).copied();
        let mut text = String::new();
        for (pkg, third_party) in Self::all_packages() {
            if (third && !third_party)
                || (system && third_party)
                || filter.is_some_and(|f| !pkg.contains(f))
            {
                continue;
            }
            if paths {
                let dir = if third_party {
                    "/data/app"
                } else {
                    "/system/app"
                };
                let _ = writeln!(text, "package:{dir}/{pkg}/base.apk={pkg}");
            } else {
                let _ = writeln!(text, "package:{pkg}");
            }
        }
        out(text)
    }

    fn pm(&mut self, args: &[&str]) -> CommandOutput {
        match args {
            ["list", "packages", rest @ ..] => Self::list_packages(rest),
            ["path", pkg, ..] => match Self::all_packages().iter().find(|(p, _)| p == pkg) {
                Some((p, third)) => out(format!(
                    "package:{}/{p}/base.apk\n",
                    if *third { "/data/app" } else { "/system/app" }
                )),
                None => CommandOutput::fail(1, Vec::new()),
            },
            ["clear", pkg, ..] => {
                self.phone.force_stop(pkg);
                out("Success\n")
            }
            [other, ..] => err(1, format!("Unknown command: {other}\n")),
            [] => err(1, "usage: pm [list|path|clear] ...\n"),
        }
    }

    fn cmd(&mut self, args: &[&str]) -> CommandOutput {
        match args {
            ["package", "resolve-activity", rest @ ..] => {
                let mut i = 0;
                let mut pkg = None;
                while i < rest.len() {
                    match rest[i] {
                        "-c" | "-a" | "--user" | "-d" | "-t" => i += 2,
                        a if a.starts_with('-') => i += 1,
                        a => {
                            pkg = Some(a);
                            i += 1;
                        }
                    }
                }
                match pkg.and_then(crate::phone::state::find_app) {
                    Some(app) => out(format!(
                        "priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\n{}\n",
                        app.component()
                    )),
                    None => out("No activity found\n"),
                }
            }
            ["package", "list", "packages", rest @ ..] => Self::list_packages(rest),
            ["package", rest @ ..] => self.pm(rest),
            ["input_method", rest @ ..] => self.ime(rest),
            ["statusbar", "collapse" | "expand-notifications" | "expand-settings", ..] => {
                CommandOutput::default()
            }
            [service, ..] => err(255, format!("cmd: Can't find service: {service}\n")),
            [] => err(255, "cmd: no service specified\n"),
        }
    }

    fn window_hash(component: &str) -> String {
        // A stable 7-hex-digit token, like the identity hash in `Window{...}`.
        let h = component.bytes().fold(0x811c_9dc5u32, |h, b| {
            (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
        });
        format!("{:07x}", h & 0x0fff_ffff)
    }

    fn dumpsys(&self, args: &[&str]) -> CommandOutput {
        let (pkg, component) = self.phone.focus_component();
        let full = match crate::phone::state::find_app(&pkg) {
            Some(app) if component == app.component() => format!("{pkg}/{}", app.full_activity()),
            _ => component.replacen("/.", &format!("/{pkg}."), 1),
        };
        let win = Self::window_hash(&full);
        let rec = Self::window_hash(&component);
        let st = self.phone.state();
        match args.first() {
            Some(&"window") => {
                let c = self.phone.config();
                let ime_line = if st.keyboard_visible {
                    format!("  mInputMethodWindow=Window{{{} u0 InputMethod}}\n", Self::window_hash("InputMethod"))
                } else {
                    String::new()
                };
                out(format!(
                    "WINDOW MANAGER WINDOWS (dumpsys window windows)\n  Window #0 Window{{{win} u0 {full}}}:\n    mDisplayId=0 rootTaskId=12 mSession=Session{{5a1c2d3 4321:u0a10123}} mClient=android.os.BinderProxy@1c2e3f4\n    mOwnerUid=10123 showForAllUsers=false package={pkg} appop=NONE\n    mAttrs={{(0,0)(fillxfill) sim={{adjust=resize}} ty=BASE_APPLICATION fmt=TRANSPARENT}}\n    Requested w={w} h={h} mLayoutSeq=42\n    mHasSurface=true isReadyForDisplay()=true mWindowRemovalAllowed=false\n\n  mGlobalConfiguration={{1.0 ?mcc?mnc [en_US] ldltr sw411dp w411dp h914dp {density}dpi nrml long port finger qwerty/v/v dpad/v winConfig={{ mBounds=Rect(0, 0 - {w}, {h}) mAppBounds=Rect(0, 0 - {w}, {h}) mWindowingMode=fullscreen mDisplayWindowingMode=fullscreen mActivityType=undefined mAlwaysOnTop=undefined mRotation=ROTATION_0}} s.1}}\n  mHasPermanentDpad=false\n  mTopFocusedDisplayId=0\n{ime_line}  mCurrentFocus=Window{{{win} u0 {full}}}\n  mFocusedApp=ActivityRecord{{{rec} u0 {component} t12}}\n  mInputMethodTarget in display# 0 Window{{{win} u0 {full}}}\n  mInTouchMode=true\n  mDisplayFrozen=false\n",
                    w = c.width,
                    h = c.height,
                    density = c.density
                ))
            }
            Some(&"activity") => out(format!(
                "ACTIVITY MANAGER ACTIVITIES (dumpsys activity activities)\nDisplay #0 (activities from top to bottom):\n  * Task{{9d3e1b2 #12 type=standard A=10123:{pkg} U=0 visible=true mode=fullscreen translucent=false sz=1}}\n    * Hist  #0: ActivityRecord{{{rec} u0 {component} t12}}\n\n  ResumedActivity: ActivityRecord{{{rec} u0 {component} t12}}\n  mResumedActivity: ActivityRecord{{{rec} u0 {component} t12}}\n  topResumedActivity=ActivityRecord{{{rec} u0 {component} t12}}\n"
            )),
            Some(&"input_method") => out(format!(
                "Current Input Method Manager state:\n  mCurMethodId={}\n  mCurFocusedWindow=Window{{{win} u0 {full}}}\n  mInputShown={}\n  mIsInputViewShown={}\n  mEnabledInputMethods={}\n",
                st.ime.current,
                st.keyboard_visible,
                st.keyboard_visible && st.ime.current != ADB_IME,
                st.ime.enabled.join(",")
            )),
            Some(&"battery") => out("Current Battery Service state:\n  AC powered: true\n  USB powered: false\n  status: 5\n  health: 2\n  present: true\n  level: 100\n  scale: 100\n"),
            Some(other) => out(format!("Can't find service: {other}\n")),
            None => out("Currently running services:\n  activity\n  battery\n  input_method\n  window\n"),
        }
    }

    fn settings(&mut self, args: &[&str]) -> CommandOutput {
        let st = self.phone.state();
        let get = |ns: &str, key: &str| -> String {
            match (ns, key) {
                ("secure", "default_input_method") => st.ime.current.clone(),
                ("secure", "enabled_input_methods") => st.ime.enabled.join(":"),
                ("global", "airplane_mode_on") => u8::from(st.settings.airplane_mode).to_string(),
                ("global", "wifi_on") => u8::from(st.settings.wifi).to_string(),
                ("global", "bluetooth_on") => u8::from(st.settings.bluetooth).to_string(),
                ("system", "screen_brightness") => {
                    (u32::from(st.settings.brightness) * 255 / 100).to_string()
                }
                _ => "null".to_owned(),
            }
        };
        match args {
            ["get", ns, key, ..] => out(format!("{}\n", get(ns, key))),
            ["put", ns, key, value, ..] => {
                let on = *value == "1" || *value == "true";
                let mut st = self.phone.state();
                match (*ns, *key) {
                    ("global", "airplane_mode_on") => st.settings.airplane_mode = on,
                    ("global", "wifi_on") => st.settings.wifi = on,
                    ("global", "bluetooth_on") => st.settings.bluetooth = on,
                    ("system", "screen_brightness") => {
                        st.settings.brightness =
                            value.parse::<u32>().map_or(st.settings.brightness, |v| {
                                u8::try_from(v.min(255) * 100 / 255).unwrap_or(100)
                            });
                    }
                    _ => return CommandOutput::default(),
                }
                self.set_state(&st);
                CommandOutput::default()
            }
            _ => err(1, "usage: settings [get|put] NAMESPACE KEY [VALUE]\n"),
        }
    }

    fn set_state(&mut self, st: &crate::phone::PhoneState) {
        if let Ok(json) = serde_json::to_string(st) {
            // Only fields this shell changed differ; the document round-trips by construction.
            let _ = self.phone.load_state_json(&json);
        }
    }

    fn ime(&mut self, args: &[&str]) -> CommandOutput {
        let installed = [LATIN_IME, ADB_IME];
        let mut st = self.phone.state();
        match args {
            ["list", flags @ ..] => {
                let all = flags.contains(&"-a");
                let short = flags.contains(&"-s");
                let mut text = String::new();
                for id in installed {
                    if !all && !st.ime.enabled.iter().any(|e| e == id) {
                        continue;
                    }
                    if short {
                        let _ = writeln!(text, "{id}");
                    } else {
                        let pkg = id.split('/').next().unwrap_or(id);
                        let _ = writeln!(text, "{id}:\n  mId={id} mSettingsActivityName=null\n  mIsVrOnly=false mSupportsSwitchingToNextInputMethod=false\n  mIsDefaultResId=0x0\n  Service:\n    priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\n    ServiceInfo:\n      name={}\n      packageName={pkg}\n      enabled=true exported=true directBootAware=false\n      permission=android.permission.BIND_INPUT_METHOD", id.split('/').nth(1).unwrap_or(""));
                    }
                }
                out(text)
            }
            ["enable", flags @ ..] => {
                let Some(id) = flags.iter().rev().find(|a| !a.starts_with('-')) else {
                    return err(1, "Error: no input method id given\n");
                };
                if !installed.contains(id) {
                    return err(
                        1,
                        format!("Unknown input method {id} cannot be enabled for user #0\n"),
                    );
                }
                let already = st.ime.enabled.iter().any(|e| e == id);
                if !already {
                    st.ime.enabled.push((*id).to_owned());
                    self.set_state(&st);
                }
                out(format!(
                    "Input method {id}: {}\n",
                    if already {
                        "already enabled"
                    } else {
                        "now enabled"
                    }
                ))
            }
            ["disable", flags @ ..] => {
                let Some(id) = flags.iter().rev().find(|a| !a.starts_with('-')) else {
                    return err(1, "Error: no input method id given\n");
                };
                let was = st.ime.enabled.iter().any(|e| e == id);
                st.ime.enabled.retain(|e| e != id);
                if st.ime.current == *id {
                    st.ime.current = st
                        .ime
                        .enabled
                        .first()
                        .cloned()
                        .unwrap_or_else(|| LATIN_IME.to_owned());
                }
                self.set_state(&st);
                out(format!(
                    "Input method {id}: {}\n",
                    if was {
                        "now disabled"
                    } else {
                        "already disabled"
                    }
                ))
            }
            ["set", flags @ ..] => {
                let Some(id) = flags.iter().rev().find(|a| !a.starts_with('-')) else {
                    return err(1, "Error: no input method id given\n");
                };
                if !st.ime.enabled.iter().any(|e| e == id) {
                    return err(
                        1,
                        format!("Unknown input method {id} cannot be selected for user #0\n"),
                    );
                }
                st.ime.current = (*id).to_owned();
                self.set_state(&st);
                out(format!("Input method {id} selected for user #0\n"))
            }
            ["reset", ..] => {
                st.ime = crate::phone::state::Ime::default();
                self.set_state(&st);
                out(format!("Reset current and enabled IMEs for user #0\n  Selected: {LATIN_IME}\n   Enabled: {LATIN_IME}\n"))
            }
            _ => err(1, "usage: ime [list|enable|disable|set|reset] ...\n"),
        }
    }

    fn uiautomator(&mut self, args: &[&str]) -> CommandOutput {
        match args {
            ["dump", rest @ ..] => {
                let path = rest
                    .iter()
                    .find(|a| !a.starts_with('-'))
                    .copied()
                    .unwrap_or(DEFAULT_DUMP_PATH);
                let xml = self.phone.ui_dump();
                if path == "/dev/tty" || path == "/dev/stdout" {
                    return out(format!("{xml}UI hierchary dumped to: {path}\n"));
                }
                self.phone.write_file(path, xml.into_bytes());
                out(format!("UI hierchary dumped to: {path}\n"))
            }
            _ => err(1, "Usage: uiautomator dump [--compressed] [file]\n"),
        }
    }

    fn screencap(&mut self, args: &[&str]) -> CommandOutput {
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
            self.phone.screencap_png()
        } else {
            self.phone.screencap_raw()
        };
        match (bytes, file) {
            (Ok(bytes), Some(path)) => {
                self.phone.write_file(path, bytes.as_ref().clone());
                CommandOutput::default()
            }
            (Ok(bytes), None) => CommandOutput::ok(bytes.as_ref().clone()),
            (Err(e), _) => err(1, format!("screencap: {e}\n")),
        }
    }

    fn simctl(&mut self, args: &[&str]) -> CommandOutput {
        match args {
            ["state", ..] => match serde_json::to_string_pretty(&self.phone.state()) {
                Ok(json) => out(json + "\n"),
                Err(e) => err(1, format!("simctl: {e}\n")),
            },
            ["reset", ..] => {
                self.phone.reset();
                out("reset\n")
            }
            ["load", path, ..] => {
                let text = match self.phone.read_file(path) {
                    Some(bytes) => String::from_utf8_lossy(bytes).into_owned(),
                    None => match std::fs::read_to_string(path) {
                        Ok(t) => t,
                        Err(e) => return err(1, format!("simctl: cannot read {path}: {e}\n")),
                    },
                };
                match self.phone.load_state_json(&text) {
                    Ok(()) => out("loaded\n"),
                    Err(e) => err(1, format!("simctl: {e}\n")),
                }
            }
            ["set", json, ..] => match self.phone.load_state_json(json) {
                Ok(()) => out("loaded\n"),
                Err(e) => err(1, format!("simctl: {e}\n")),
            },
            ["clock", hhmm, ..] => match hhmm
                .split_once(':')
                .map(|(h, m)| (h.parse::<u8>(), m.parse::<u8>()))
            {
                Some((Ok(h), Ok(m))) if h < 24 && m < 60 => {
                    self.phone.set_clock(h, m);
                    out(format!("clock {h:02}:{m:02}\n"))
                }
                _ => err(1, format!("simctl: bad time {hhmm}, want HH:MM\n")),
            },
            ["fault", rest @ ..] => self.fault(rest),
            _ => out(SIMCTL_HELP),
        }
    }

    fn fault(&mut self, args: &[&str]) -> CommandOutput {
        match args {
            ["drop-after", n, ..] => match n.parse() {
                Ok(n) => {
                    self.faults.drop_after_commands(n);
                    out(format!("connection drops after {n} more command(s)\n"))
                }
                Err(_) => err(1, "simctl: drop-after wants a number\n"),
            },
            ["delay", ms, ..] => match ms.parse() {
                Ok(ms) => {
                    self.faults.set_delay_ms(ms);
                    out(format!("responses delayed by {ms} ms\n"))
                }
                Err(_) => err(1, "simctl: delay wants milliseconds\n"),
            },
            ["freeze", ..] => {
                self.faults.set_frozen(true);
                out("screen frozen\n")
            }
            ["unfreeze", ..] => {
                self.faults.set_frozen(false);
                out("screen unfrozen\n")
            }
            ["clear", ..] => {
                self.faults.clear();
                out("faults cleared\n")
            }
            _ => match serde_json::to_string(&self.faults.snapshot()) {
                Ok(json) => out(json + "\n"),
                Err(e) => err(1, format!("simctl: {e}\n")),
            },
        }
    }
}

const SIMCTL_HELP: &str = "usage: simctl COMMAND\n  state                 print the phone state as JSON\n  reset                 back to the default state\n  load FILE             load state JSON (phone storage, else host path)\n  set JSON              load state JSON given inline\n  clock HH:MM           set the status-bar clock\n  fault                 show faults\n  fault drop-after N    drop the connection on the command after the next N\n  fault delay MS        delay every response\n  fault freeze|unfreeze freeze the screen\n  fault clear           remove all faults\n";

fn echo(args: &[&str]) -> CommandOutput {
    let (newline, args) = match args.first() {
        Some(&"-n") => (false, &args[1..]),
        _ => (true, args),
    };
    let mut text = args.join(" ");
    if newline {
        text.push('\n');
    }
    out(text)
}

fn which(args: &[&str]) -> CommandOutput {
    const KNOWN: &[&str] = &[
        "am",
        "cat",
        "cmd",
        "date",
        "dumpsys",
        "echo",
        "getprop",
        "grep",
        "head",
        "id",
        "ime",
        "input",
        "ls",
        "monkey",
        "pm",
        "rm",
        "screencap",
        "settings",
        "sh",
        "sleep",
        "tail",
        "uiautomator",
        "wc",
        "wm",
    ];
    let mut result = CommandOutput::default();
    for a in args {
        if KNOWN.contains(a) {
            result
                .stdout
                .extend(format!("/system/bin/{a}\n").into_bytes());
        } else {
            result.exit_code = 1;
        }
    }
    result
}

fn grep(args: &[&str], stdin: &[u8]) -> CommandOutput {
    let mut ignore_case = false;
    let mut invert = false;
    let mut extended = false;
    let mut pattern = None;
    for a in args {
        match *a {
            "-i" => ignore_case = true,
            "-v" => invert = true,
            "-E" | "-e" => extended = a == &"-E",
            a if a.starts_with('-') && a.len() > 1 && pattern.is_none() => {
                ignore_case |= a.contains('i');
                invert |= a.contains('v');
                extended |= a.contains('E');
            }
            a if pattern.is_none() => pattern = Some(a),
            _ => {}
        }
    }
    let Some(pattern) = pattern else {
        return err(2, "usage: grep [-iEv] PATTERN\n");
    };
    let norm = |s: &str| {
        if ignore_case {
            s.to_lowercase()
        } else {
            s.to_owned()
        }
    };
    // Alternation is the one regex feature tools use on dumpsys output (`a|b`, `a\|b`).
    let alternatives: Vec<String> = if extended {
        pattern.split('|').map(norm).collect()
    } else {
        pattern.split("\\|").map(norm).collect()
    };
    let text = String::from_utf8_lossy(stdin);
    let mut matched = String::new();
    for line in text.lines() {
        let l = norm(line);
        if alternatives.iter().any(|p| l.contains(p.as_str())) != invert {
            matched.push_str(line);
            matched.push('\n');
        }
    }
    if matched.is_empty() {
        CommandOutput::fail(1, Vec::new())
    } else {
        out(matched)
    }
}

fn head_tail(args: &[&str], stdin: &[u8], head: bool) -> CommandOutput {
    let mut n = 10usize;
    let mut iter = args.iter();
    while let Some(a) = iter.next() {
        if *a == "-n" {
            n = iter.next().and_then(|v| v.parse().ok()).unwrap_or(10);
        } else if let Some(v) = a.strip_prefix("-n").or_else(|| a.strip_prefix('-')) {
            n = v.parse().unwrap_or(n);
        }
    }
    let text = String::from_utf8_lossy(stdin);
    let lines: Vec<&str> = text.lines().collect();
    let pick: &[&str] = if head {
        &lines[..n.min(lines.len())]
    } else {
        &lines[lines.len().saturating_sub(n)..]
    };
    out(pick.iter().map(|l| format!("{l}\n")).collect::<String>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phone::PhoneConfig;
    use std::sync::Arc;

    fn with_shell<T>(f: impl FnOnce(&mut Shell<'_>) -> T) -> T {
        let faults = Arc::new(Faults::new());
        let mut phone = Phone::new(PhoneConfig::default(), Arc::clone(&faults)).expect("phone");
        let mut sh = Shell {
            phone: &mut phone,
            faults: &faults,
        };
        f(&mut sh)
    }

    fn stdout(sh: &mut Shell<'_>, line: &str) -> String {
        let o = sh.run_line(line);
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    #[test]
    fn unknown_command_is_127() {
        with_shell(|sh| {
            let o = sh.run_line("frobnicate --x");
            assert_eq!(o.exit_code, 127);
            assert_eq!(
                String::from_utf8_lossy(&o.stderr),
                "/system/bin/sh: frobnicate: not found\n"
            );
            let o = sh.run_line("frobnicate || echo fallback");
            assert_eq!(String::from_utf8_lossy(&o.stdout), "fallback\n");
            assert_eq!(o.exit_code, 0);
        });
    }

    #[test]
    fn system_tools_print_like_android() {
        with_shell(|sh| {
            assert_eq!(stdout(sh, "wm size"), "Physical size: 1080x2400\n");
            assert_eq!(stdout(sh, "wm density"), "Physical density: 420\n");
            assert_eq!(stdout(sh, "getprop ro.build.version.sdk"), "34\n");
            assert_eq!(stdout(sh, "getprop ro.product.model"), "SimPhone 8\n");
            assert!(stdout(sh, "pm list packages")
                .lines()
                .any(|l| l == "package:com.android.settings"));
            let third = stdout(sh, "pm list packages -3");
            assert!(
                third.contains("package:com.simphone.notes")
                    && !third.contains("com.android.settings")
            );
            assert_eq!(
                stdout(sh, "cmd package resolve-activity --brief com.android.settings"),
                "priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\ncom.android.settings/.Settings\n"
            );
            assert_eq!(
                stdout(sh, "am start -n com.android.settings/.Settings"),
                "Starting: Intent { cmp=com.android.settings/.Settings }\n"
            );
            assert_eq!(
                stdout(sh, "dumpsys window | grep mCurrentFocus").trim(),
                format!("mCurrentFocus=Window{{{} u0 com.android.settings/com.android.settings.Settings}}", Shell::window_hash("com.android.settings/com.android.settings.Settings"))
            );
            let o = sh.run_line("am start -n com.android.settings/.Nope");
            assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
            assert!(stdout(
                sh,
                "monkey -p com.android.contacts -c android.intent.category.LAUNCHER 1"
            )
            .contains("Events injected: 1"));
            assert_eq!(sh.phone.state().foreground, "com.android.contacts");
            assert_eq!(
                stdout(
                    sh,
                    "am start -a android.intent.action.VIEW -d https://example.org"
                ),
                "Starting: Intent { act=android.intent.action.VIEW dat=https://example.org }\n"
            );
            assert_eq!(sh.phone.state().browser.url, "https://example.org");
            stdout(sh, "am force-stop com.android.chrome");
            assert_eq!(sh.phone.state().foreground, crate::phone::LAUNCHER_PACKAGE);
            assert_eq!(stdout(sh, "date"), "Mon Jun  2 09:30:00 UTC 2025\n");
            stdout(sh, "simctl clock 14:05");
            assert_eq!(stdout(sh, "date +%H:%M"), "14:05\n");
        });
    }

    #[test]
    fn uiautomator_dump_writes_the_file() {
        with_shell(|sh| {
            stdout(sh, "am start -n com.android.settings/.Settings");
            assert_eq!(
                stdout(sh, "uiautomator dump"),
                "UI hierchary dumped to: /sdcard/window_dump.xml\n"
            );
            let xml = stdout(sh, "cat /sdcard/window_dump.xml");
            assert!(xml.starts_with("<?xml version='1.0' encoding='UTF-8' standalone='yes' ?><hierarchy rotation=\"0\">"));
            assert!(xml.contains("resource-id=\"com.android.settings:id/switch_wifi\" class=\"android.widget.Switch\" package=\"com.android.settings\""));
            assert!(xml.contains("text=\"Wi-Fi\""));
        });
    }

    #[test]
    fn adb_keyboard_works_only_when_selected() {
        with_shell(|sh| {
            stdout(sh, "am start -n com.simphone.notes/.NotesActivity");
            let fab = sh
                .phone
                .layout()
                .app
                .find_id("fab")
                .expect("fab")
                .bounds
                .center();
            sh.phone.tap(fab.0, fab.1);
            let body = sh
                .phone
                .layout()
                .app
                .find_id("body_input")
                .expect("body")
                .bounds
                .center();
            sh.phone.tap(body.0, body.1);
            let b64 = base64::engine::general_purpose::STANDARD.encode("牛奶和鸡蛋");
            let line = format!("am broadcast -a ADB_INPUT_B64 --es msg {b64}");
            assert_eq!(stdout(sh, &line), "Broadcasting: Intent { act=ADB_INPUT_B64 flg=0x400000 (has extras) }\nBroadcast completed: result=0\n");
            assert_eq!(
                sh.phone.state().ui.note_body,
                "",
                "Latin IME is current: no receiver"
            );
            let o = sh.run_line(&format!("ime set {ADB_IME}"));
            assert!(String::from_utf8_lossy(&o.stderr).contains("cannot be selected"));
            assert_eq!(
                stdout(sh, &format!("ime enable {ADB_IME}")),
                format!("Input method {ADB_IME}: now enabled\n")
            );
            assert_eq!(
                stdout(sh, &format!("ime set {ADB_IME}")),
                format!("Input method {ADB_IME} selected for user #0\n")
            );
            assert!(stdout(sh, "ime list -s").contains(ADB_IME));
            stdout(sh, &line);
            assert_eq!(sh.phone.state().ui.note_body, "牛奶和鸡蛋");
            stdout(sh, "am broadcast -a ADB_CLEAR_TEXT");
            assert_eq!(sh.phone.state().ui.note_body, "");
            stdout(sh, "input text 'a%sb'");
            stdout(sh, "input text 牛x");
            assert_eq!(
                sh.phone.state().ui.note_body,
                "a bx",
                "input text drops non-ASCII like a real phone"
            );
        });
    }

    #[test]
    fn simctl_state_reset_and_faults() {
        with_shell(|sh| {
            let v: serde_json::Value =
                serde_json::from_str(&stdout(sh, "simctl state")).expect("json");
            assert_eq!(v["settings"]["wifi"], true);
            assert_eq!(v["foreground"], crate::phone::LAUNCHER_PACKAGE);
            stdout(sh, r#"simctl set '{"settings":{"wifi":false}}'"#);
            assert!(!sh.phone.state().settings.wifi);
            stdout(sh, "simctl reset");
            assert!(sh.phone.state().settings.wifi);
            stdout(sh, "simctl fault delay 20; simctl fault freeze");
            assert_eq!(sh.faults.delay_ms(), 20);
            assert!(sh.faults.frozen());
            stdout(sh, "simctl fault clear");
            assert!(!sh.faults.frozen());
        });
    }

    #[test]
    fn screencap_raw_and_png() {
        with_shell(|sh| {
            let raw = sh.run_line("screencap").stdout;
            assert_eq!(raw.len(), 16 + 1080 * 2400 * 4);
            assert_eq!(
                &raw[..16],
                &[0x38, 4, 0, 0, 0x60, 9, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]
            );
            let png = sh.run_line("screencap -p").stdout;
            assert_eq!(&png[..4], b"\x89PNG");
            sh.run_line("screencap -p /sdcard/s.png");
            assert_eq!(sh.phone.read_file("/sdcard/s.png"), Some(png.as_slice()));
        });
    }
}
