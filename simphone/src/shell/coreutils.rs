//! The few coreutils tools use on a phone: `echo`, `cat`, `ls`, `rm`, `grep`, `head`,
//! `tail`, `wc`, `which`, `id`, `date`.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// `cat [FILE|-]...`.
pub fn cat(phone: &Phone, args: &[&str], stdin: &[u8]) -> CommandOutput {
    if args.is_empty() || args == ["-"] {
        return CommandOutput::ok(stdin.to_vec());
    }
    let mut result = CommandOutput::default();
    for path in args {
        match phone.read_file(path) {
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

/// `ls [DIR]` of the simulated storage.
pub fn ls(phone: &Phone, args: &[&str]) -> CommandOutput {
    let dir = args
        .iter()
        .find(|a| !a.starts_with('-'))
        .copied()
        .unwrap_or("/sdcard");
    let prefix = format!("{}/", dir.trim_end_matches('/'));
    let mut listing = String::new();
    for name in phone.file_names() {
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
    CommandOutput::ok(listing)
}

/// `rm [-f] FILE...`.
pub fn rm(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let force = args.iter().any(|a| a.starts_with('-') && a.contains('f'));
    let mut result = CommandOutput::default();
    for path in args.iter().filter(|a| !a.starts_with('-')) {
        if !phone.remove_file(path) && !force {
            result
                .stderr
                .extend(format!("rm: {path}: No such file or directory\n").into_bytes());
            result.exit_code = 1;
        }
    }
    result
}

/// `date [+FORMAT]` on the fixed calendar day, at the status-bar clock.
pub fn date(phone: &Phone, args: &[&str]) -> CommandOutput {
    let clock = &phone.state().clock;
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
            CommandOutput::ok(format!("{s}\n"))
        }
        None => CommandOutput::ok(format!("Mon Jun  2 {h:02}:{m:02}:00 UTC 2025\n")),
    }
}

/// `echo [-n] WORDS`.
pub fn echo(args: &[&str]) -> CommandOutput {
    let (newline, args) = match args.first() {
        Some(&"-n") => (false, &args[1..]),
        _ => (true, args),
    };
    let mut text = args.join(" ");
    if newline {
        text.push('\n');
    }
    CommandOutput::ok(text)
}

/// `which NAME...`.
pub fn which(args: &[&str]) -> CommandOutput {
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

/// `grep [-iEv] PATTERN` on standard input (alternation only).
pub fn grep(args: &[&str], stdin: &[u8]) -> CommandOutput {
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
        return CommandOutput::fail(2, "usage: grep [-iEv] PATTERN\n");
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
        CommandOutput::ok(matched)
    }
}

/// `head` or `tail` `[-n N]` on standard input.
pub fn head_tail(args: &[&str], stdin: &[u8], head: bool) -> CommandOutput {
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
    CommandOutput::ok(pick.iter().map(|l| format!("{l}\n")).collect::<String>())
}
