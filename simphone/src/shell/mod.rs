//! The phone's `/system/bin/sh`: parses a command line ([`words`]), runs its pipelines with
//! their redirections, and dispatches each command to its tool, one file each: [`input`],
//! [`am`], [`monkey`], [`pm`], [`cmd`], [`dumpsys`], [`wm`], [`getprop`], [`settings`],
//! [`ime`], [`uiautomator`], [`screencap`], [`content`], [`coreutils`] (`echo`, `cat`, `ls`, `grep`,
//! `date`, ...) and [`simctl`] for tests, each printing what the real Android tool prints.

pub mod am;
pub mod cmd;
pub mod content;
pub mod coreutils;
pub mod dumpsys;
pub mod getprop;
pub mod ime;
pub mod input;
pub mod monkey;
pub mod pm;
pub mod screencap;
pub mod settings;
pub mod simctl;
pub mod uiautomator;
pub mod wm;
pub mod words;

use bytes::Bytes;

use crate::adb::CommandOutput;
use crate::fault::Faults;
use crate::phone::Phone;
use words::{Connector, Redirect, Target};

pub use uiautomator::DEFAULT_DUMP_PATH;

const SH: &str = "/system/bin/sh";

/// What a command runs against.
#[derive(Debug)]
pub struct Shell<'a> {
    /// The phone.
    pub phone: &'a mut Phone,
    /// Fault switches (for `simctl fault`).
    pub faults: &'a Faults,
}

impl Shell<'_> {
    /// Runs a whole command line.
    pub fn run_line(&mut self, line: &str) -> CommandOutput {
        let pipelines = match words::parse(line) {
            Ok(p) => p,
            Err(e) => return CommandOutput::fail(1, format!("{SH}: {e}\n")),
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
            let mut stdin = Bytes::new();
            let mut last = CommandOutput::default();
            let mut stderr = Vec::new();
            for command in &pipeline.commands {
                let mut input = std::mem::take(&mut stdin);
                for r in &command.redirects {
                    if let (0, Target::File(path)) = (r.fd, &r.target) {
                        input = self
                            .phone
                            .read_file(path)
                            .map(Bytes::copy_from_slice)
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

    fn redirect(&mut self, result: &mut CommandOutput, redirects: &[Redirect]) {
        for r in redirects {
            match (&r.target, r.fd) {
                (Target::Fd(1), 2) => {
                    let e = std::mem::take(&mut result.stderr);
                    result.print(&e);
                }
                (Target::Fd(2), 1) => {
                    let o = std::mem::take(&mut result.stdout);
                    result.stderr.extend_from_slice(&o);
                }
                (Target::File(path), fd @ (1 | 2)) => {
                    let bytes = if fd == 1 {
                        Vec::from(std::mem::take(&mut result.stdout))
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
        let phone = &mut *self.phone;
        match name {
            "echo" => coreutils::echo(&args),
            "true" | "sleep" => CommandOutput::default(),
            "false" => CommandOutput::fail(1, Vec::new()),
            "exit" => CommandOutput::fail(args.first().and_then(|a| a.parse().ok()).unwrap_or(0), Vec::new()),
            "id" => CommandOutput::ok("uid=2000(shell) gid=2000(shell) groups=2000(shell),1004(input),1007(log),1011(adb),1015(sdcard_rw),1028(sdcard_r),3003(inet) context=u:r:shell:s0\n"),
            "whoami" => CommandOutput::ok("shell\n"),
            "cat" => coreutils::cat(phone, &args, stdin),
            "ls" => coreutils::ls(phone, &args),
            "rm" => coreutils::rm(phone, &args),
            "grep" => coreutils::grep(&args, stdin),
            "head" => coreutils::head_tail(&args, stdin, true),
            "tail" => coreutils::head_tail(&args, stdin, false),
            "wc" => CommandOutput::ok(format!("{}\n", stdin.iter().filter(|b| **b == b'\n').count())),
            "which" => coreutils::which(&args),
            "date" => coreutils::date(phone, &args),
            "sh" => match args.as_slice() {
                ["-c", line, ..] => self.run_line(line),
                _ => CommandOutput::fail(1, format!("{SH}: interactive sh is not supported here\n")),
            },
            "getprop" => getprop::run(phone, &args),
            "wm" => wm::run(phone, &args),
            "input" => input::run(phone, &args),
            "am" => am::run(phone, &args),
            "monkey" => monkey::run(phone, &args),
            "pm" => pm::run(phone, &args),
            "cmd" => cmd::run(phone, &args),
            "dumpsys" => dumpsys::run(phone, &args),
            "settings" => settings::run(phone, &args),
            "content" => content::run(phone, &args),
            "ime" => ime::run(phone, &args),
            "uiautomator" => uiautomator::run(phone, &args),
            "screencap" => screencap::run(phone, &args),
            "simctl" => simctl::run(phone, self.faults, &args),
            _ => CommandOutput::fail(127, format!("{SH}: {}: not found\n", argv[0])),
        }
    }
}

#[cfg(test)]
mod tests;
