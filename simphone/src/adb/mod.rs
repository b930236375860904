//! The ADB device side: framing ([`packet`]), accepting and running host connections
//! ([`server`]), each connection's packet dispatch (`conn`), its streams with adbd's flow
//! control (`stream`), the service names the host opens ([`service`]), what runs on a stream
//! (`session`: one command, or an interactive shell) and the shell protocol v2 packets
//! ([`shell_v2`]).

mod conn;
pub mod packet;
pub mod server;
pub mod service;
mod session;
pub mod shell_v2;
mod stream;

use std::future::Future;
use std::pin::Pin;

/// What a finished shell command produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CommandOutput {
    /// Bytes for standard output.
    pub stdout: Vec<u8>,
    /// Bytes for standard error.
    pub stderr: Vec<u8>,
    /// Exit status (only transmitted over shell protocol v2).
    pub exit_code: u8,
}

impl CommandOutput {
    /// A successful command that printed `text`.
    pub fn ok(text: impl Into<Vec<u8>>) -> Self {
        Self {
            stdout: text.into(),
            stderr: Vec::new(),
            exit_code: 0,
        }
    }

    /// A failed command with a message on standard error.
    pub fn fail(code: u8, message: impl Into<Vec<u8>>) -> Self {
        Self {
            stdout: Vec::new(),
            stderr: message.into(),
            exit_code: code,
        }
    }

    /// Appends another command's output (for `;` and `&&` sequences).
    pub fn append(&mut self, other: CommandOutput) {
        self.stdout.extend(other.stdout);
        self.stderr.extend(other.stderr);
        self.exit_code = other.exit_code;
    }
}

/// A boxed future, as [`Device`] methods return.
pub type BoxFuture<T> = Pin<Box<dyn Future<Output = T> + Send + 'static>>;

/// What the protocol layer needs from the phone behind it.
pub trait Device: Send + Sync + 'static {
    /// The `device::...` banner sent in the CNXN reply.
    fn banner(&self) -> String;
    /// Runs one shell command line (as `sh -c` would receive it).
    fn run_command(&self, command_line: String) -> BoxFuture<CommandOutput>;
    /// The prompt shown by an interactive `shell:` session.
    fn prompt(&self) -> String {
        "$ ".to_owned()
    }
}
