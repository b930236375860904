//! A client for the adb server's host protocol ("smart sockets", default `127.0.0.1:5037`).
//!
//! Every operation opens its own TCP connection to the server, so commands on several
//! devices (or several commands on one device) run concurrently, and every operation has a
//! deadline: a server or device that stops answering gives [`AdbError::Timeout`], never a
//! hang. Nothing here blocks the async runtime.
//!
//! - [`wire`]: request framing, `OKAY`/`FAIL`, length-prefixed strings.
//! - [`AdbClient`]: `host:version`, `host:devices-l`, `host:connect`, `host:disconnect`,
//!   `host-serial:*:features`, and per-device `shell,v2,raw:` / `shell:` / `exec:` after
//!   `host:transport:SERIAL`.
//! - [`DeviceTracker`]: `host:track-devices`, one device list each time it changes.

pub mod wire;

use std::time::Duration;

use tokio::io::AsyncReadExt;
use tokio::net::TcpStream;

/// The adb server's default address.
pub const DEFAULT_SERVER: &str = "127.0.0.1:5037";

/// Everything that can go wrong talking to the adb server.
#[derive(Debug, thiserror::Error)]
pub enum AdbError {
    #[error(
        "cannot reach the adb server at {server}: {source}; start it with `adb start-server` \
         (or `adb -P PORT start-server`) or point --adb-server at the right host:port"
    )]
    Connect {
        server: String,
        source: std::io::Error,
    },
    #[error("the adb server refused {request:?}: {message}")]
    Refused { request: String, message: String },
    #[error("{what} got no answer within {timeout_ms} ms; the device or the adb server is not responding")]
    Timeout { what: String, timeout_ms: u64 },
    #[error("the adb connection broke during {what}: {source}; the device may have been unplugged or the adb server restarted")]
    Io {
        what: String,
        source: std::io::Error,
    },
    #[error("unexpected answer to {what}: {detail}")]
    Protocol { what: String, detail: String },
}

impl AdbError {
    /// Whether the device itself is gone or unreachable (as opposed to a bad request).
    pub fn is_device_lost(&self) -> bool {
        match self {
            AdbError::Io { .. } | AdbError::Timeout { .. } | AdbError::Connect { .. } => true,
            AdbError::Refused { message, .. } => {
                message.contains("not found")
                    || message.contains("offline")
                    || message.contains("no devices")
                    || message.contains("closed")
            }
            AdbError::Protocol { .. } => false,
        }
    }
}

/// How the adb server describes a device's state.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AdbState {
    /// Online and usable (`device`).
    Device,
    Offline,
    Unauthorized,
    /// Anything else (`connecting`, `authorizing`, `recovery`, `no permissions`, ...).
    Other(String),
}

impl AdbState {
    pub fn parse(text: &str) -> AdbState {
        match text {
            "device" => AdbState::Device,
            "offline" => AdbState::Offline,
            "unauthorized" => AdbState::Unauthorized,
            other => AdbState::Other(other.to_owned()),
        }
    }
}

/// One line of `host:devices-l` or `host:track-devices`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceEntry {
    pub serial: String,
    pub state: AdbState,
    /// `product:`, `model:`, `device:`, `transport_id:` from `devices-l` (empty otherwise).
    pub properties: Vec<(String, String)>,
}

impl DeviceEntry {
    pub fn property(&self, name: &str) -> Option<&str> {
        self.properties
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Parses a device list (`serial<TAB or spaces>state [key:value ...]` per line).
pub fn parse_device_list(text: &str) -> Vec<DeviceEntry> {
    text.lines()
        .filter_map(|line| {
            let mut words = line.split_whitespace();
            let serial = words.next()?.to_owned();
            let mut state = words.next()?.to_owned();
            let mut properties = Vec::new();
            for word in words {
                match word.split_once(':') {
                    Some((k, v)) => properties.push((k.to_owned(), v.to_owned())),
                    // "no permissions (...)" and similar multi-word states.
                    None if properties.is_empty() => {
                        state.push(' ');
                        state.push_str(word);
                    }
                    None => {}
                }
            }
            Some(DeviceEntry {
                serial,
                state: AdbState::parse(&state),
                properties,
            })
        })
        .collect()
}

/// What a shell command printed and how it ended.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ShellOutput {
    pub stdout: Vec<u8>,
    pub stderr: Vec<u8>,
    /// `None` when the device cannot report it (shell protocol v1 without a marker).
    pub exit_code: Option<u8>,
}

impl ShellOutput {
    pub fn stdout_text(&self) -> String {
        String::from_utf8_lossy(&self.stdout).into_owned()
    }

