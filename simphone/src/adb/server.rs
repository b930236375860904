//! The device end of ADB over TCP: accepts host connections, answers `CNXN`, and multiplexes
//! streams (`OPEN`/`OKAY`/`WRTE`/`CLSE`) with adbd's flow control: at most one `WRTE` in
//! flight per stream until the host's `OKAY`.
//!
//! Each connection has one reader loop (this task), one writer task fed by a channel, and
//! one task per open stream. Malformed input closes the connection with a logged reason;
//! it never panics.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use thiserror::Error;
use tokio::io::{AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch, Notify};
use tokio::task::JoinSet;
use tracing::{debug, info, warn};

use super::packet::{
    command_name, FrameError, Header, Packet, A_AUTH, A_CLSE, A_CNXN, A_OKAY, A_OPEN, A_STLS,
    A_WRTE, HEADER_LEN, MAX_PAYLOAD, VERSION_MIN, VERSION_SKIP_CHECKSUM,
};
use super::service::{self, Service, ShellFraming};
use super::{shell_v2, CommandOutput, Device};
use crate::fault::{CommandFate, Faults};

/// Largest shell-v2 packet body we emit; keeps each packet well inside any host buffer.
const SHELL_V2_CHUNK: usize = 64 * 1024 - 5;

/// Why a host connection ended.
#[derive(Debug, Error)]
pub enum ConnectionError {
    /// Socket error.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
    /// The host sent something that is not ADB.
    #[error("malformed packet: {0}")]
    Frame(#[from] FrameError),
    /// The host asked for something we do not speak.
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
}

/// Accepts host connections until `shutdown` turns true.
pub async fn serve(
    listener: TcpListener,
    device: Arc<dyn Device>,
    faults: Arc<Faults>,
    mut shutdown: watch::Receiver<bool>,
) {
    let mut connections = JoinSet::new();
    let for_connections = shutdown.clone();
    loop {
        tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((socket, peer)) => {
                    debug!(%peer, "host connected");
                    let device = Arc::clone(&device);
                    let faults = Arc::clone(&faults);
                    let shutdown = for_connections.clone();
                    connections.spawn(async move {
                        match handle_connection(socket, device, faults, shutdown).await {
                            Ok(()) => debug!(%peer, "host connection closed"),
                            Err(e) => info!(%peer, error = %e, "host connection ended"),
                        }
                    });
                }
                Err(e) => {
                    warn!(error = %e, "accept failed; retrying");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
            _ = stopped(&mut shutdown) => break,
        }
    }
    connections.shutdown().await;
}

/// Completes once the shutdown flag is true (or its sender is gone).
async fn stopped(rx: &mut watch::Receiver<bool>) {
    loop {
        if *rx.borrow_and_update() {
            return;
        }
        if rx.changed().await.is_err() {
            return;
        }
    }
}

/// What the reader loop forwards to a stream's task.
#[derive(Debug)]
enum StreamEvent {
    /// The host consumed our last `WRTE`.
    Okay,
    /// The host wrote bytes to the stream.
    Data(Vec<u8>),
}

type StreamTable = Arc<Mutex<HashMap<u32, mpsc::UnboundedSender<StreamEvent>>>>;

fn lock_table(
    table: &StreamTable,
) -> std::sync::MutexGuard<'_, HashMap<u32, mpsc::UnboundedSender<StreamEvent>>> {
    table.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Serves one host connection.
pub async fn handle_connection(
    socket: TcpStream,
    device: Arc<dyn Device>,
    faults: Arc<Faults>,
    mut shutdown: watch::Receiver<bool>,
) -> Result<(), ConnectionError> {
    socket.set_nodelay(true)?;
    let (read_half, mut write_half) = socket.into_split();
    let mut reader = BufReader::with_capacity(256 * 1024, read_half);
    let (out_tx, mut out_rx) = mpsc::channel::<Packet>(64);
    let with_checksum = Arc::new(AtomicBool::new(false));

    let writer_checksum = Arc::clone(&with_checksum);
    let writer = tokio::spawn(async move {
        while let Some(packet) = out_rx.recv().await {
            let bytes = packet.encode(writer_checksum.load(Ordering::SeqCst));
            if let Err(e) = write_half.write_all(&bytes).await {
                debug!(error = %e, "write to host failed");
                break;
            }
        }
        let _ = write_half.shutdown().await;
    });

    let drop_now = Arc::new(Notify::new());
    let streams: StreamTable = Arc::new(Mutex::new(HashMap::new()));
    let mut tasks = JoinSet::new();
    let mut conn = Conn {
        device,
        faults,
        out: out_tx,
        streams: Arc::clone(&streams),
        drop_now: Arc::clone(&drop_now),
        with_checksum,
        version: 0,
        max_payload: MAX_PAYLOAD,
        next_local_id: 1,
    };

    // Reading is not cancel-safe, so it runs in its own task and hands over whole frames.
    let (frames_tx, mut frames) = mpsc::channel::<Result<(Header, Vec<u8>), ConnectionError>>(16);
    let frame_reader = tokio::spawn(async move {
        loop {
            let frame = read_frame(&mut reader).await;
            let end = !matches!(frame, Ok(Some(_)));
            let item = match frame {
                Ok(Some(frame)) => Ok(frame),
                Ok(None) => break,
                Err(e) => Err(e),
            };
            if frames_tx.send(item).await.is_err() || end {
                break;
            }
        }
    });

    let result = loop {
        let frame = tokio::select! {
            frame = frames.recv() => frame,
            _ = drop_now.notified() => {
                info!("fault injection: dropping the host connection");
                break Ok(());
            }
            _ = stopped(&mut shutdown) => break Ok(()),
            Some(_) = tasks.join_next(), if !tasks.is_empty() => continue,
        };
        let Some(frame) = frame else { break Ok(()) };
        let packet = frame.and_then(|(header, data)| {
            // Old hosts (before 0x01000001) checksum every payload; so may a host before CNXN.
            let verify = if conn.version == 0 {
                header.data_check != 0
            } else {
                conn.version < VERSION_SKIP_CHECKSUM
            };
            Ok(Packet::from_parts(header, data, verify)?)
        });
        match packet {
            Ok(packet) => {
                if let Err(e) = conn.dispatch(packet, &mut tasks).await {
                    break Err(e);
                }
            }
            Err(e) => break Err(e),
        }
    };
    frame_reader.abort();
    tasks.shutdown().await;
    lock_table(&streams).clear();
    drop(conn);
    writer.abort();
    result
}

/// Reads one frame (header and payload); `Ok(None)` on a clean EOF between frames.
async fn read_frame(
    reader: &mut BufReader<tokio::net::tcp::OwnedReadHalf>,
) -> Result<Option<(Header, Vec<u8>)>, ConnectionError> {
    let mut head = [0u8; HEADER_LEN];
    match reader.read_exact(&mut head).await {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e.into()),
    }
    let header = Header::parse(&head, MAX_PAYLOAD)?;
    let mut data = vec![0u8; header.data_length as usize];
    reader.read_exact(&mut data).await?;
    Ok(Some((header, data)))
}

