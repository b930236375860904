//! What runs on an open `shell:`, `exec:` or `sync:` stream: one command (its output framed
//! raw or as shell-v2 packets, then its exit status), an interactive session that reads lines
//! and runs each, or file transfers ([`super::sync`]). Faults apply to every command (delay, dropped connection).

use std::sync::Arc;
use std::time::Duration;

use bytes::Bytes;
use tokio::sync::Notify;

use super::service::{Service, ShellFraming};
use super::stream::{Stream, StreamClosed};
use super::{shell_v2, CommandOutput, Device};
use crate::fault::{CommandFate, Faults};

/// Largest shell-v2 packet body we emit; keeps each packet well inside any host buffer.
const SHELL_V2_CHUNK: usize = 64 * 1024 - 5;

/// Runs command lines on the device, with the faults in force.
#[derive(Clone)]
pub(super) struct Runner {
    pub(super) device: Arc<dyn Device>,
    pub(super) faults: Arc<Faults>,
    /// Notified to drop the whole host connection.
    pub(super) drop_now: Arc<Notify>,
}

impl Runner {
    /// Applies the faults, then runs the command. `None` means the connection is being
    /// dropped.
    async fn run(&self, command_line: String) -> Option<CommandOutput> {
        if self.faults.on_command() == CommandFate::DropConnection {
            self.drop_now.notify_one();
            return None;
        }
        let delay_ms = self.faults.delay_ms();
        if delay_ms > 0 {
            tokio::time::sleep(Duration::from_millis(delay_ms)).await;
        }
        Some(self.device.run_command(command_line).await)
    }
}

/// Serves `service` on `stream` until it ends, then closes the stream.
pub(super) async fn run_service(
    service: Service,
    mut stream: Stream,
    runner: Runner,
) -> Result<(), StreamClosed> {
    match service {
        Service::Command {
            command_line,
            framing,
        } => {
            let Some(output) = runner.run(command_line).await else {
                return Ok(());
            };
            let exit_code = output.exit_code;
            write_output(&mut stream, framing, output).await?;
            if framing == ShellFraming::V2 {
                stream
                    .write(&shell_v2::encode(shell_v2::ID_EXIT, &[exit_code]))
                    .await?;
            }
            stream.close().await;
            Ok(())
        }
        Service::Sync => {
            let result = super::sync::serve(&mut stream, runner.device.as_ref()).await;
            stream.close().await;
            result
        }
        Service::Interactive { framing, pty } => {
            let prompt = if pty {
                runner.device.prompt()
            } else {
                String::new()
            };
            let mut session = Interactive {
                stream: &mut stream,
                framing,
                pty,
                prompt,
                runner: &runner,
                line: Vec::new(),
                status: 0,
            };
            let result = session.serve().await;
            stream.close().await;
            result
        }
    }
}

async fn write_output(
    stream: &mut Stream,
    framing: ShellFraming,
    output: CommandOutput,
) -> Result<(), StreamClosed> {
    match framing {
        ShellFraming::Raw => {
            stream.write_shared(output.stdout).await?;
            stream.write_shared(Bytes::from(output.stderr)).await
        }
        ShellFraming::V2 => {
            for (id, bytes) in [
                (shell_v2::ID_STDOUT, &output.stdout[..]),
                (shell_v2::ID_STDERR, &output.stderr[..]),
            ] {
                for chunk in bytes.chunks(SHELL_V2_CHUNK) {
                    stream.write(&shell_v2::encode(id, chunk)).await?;
                }
            }
            Ok(())
        }
    }
}

/// How an interactive session goes on after a key.
enum Flow {
    /// Read on.
    Continue,
    /// The user left (`exit`, Ctrl-D): report the status and end.
    Finish,
    /// The connection is being dropped: end at once.
    Dropped,
}

/// A minimal line-at-a-time interactive shell (no job control, no line editing). With a
/// terminal (`pty`) it prompts and echoes like `sh -i`; over a pipe it just runs each line,
/// and under shell v2 reports the last status when the host closes stdin.
struct Interactive<'a> {
    stream: &'a mut Stream,
    framing: ShellFraming,
    pty: bool,
    /// Empty without a terminal.
    prompt: String,
    runner: &'a Runner,
    /// The line typed so far.
    line: Vec<u8>,
    /// Exit status of the last command.
    status: u8,
}