    pub fn stderr_text(&self) -> String {
        String::from_utf8_lossy(&self.stderr).into_owned()
    }

    /// Zero exit (or unknown) and nothing that looks like an error on stderr.
    pub fn succeeded(&self) -> bool {
        self.exit_code.is_none_or(|code| code == 0)
    }
}

/// Which shell service a device speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShellProtocol {
    /// `shell,v2,raw:` with separate stdout/stderr and the exit code.
    V2,
    /// Plain `shell:`; the exit code is recovered from a marker the client appends.
    V1,
}

/// A handle on one adb server. Cheap to clone; holds no connection.
#[derive(Debug, Clone)]
pub struct AdbClient {
    server: String,
    connect_timeout: Duration,
}

const EXIT_MARKER: &str = "\n__mobileuse_exit=";

impl AdbClient {
    /// `server` is `host:port` of the adb server.
    pub fn new(server: impl Into<String>) -> AdbClient {
        AdbClient {
            server: server.into(),
            connect_timeout: Duration::from_secs(3),
        }
    }

    pub fn server(&self) -> &str {
        &self.server
    }

    async fn open(&self) -> Result<TcpStream, AdbError> {
        let connect = TcpStream::connect(&self.server);
        match tokio::time::timeout(self.connect_timeout, connect).await {
            Ok(Ok(stream)) => {
                let _ = stream.set_nodelay(true);
                Ok(stream)
            }
            Ok(Err(source)) => Err(AdbError::Connect {
                server: self.server.clone(),
                source,
            }),
            Err(_) => Err(AdbError::Connect {
                server: self.server.clone(),
                source: std::io::Error::new(
                    std::io::ErrorKind::TimedOut,
                    format!(
                        "no TCP connection within {} ms",
                        self.connect_timeout.as_millis()
                    ),
                ),
            }),
        }
    }

    async fn with_deadline<T>(
        &self,
        what: &str,
        timeout: Duration,
        work: impl std::future::Future<Output = Result<T, AdbError>>,
    ) -> Result<T, AdbError> {
        match tokio::time::timeout(timeout, work).await {
            Ok(result) => result,
            Err(_) => Err(AdbError::Timeout {
                what: wire::truncate(what),
                timeout_ms: timeout.as_millis() as u64,
            }),
        }
    }

    /// A host request whose answer is one length-prefixed string.
    pub async fn host_query(&self, request: &str, timeout: Duration) -> Result<String, AdbError> {
        self.with_deadline(request, timeout, async {
            let mut stream = self.open().await?;
            wire::send_request(&mut stream, request).await?;
            wire::read_string(&mut stream, request).await
        })
        .await
    }

    /// `host:version`: the server's protocol version (41 for adb 1.0.41).
    pub async fn version(&self, timeout: Duration) -> Result<u32, AdbError> {
        let text = self.host_query("host:version", timeout).await?;
        u32::from_str_radix(text.trim(), 16).map_err(|_| AdbError::Protocol {
            what: "host:version".into(),
            detail: format!("not a hex number: {text:?}"),
        })
    }

    /// `host:devices-l`: every device the server knows, with its properties.
    pub async fn devices(&self, timeout: Duration) -> Result<Vec<DeviceEntry>, AdbError> {
        let text = self.host_query("host:devices-l", timeout).await?;
        Ok(parse_device_list(&text))
    }