struct Conn {
    device: Arc<dyn Device>,
    faults: Arc<Faults>,
    out: mpsc::Sender<Packet>,
    streams: StreamTable,
    drop_now: Arc<Notify>,
    with_checksum: Arc<AtomicBool>,
    /// Negotiated protocol version, 0 before CNXN.
    version: u32,
    /// Negotiated payload limit for what we send.
    max_payload: u32,
    next_local_id: u32,
}

impl Conn {
    async fn send(&self, packet: Packet) -> Result<(), ConnectionError> {
        self.out
            .send(packet)
            .await
            .map_err(|_| ConnectionError::Io(std::io::ErrorKind::BrokenPipe.into()))
    }

    async fn dispatch(
        &mut self,
        packet: Packet,
        tasks: &mut JoinSet<()>,
    ) -> Result<(), ConnectionError> {
        debug!(
            cmd = command_name(packet.command),
            arg0 = packet.arg0,
            arg1 = packet.arg1,
            len = packet.data.len(),
            "from host"
        );
        match packet.command {
            A_CNXN => {
                let host_version = packet.arg0;
                if host_version < VERSION_MIN {
                    return Err(ConnectionError::Unsupported(
                        "protocol version older than 0x01000000",
                    ));
                }
                self.version = host_version.min(VERSION_SKIP_CHECKSUM);
                self.max_payload = packet.arg1.clamp(4096, MAX_PAYLOAD);
                self.with_checksum
                    .store(self.version < VERSION_SKIP_CHECKSUM, Ordering::SeqCst);
                // A second CNXN resets the connection: forget every stream.
                lock_table(&self.streams).clear();
                tasks.abort_all();
                let banner = self.device.banner();
                self.send(Packet::new(
                    A_CNXN,
                    self.version,
                    self.max_payload,
                    banner.into_bytes(),
                ))
                .await
            }
            _ if self.version == 0 => {
                debug!("ignoring packet before CNXN");
                Ok(())
            }
            A_OPEN => self.open(packet, tasks).await,
            A_OKAY => {
                // OKAY(remote_id, local_id): the host consumed our WRTE on stream local_id.
                if let Some(tx) = lock_table(&self.streams).get(&packet.arg1) {
                    let _ = tx.send(StreamEvent::Okay);
                }
                Ok(())
            }
            A_WRTE => {
                let (remote, local) = (packet.arg0, packet.arg1);
                let tx = lock_table(&self.streams).get(&local).cloned();
                match tx {
                    Some(tx) => {
                        let _ = tx.send(StreamEvent::Data(packet.data));
                        self.send(Packet::new(A_OKAY, local, remote, Vec::new()))
                            .await
                    }
                    None => self.send(Packet::new(A_CLSE, 0, remote, Vec::new())).await,
                }
            }
            A_CLSE => {
                // Dropping the sender ends the stream task's wait.
                lock_table(&self.streams).remove(&packet.arg1);
                Ok(())
            }
            A_AUTH => Err(ConnectionError::Unsupported(
                "AUTH (this phone never asks for it)",
            )),
            A_STLS => Err(ConnectionError::Unsupported("STLS")),
            _ => Ok(()),
        }
    }

