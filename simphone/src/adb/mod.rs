//! The ADB device side: framing ([`packet`]), accepting and running host connections
//! ([`server`]), each connection's packet dispatch (`conn`), its streams with adbd's flow
//! control (`stream`), the service names the host opens ([`service`]), what runs on a stream
//! (`session`: one command, or an interactive shell), the shell protocol v2 packets
//! ([`shell_v2`]) and the file transfers of `sync:` ([`sync`]).

mod conn;
pub mod packet;
pub mod server;
pub mod service;
mod session;
pub mod shell_v2;
mod stream;
pub mod sync;

use std::future::Future;
use std::pin::Pin;

use bytes::Bytes;

/// What a finished shell command produced.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CommandOutput {
    /// Bytes for standard output (shared: a screenshot is handed out without a copy).
    pub stdout: Bytes,
    /// Bytes for standard error.
    pub stderr: Vec<u8>,
    /// Exit status (only transmitted over shell protocol v2).
    pub exit_code: u8,
}

impl CommandOutput {
    /// A successful command that printed `text`.
    pub fn ok(text: impl Into<Bytes>) -> Self {
        Self {
            stdout: text.into(),
            stderr: Vec::new(),
            exit_code: 0,
        }
    }

    /// A failed command with a message on standard error.
    pub fn fail(code: u8, message: impl Into<Vec<u8>>) -> Self {
        Self {
            stdout: Bytes::new(),
            stderr: message.into(),
            exit_code: code,
        }
    }

    /// Appends another command's output (for `;` and `&&` sequences).
    pub fn append(&mut self, other: CommandOutput) {
        self.print(&other.stdout);
        self.stderr.extend(other.stderr);
        self.exit_code = other.exit_code;
    }

    /// Appends `more` to standard output.
    pub fn print(&mut self, more: &[u8]) {
        if more.is_empty() {
            return;
        }
        let mut out = Vec::from(std::mem::take(&mut self.stdout));
        out.extend_from_slice(more);
        self.stdout = out.into();
    }
}

/// A boxed future, as [`Device`] methods return.
pub type BoxFuture<T> = Pin<Box<dyn Future<Output = T> + Send + 'static>>;

/// A file or folder as `sync:` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileStat {
    /// `st_mode`: the type bits (`0o040000` folder, `0o100000` file) and permissions.
    pub mode: u32,
    /// Size in bytes.
    pub size: u32,
    /// Last change, seconds since the epoch.
    pub mtime: u32,
}

/// What the `sync:` service asks of the device's storage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SyncRequest {
    /// What is at a path.
    Stat(String),
    /// What a folder holds.
    List(String),
    /// A file's bytes.
    Read(String),
    /// Write a file.
    Write(String, Vec<u8>),
}

/// The device's answer to a [`SyncRequest`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SyncReply {
    /// `None`: nothing there.
    Stat(Option<FileStat>),
    /// Names and what they are.
    List(Vec<(String, FileStat)>),
    /// `None`: no such file.
    Read(Option<Vec<u8>>),
    /// Written, or why not.
    Written(Result<(), String>),
}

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
    /// Answers the `sync:` service (push, pull, ls). A device without storage says so.
    fn sync(&self, request: SyncRequest) -> BoxFuture<SyncReply> {
        Box::pin(async move {
            match request {
                SyncRequest::Stat(_) => SyncReply::Stat(None),
                SyncRequest::List(_) => SyncReply::List(Vec::new()),
                SyncRequest::Read(_) => SyncReply::Read(None),
                SyncRequest::Write(..) => SyncReply::Written(Err("no storage".to_owned())),
            }
        })
    }
}