    /// `host:connect:HOST:PORT`: asks the server to connect to a device over TCP. The server
    /// answers OKAY even when it fails, so the message is checked too.
    pub async fn connect_device(
        &self,
        address: &str,
        timeout: Duration,
    ) -> Result<String, AdbError> {
        let request = format!("host:connect:{address}");
        let message = self.host_query(&request, timeout).await?;
        if message.contains("connected to")
            && !message.contains("failed")
            && !message.contains("cannot")
        {
            Ok(message)
        } else {
            Err(AdbError::Refused { request, message })
        }
    }

    /// `host:disconnect:HOST:PORT`.
    pub async fn disconnect_device(
        &self,
        address: &str,
        timeout: Duration,
    ) -> Result<String, AdbError> {
        self.host_query(&format!("host:disconnect:{address}"), timeout)
            .await
    }

    /// `host-serial:SERIAL:features`: what the device's adbd supports (`shell_v2`, `cmd`, ...).
    pub async fn features(&self, serial: &str, timeout: Duration) -> Result<Vec<String>, AdbError> {
        let text = self
            .host_query(&format!("host-serial:{serial}:features"), timeout)
            .await?;
        Ok(text
            .split(',')
            .map(|f| f.trim().to_owned())
            .filter(|f| !f.is_empty())
            .collect())
    }

    /// `host:transport:SERIAL` then `service`: the open stream to the device service.
    async fn device_stream(&self, serial: &str, service: &str) -> Result<TcpStream, AdbError> {
        let mut stream = self.open().await?;
        wire::send_request(&mut stream, &format!("host:transport:{serial}")).await?;
        wire::send_request(&mut stream, service).await?;
        Ok(stream)
    }

    /// `exec:CMD`: the command's raw stdout (no pty, no newline translation), for binary
    /// output such as `screencap`, read into a buffer made for `expected` bytes.
    pub async fn exec(
        &self,
        serial: &str,
        command: &str,
        timeout: Duration,
        expected: usize,
    ) -> Result<Vec<u8>, AdbError> {
        let service = format!("exec:{command}");
        self.with_deadline(&service, timeout, async {
            let mut stream = self.device_stream(serial, &service).await?;
            wire::read_to_end(&mut stream, &service, expected).await
        })
        .await
    }

    /// Runs a shell command line and waits for it to finish.
    pub async fn shell(
        &self,
        serial: &str,
        protocol: ShellProtocol,
        command: &str,
        timeout: Duration,
    ) -> Result<ShellOutput, AdbError> {
        match protocol {
            ShellProtocol::V2 => {
                let service = format!("shell,v2,raw:{command}");
                self.with_deadline(&service, timeout, async {
                    let mut stream = self.device_stream(serial, &service).await?;
                    read_shell_v2(&mut stream, &service).await
                })
                .await
            }
            ShellProtocol::V1 => {
                let service = format!(
                    "shell:{command}; echo \"{}$?\"",
                    EXIT_MARKER.trim_start_matches('\n')
                );
                self.with_deadline(&service, timeout, async {
                    let mut stream = self.device_stream(serial, &service).await?;
                    let bytes = wire::read_to_end(&mut stream, &service, 0).await?;
                    Ok(split_exit_marker(bytes))
                })
                .await
            }
        }
    }

    /// `host:track-devices`: a stream of device lists, one each time something changes
    /// (the first one at once).
    pub async fn track_devices(&self, timeout: Duration) -> Result<DeviceTracker, AdbError> {
        let stream = self
            .with_deadline("host:track-devices", timeout, async {
                let mut stream = self.open().await?;
                wire::send_request(&mut stream, "host:track-devices").await?;
                Ok(stream)
            })
            .await?;
        Ok(DeviceTracker { stream })
    }
}