    async fn open(
        &mut self,
        packet: Packet,
        tasks: &mut JoinSet<()>,
    ) -> Result<(), ConnectionError> {
        let remote_id = packet.arg0;
        if remote_id == 0 {
            return Err(ConnectionError::Unsupported("OPEN with remote id 0"));
        }
        let Some(service) = service::parse(&packet.data) else {
            debug!(service = %String::from_utf8_lossy(&packet.data), "refusing unknown service");
            return self
                .send(Packet::new(A_CLSE, 0, remote_id, Vec::new()))
                .await;
        };
        let local_id = self.next_local_id;
        self.next_local_id = self.next_local_id.checked_add(1).unwrap_or(1);
        let (tx, rx) = mpsc::unbounded_channel();
        lock_table(&self.streams).insert(local_id, tx);
        self.send(Packet::new(A_OKAY, local_id, remote_id, Vec::new()))
            .await?;
        let stream = Stream {
            local_id,
            remote_id,
            out: self.out.clone(),
            events: rx,
            pending: Vec::new(),
            max_payload: self.max_payload as usize,
            streams: Arc::clone(&self.streams),
        };
        let device = Arc::clone(&self.device);
        let faults = Arc::clone(&self.faults);
        let drop_now = Arc::clone(&self.drop_now);
        tasks.spawn(async move {
            let _ = run_service(service, stream, device, faults, drop_now).await;
        });
        Ok(())
    }
}

/// The host closed the stream (or the connection went away).
#[derive(Debug)]
struct StreamClosed;

/// One open stream, owned by its task.
struct Stream {
    local_id: u32,
    remote_id: u32,
    out: mpsc::Sender<Packet>,
    events: mpsc::UnboundedReceiver<StreamEvent>,
    /// Host bytes that arrived while we waited for an OKAY.
    pending: Vec<Vec<u8>>,
    max_payload: usize,
    streams: StreamTable,
}

impl Stream {
    /// Sends `bytes` as WRTEs, waiting for the host's OKAY after each one.
    async fn write(&mut self, bytes: &[u8]) -> Result<(), StreamClosed> {
        for chunk in bytes.chunks(self.max_payload) {
            self.out
                .send(Packet::new(
                    A_WRTE,
                    self.local_id,
                    self.remote_id,
                    chunk.to_vec(),
                ))
                .await
                .map_err(|_| StreamClosed)?;
            loop {
                match self.events.recv().await {
                    Some(StreamEvent::Okay) => break,
                    Some(StreamEvent::Data(d)) => self.pending.push(d),
                    None => return Err(StreamClosed),
                }
            }
        }
        Ok(())
    }