impl Interactive<'_> {
    async fn serve(&mut self) -> Result<(), StreamClosed> {
        self.show_prompt().await?;
        let mut decoder = shell_v2::Decoder::default();
        loop {
            let bytes = self.stream.read().await?;
            let mut closing = false;
            let input = match self.framing {
                ShellFraming::Raw => bytes,
                ShellFraming::V2 => {
                    let mut input = Vec::new();
                    for (id, data) in decoder.feed(&bytes) {
                        match id {
                            shell_v2::ID_STDIN => input.extend(data),
                            shell_v2::ID_CLOSE_STDIN => closing = true,
                            _ => {}
                        }
                    }
                    input
                }
            };
            for byte in input {
                match self.key(byte).await? {
                    Flow::Continue => {}
                    Flow::Finish => return self.finish().await,
                    Flow::Dropped => return Ok(()),
                }
            }
            if closing {
                let text = self.take_line();
                if !text.is_empty() && text != "exit" {
                    // The last line, with stdin closed: its output as it is.
                    let _ = self.run_line(text, false).await?;
                }
                return self.finish().await;
            }
        }
    }

    /// One byte typed.
    async fn key(&mut self, byte: u8) -> Result<Flow, StreamClosed> {
        match byte {
            b'\r' | b'\n' => {
                if self.pty {
                    self.write(b"\r\n").await?;
                }
                let text = self.take_line();
                if text == "exit" {
                    return Ok(Flow::Finish);
                }
                if !text.is_empty() && !self.run_line(text, self.pty).await? {
                    return Ok(Flow::Dropped);
                }
                self.show_prompt().await?;
            }
            0x04 if self.pty => return Ok(Flow::Finish),
            0x7f | 0x08 if self.pty => {
                self.line.pop();
            }
            other => {
                self.line.push(other);
                if self.pty {
                    self.write(&[other]).await?;
                }
            }
        }
        Ok(Flow::Continue)
    }

    /// The line typed, trimmed; the next one starts empty.
    fn take_line(&mut self) -> String {
        let text = String::from_utf8_lossy(&self.line).trim().to_owned();
        self.line.clear();
        text
    }

    /// Runs a line and writes its output (stdout then stderr; with `crlf`, each `\n` as
    /// `\r\n` for the terminal). False when the connection is being dropped.
    async fn run_line(&mut self, text: String, crlf: bool) -> Result<bool, StreamClosed> {
        let Some(output) = self.runner.run(text).await else {
            return Ok(false);
        };
        self.status = output.exit_code;
        let mut merged = Vec::from(output.stdout);
        merged.extend(output.stderr);
        if crlf {
            merged = String::from_utf8_lossy(&merged)
                .replace('\n', "\r\n")
                .into_bytes();
        }
        self.write(&merged).await?;
        Ok(true)
    }

    async fn show_prompt(&mut self) -> Result<(), StreamClosed> {
        if self.prompt.is_empty() {
            return Ok(());
        }
        let prompt = self.prompt.clone();
        self.write(prompt.as_bytes()).await
    }

    /// Writes to the terminal: as it is, or as a shell-v2 stdout packet.
    async fn write(&mut self, bytes: &[u8]) -> Result<(), StreamClosed> {
        match self.framing {
            ShellFraming::Raw => self.stream.write(bytes).await,
            ShellFraming::V2 => {
                let packet = shell_v2::encode(shell_v2::ID_STDOUT, bytes);
                self.stream.write(&packet).await
            }
        }
    }

    /// Ends the session: the exit status under shell v2, nothing otherwise.
    async fn finish(&mut self) -> Result<(), StreamClosed> {
        if self.framing == ShellFraming::V2 {
            let packet = shell_v2::encode(shell_v2::ID_EXIT, &[self.status]);
            self.stream.write(&packet).await?;
        }
        Ok(())
    }
}