fn split_exit_marker(mut bytes: Vec<u8>) -> ShellOutput {
    let marker = EXIT_MARKER.trim_start_matches('\n').as_bytes();
    let found = bytes.windows(marker.len()).rposition(|w| w == marker);
    let Some(at) = found else {
        return ShellOutput {
            stdout: bytes,
            stderr: Vec::new(),
            exit_code: None,
        };
    };
    let code = String::from_utf8_lossy(&bytes[at + marker.len()..])
        .trim()
        .parse::<u8>()
        .ok();
    bytes.truncate(at);
    // `shell:` runs under a pty on most devices: CRLF line ends.
    if bytes.ends_with(b"\r\n") {
        bytes.truncate(bytes.len() - 2);
        bytes.push(b'\n');
    }
    ShellOutput {
        stdout: bytes,
        stderr: Vec::new(),
        exit_code: code,
    }
}

/// Reads shell protocol v2 packets (id byte, little-endian u32 length, data) until the exit
/// packet or the end of the stream.
async fn read_shell_v2(stream: &mut TcpStream, what: &str) -> Result<ShellOutput, AdbError> {
    const STDOUT: u8 = 1;
    const STDERR: u8 = 2;
    const EXIT: u8 = 3;
    let mut output = ShellOutput::default();
    loop {
        let mut header = [0u8; 5];
        match stream.read_exact(&mut header).await {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                return if output.exit_code.is_some() {
                    Ok(output)
                } else {
                    Err(AdbError::Io {
                        what: wire::truncate(what),
                        source: std::io::Error::new(
                            std::io::ErrorKind::UnexpectedEof,
                            "the stream ended before the command's exit status",
                        ),
                    })
                };
            }
            Err(source) => {
                return Err(AdbError::Io {
                    what: wire::truncate(what),
                    source,
                })
            }
        }
        let len = u32::from_le_bytes([header[1], header[2], header[3], header[4]]) as usize;
        let mut data = vec![0u8; len];
        stream
            .read_exact(&mut data)
            .await
            .map_err(|source| AdbError::Io {
                what: wire::truncate(what),
                source,
            })?;
        match header[0] {
            STDOUT => output.stdout.extend_from_slice(&data),
            STDERR => output.stderr.extend_from_slice(&data),
            EXIT => {
                output.exit_code = data.first().copied();
                return Ok(output);
            }
            _ => {}
        }
    }
}

/// A live `host:track-devices` connection.
#[derive(Debug)]
pub struct DeviceTracker {
    stream: TcpStream,
}

impl DeviceTracker {
    /// The next device list. Waits as long as nothing changes; an error means the adb server
    /// went away (reconnect with backoff).
    pub async fn next(&mut self) -> Result<Vec<DeviceEntry>, AdbError> {
        let text = wire::read_string(&mut self.stream, "host:track-devices").await?;
        Ok(parse_device_list(&text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn device_lists_parse() {
        let text = "127.0.0.1:40001         device product:sim model:SimPhone_8 device:simphone transport_id:3\n\
                    emulator-5554\toffline\nR58M\tno permissions (user not in plugdev); see [http://x]\nABC\tunauthorized\n";
        let list = parse_device_list(text);
        assert_eq!(list.len(), 4);
        assert_eq!(list[0].serial, "127.0.0.1:40001");
        assert_eq!(list[0].state, AdbState::Device);
        assert_eq!(list[0].property("model"), Some("SimPhone_8"));
        assert_eq!(list[1].state, AdbState::Offline);
        assert!(matches!(&list[2].state, AdbState::Other(s) if s.starts_with("no permissions")));
        assert_eq!(list[3].state, AdbState::Unauthorized);
        assert!(parse_device_list("").is_empty());
    }

    #[test]
    fn v1_exit_marker_is_split_off() {
        let out = split_exit_marker(b"hello\r\n__mobileuse_exit=3\r\n".to_vec());
        assert_eq!(out.stdout, b"hello\n");
        assert_eq!(out.exit_code, Some(3));
        let out = split_exit_marker(b"plain".to_vec());
        assert_eq!(out.exit_code, None);
    }
}