    /// Next bytes from the host.
    async fn read(&mut self) -> Result<Vec<u8>, StreamClosed> {
        if !self.pending.is_empty() {
            return Ok(self.pending.remove(0));
        }
        loop {
            match self.events.recv().await {
                Some(StreamEvent::Data(d)) => return Ok(d),
                Some(StreamEvent::Okay) => {}
                None => return Err(StreamClosed),
            }
        }
    }

    /// Closes from our side.
    async fn close(self) {
        let open = lock_table(&self.streams).remove(&self.local_id).is_some();
        if open {
            let _ = self
                .out
                .send(Packet::new(
                    A_CLSE,
                    self.local_id,
                    self.remote_id,
                    Vec::new(),
                ))
                .await;
        }
    }
}

async fn run_service(
    service: Service,
    mut stream: Stream,
    device: Arc<dyn Device>,
    faults: Arc<Faults>,
    drop_now: Arc<Notify>,
) -> Result<(), StreamClosed> {
    match service {
        Service::Command {
            command_line,
            framing,
        } => {
            let Some(output) = run_one(&device, &faults, &drop_now, command_line).await else {
                return Ok(());
            };
            write_output(&mut stream, framing, &output).await?;
            if framing == ShellFraming::V2 {
                stream
                    .write(&shell_v2::encode(shell_v2::ID_EXIT, &[output.exit_code]))
                    .await?;
            }
            stream.close().await;
            Ok(())
        }
        Service::Interactive { framing, pty } => {
            let result = interactive(&mut stream, framing, pty, &device, &faults, &drop_now).await;
            stream.close().await;
            result
        }
    }
}

/// Applies the faults, then runs the command. `None` means the connection is being dropped.
async fn run_one(
    device: &Arc<dyn Device>,
    faults: &Faults,
    drop_now: &Notify,
    command_line: String,
) -> Option<CommandOutput> {
    if faults.on_command() == CommandFate::DropConnection {
        drop_now.notify_one();
        return None;
    }
    let delay_ms = faults.delay_ms();
    if delay_ms > 0 {
        tokio::time::sleep(Duration::from_millis(delay_ms)).await;
    }
    Some(device.run_command(command_line).await)
}

async fn write_output(
    stream: &mut Stream,
    framing: ShellFraming,
    output: &CommandOutput,
) -> Result<(), StreamClosed> {
    match framing {
        ShellFraming::Raw => {
            stream.write(&output.stdout).await?;
            stream.write(&output.stderr).await
        }
        ShellFraming::V2 => {
            for (id, bytes) in [
                (shell_v2::ID_STDOUT, &output.stdout),
                (shell_v2::ID_STDERR, &output.stderr),
            ] {
                for chunk in bytes.chunks(SHELL_V2_CHUNK) {
                    stream.write(&shell_v2::encode(id, chunk)).await?;
                }
            }
            Ok(())
        }
    }
}

