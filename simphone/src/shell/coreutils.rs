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
            Some(bytes) => result.print(bytes),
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

/// `date [+FORMAT]`: the phone's calendar day at the status-bar clock, in UTC (the
/// simulated phone has no time zone). FORMAT takes the strftime fields tools ask for:
/// `%Y %m %d %H %M %S %s %z %a %A %b %B %j %%`.
pub fn date(phone: &Phone, args: &[&str]) -> CommandOutput {
    let st = phone.state();
    let day = super::simctl::parse_date(&st.date)
        .or_else(|| super::simctl::parse_date(crate::phone::state::DEFAULT_DATE));
    let (h, m) = st.clock.split_once(':').map_or((9, 30), |(h, m)| {
        (h.parse().unwrap_or(9), m.parse().unwrap_or(30))
    });
    let Some(at) = day.and_then(|d| d.with_hms(h, m, 0).ok()) else {
        return CommandOutput::fail(1, "date: the phone's clock is unreadable\n");
    };
    let fmt = args
        .first()
        .and_then(|a| a.strip_prefix('+'))
        .unwrap_or("%a %b %e %H:%M:%S UTC %Y");
    CommandOutput::ok(format!("{}\n", strftime(at, fmt)))
}

fn strftime(at: time::PrimitiveDateTime, fmt: &str) -> String {
    let mut out = String::new();
    let mut chars = fmt.chars();
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        let weekday = at.weekday().to_string();
        let month = at.month().to_string();
        let field = match chars.next() {
            Some('Y') => at.year().to_string(),
            Some('m') => format!("{:02}", u8::from(at.month())),
            Some('d') => format!("{:02}", at.day()),
            Some('e') => format!("{:2}", at.day()),
            Some('H') => format!("{:02}", at.hour()),
            Some('M') => format!("{:02}", at.minute()),
            Some('S') => format!("{:02}", at.second()),
            Some('s') => at.assume_utc().unix_timestamp().to_string(),
            Some('z') => "+0000".to_owned(),
            Some('a') => weekday.chars().take(3).collect(),
            Some('A') => weekday,
            Some('b') => month.chars().take(3).collect(),
            Some('B') => month,
            Some('j') => format!("{:03}", at.ordinal()),
            Some('%') => "%".to_owned(),
            Some(other) => format!("%{other}"),
            None => "%".to_owned(),
        };
        out.push_str(&field);
    }
    out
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
            result.print(format!("/system/bin/{a}\n").as_bytes());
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