/// A minimal line-at-a-time interactive shell (no job control, no line editing). With a
/// terminal (`pty`) it prompts and echoes like `sh -i`; over a pipe it just runs each line,
/// and under shell v2 reports the last status when the host closes stdin.
async fn interactive(
    stream: &mut Stream,
    framing: ShellFraming,
    pty: bool,
    device: &Arc<dyn Device>,
    faults: &Faults,
    drop_now: &Notify,
) -> Result<(), StreamClosed> {
    let prompt = if pty { device.prompt() } else { String::new() };
    let newline: &[u8] = if pty { b"\r\n" } else { b"" };
    let emit = |bytes: &[u8]| match framing {
        ShellFraming::Raw => bytes.to_vec(),
        ShellFraming::V2 => shell_v2::encode(shell_v2::ID_STDOUT, bytes),
    };
    if !prompt.is_empty() {
        stream.write(&emit(prompt.as_bytes())).await?;
    }
    let mut decoder = shell_v2::Decoder::default();
    let mut line = Vec::new();
    let mut status = 0u8;
    loop {
        let bytes = stream.read().await?;
        let mut closing = false;
        let input = match framing {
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
            match byte {
                b'\r' | b'\n' => {
                    if !newline.is_empty() {
                        stream.write(&emit(newline)).await?;
                    }
                    let text = String::from_utf8_lossy(&line).trim().to_owned();
                    line.clear();
                    if text == "exit" {
                        return finish(stream, framing, status).await;
                    }
                    if !text.is_empty() {
                        let Some(output) = run_one(device, faults, drop_now, text).await else {
                            return Ok(());
                        };
                        status = output.exit_code;
                        let mut merged = output.stdout;
                        merged.extend(output.stderr);
                        if pty {
                            merged = String::from_utf8_lossy(&merged)
                                .replace('\n', "\r\n")
                                .into_bytes();
                        }
                        stream.write(&emit(&merged)).await?;
                    }
                    if !prompt.is_empty() {
                        stream.write(&emit(prompt.as_bytes())).await?;
                    }
                }
                0x04 if pty => return finish(stream, framing, status).await,
                0x7f | 0x08 if pty => {
                    line.pop();
                }
                other => {
                    line.push(other);
                    if pty {
                        stream.write(&emit(&[other])).await?;
                    }
                }
            }
        }
        if closing {
            let text = String::from_utf8_lossy(&line).trim().to_owned();
            if !text.is_empty() && text != "exit" {
                if let Some(output) = run_one(device, faults, drop_now, text).await {
                    status = output.exit_code;
                    let mut merged = output.stdout;
                    merged.extend(output.stderr);
                    stream.write(&emit(&merged)).await?;
                }
            }
            return finish(stream, framing, status).await;
        }
    }
}

/// Ends an interactive session: the exit status under shell v2, nothing otherwise.
async fn finish(
    stream: &mut Stream,
    framing: ShellFraming,
    status: u8,
) -> Result<(), StreamClosed> {
    if framing == ShellFraming::V2 {
        stream
            .write(&shell_v2::encode(shell_v2::ID_EXIT, &[status]))
            .await?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adb::packet::VERSION_SKIP_CHECKSUM;
    use tokio::time::timeout;

    struct Echo;
    impl Device for Echo {
        fn banner(&self) -> String {
            "device::ro.product.model=Test;features=shell_v2".to_owned()
        }
        fn run_command(&self, command_line: String) -> super::super::BoxFuture<CommandOutput> {
            Box::pin(async move {
                if command_line == "big" {
                    CommandOutput::ok(vec![b'x'; 10_000])
                } else {
                    CommandOutput {
                        stdout: command_line.into_bytes(),
                        stderr: b"E".to_vec(),
                        exit_code: 3,
                    }
                }
            })
        }
    }

    const T: Duration = Duration::from_secs(5);

    async fn start() -> (TcpStream, watch::Sender<bool>, Arc<Faults>) {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (stop_tx, stop_rx) = watch::channel(false);
        let faults = Arc::new(Faults::new());
        tokio::spawn(serve(
            listener,
            Arc::new(Echo),
            Arc::clone(&faults),
            stop_rx,
        ));
        let sock = timeout(T, TcpStream::connect(addr)).await.unwrap().unwrap();
        (sock, stop_tx, faults)
    }

    async fn send(sock: &mut TcpStream, p: Packet) {
        timeout(T, sock.write_all(&p.encode(true)))
            .await
            .unwrap()
            .unwrap();
    }

    async fn recv(sock: &mut TcpStream) -> Packet {
        let mut head = [0u8; HEADER_LEN];
        timeout(T, sock.read_exact(&mut head))
            .await
            .unwrap()
            .unwrap();
        let h = Header::parse(&head, MAX_PAYLOAD).unwrap();
        let mut data = vec![0; h.data_length as usize];
        timeout(T, sock.read_exact(&mut data))
            .await
            .unwrap()
            .unwrap();
        Packet::from_parts(h, data, false).unwrap()
    }

    async fn connect(sock: &mut TcpStream, maxdata: u32) -> Packet {
        send(
            sock,
            Packet::new(A_CNXN, VERSION_SKIP_CHECKSUM, maxdata, b"host::\0".to_vec()),
        )
        .await;
        recv(sock).await
    }

    #[tokio::test]
    async fn handshake_and_v2_command_with_flow_control() {
        let (mut sock, _stop, _) = start().await;
        let cnxn = connect(&mut sock, 4096).await;
        assert_eq!(
            (cnxn.command, cnxn.arg0, cnxn.arg1),
            (A_CNXN, VERSION_SKIP_CHECKSUM, 4096)
        );
        assert!(cnxn.data.starts_with(b"device::"));

        send(
            &mut sock,
            Packet::new(A_OPEN, 7, 0, b"shell,v2,raw:hello\0".to_vec()),
        )
        .await;
        let okay = recv(&mut sock).await;
        assert_eq!((okay.command, okay.arg1), (A_OKAY, 7));
        let local = okay.arg0;
        let mut body = Vec::new();
        loop {
            let p = recv(&mut sock).await;
            if p.command == A_CLSE {
                assert_eq!((p.arg0, p.arg1), (local, 7));
                break;
            }
            assert_eq!(p.command, A_WRTE);
            body.extend(p.data);
            send(&mut sock, Packet::new(A_OKAY, 7, local, Vec::new())).await;
        }
        let mut want = shell_v2::encode(1, b"hello");
        want.extend(shell_v2::encode(2, b"E"));
        want.extend(shell_v2::encode(3, &[3]));
        assert_eq!(body, want);
    }

    #[tokio::test]
    async fn one_write_in_flight_until_okay() {
        let (mut sock, _stop, _) = start().await;
        connect(&mut sock, 4096).await;
        send(&mut sock, Packet::new(A_OPEN, 9, 0, b"exec:big\0".to_vec())).await;
        let local = recv(&mut sock).await.arg0;
        let first = recv(&mut sock).await;
        assert_eq!((first.command, first.data.len()), (A_WRTE, 4096));
        // No OKAY yet: nothing more may arrive.
        let mut byte = [0u8; 1];
        assert!(
            timeout(Duration::from_millis(200), sock.read(&mut byte))
                .await
                .is_err(),
            "second WRTE before OKAY"
        );
        let mut total = first.data.len();
        send(&mut sock, Packet::new(A_OKAY, 9, local, Vec::new())).await;
        loop {
            let p = recv(&mut sock).await;
            if p.command == A_CLSE {
                break;
            }
            total += p.data.len();
            send(&mut sock, Packet::new(A_OKAY, 9, local, Vec::new())).await;
        }
        assert_eq!(total, 10_000);
    }

    #[tokio::test]
    async fn unknown_service_is_refused_and_garbage_closes() {
        let (mut sock, _stop, _) = start().await;
        connect(&mut sock, 4096).await;
        send(&mut sock, Packet::new(A_OPEN, 5, 0, b"sync:\0".to_vec())).await;
        let p = recv(&mut sock).await;
        assert_eq!((p.command, p.arg0, p.arg1), (A_CLSE, 0, 5));
        timeout(T, sock.write_all(&[0xAB; 24]))
            .await
            .unwrap()
            .unwrap();
        let mut buf = [0u8; 16];
        let n = timeout(T, sock.read(&mut buf)).await.unwrap().unwrap_or(0);
        assert_eq!(n, 0, "connection should close on a bad header");
    }

    #[tokio::test]
    async fn drop_fault_closes_the_connection() {
        let (mut sock, _stop, faults) = start().await;
        connect(&mut sock, 4096).await;
        faults.drop_after_commands(0);
        send(&mut sock, Packet::new(A_OPEN, 5, 0, b"shell:x\0".to_vec())).await;
        let okay = recv(&mut sock).await;
        assert_eq!(okay.command, A_OKAY);
        let mut buf = [0u8; 16];
        let n = timeout(T, sock.read(&mut buf)).await.unwrap().unwrap_or(0);
        assert_eq!(n, 0, "connection should be dropped");
    }

    #[tokio::test]
    async fn old_version_gets_checksums() {
        let (mut sock, _stop, _) = start().await;
        let hello = b"host::\0".to_vec();
        send(&mut sock, Packet::new(A_CNXN, VERSION_MIN, 4096, hello)).await;
        let mut head = [0u8; HEADER_LEN];
        timeout(T, sock.read_exact(&mut head))
            .await
            .unwrap()
            .unwrap();
        let h = Header::parse(&head, MAX_PAYLOAD).unwrap();
        let mut data = vec![0; h.data_length as usize];
        timeout(T, sock.read_exact(&mut data))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(h.arg0, VERSION_MIN);
        assert!(Packet::from_parts(h, data, true).is_ok());
    }
}
