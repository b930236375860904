//! The device end of ADB over TCP: accepts host connections and runs each one: a writer
//! task fed by a channel, a frame reader task, and this loop, which hands each packet to
//! the connection's dispatch ([`super::conn`]) and stops on shutdown or a dropped-connection
//! fault. Streams ([`super::stream`]) run the services ([`super::session`]) in tasks of their
//! own. Malformed input closes the connection with a logged reason; it never panics.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, watch, Notify};
use tokio::task::{JoinHandle, JoinSet};
use tracing::{debug, info, warn};

use super::conn::Conn;
pub use super::conn::ConnectionError;
use super::packet::{Header, Packet, HEADER_LEN, MAX_PAYLOAD};
use super::session::Runner;
use super::stream::{lock_table, StreamTable};
use super::Device;
use crate::fault::Faults;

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

/// Serves one host connection.
pub async fn handle_connection(
    socket: TcpStream,
    device: Arc<dyn Device>,
    faults: Arc<Faults>,
    mut shutdown: watch::Receiver<bool>,
) -> Result<(), ConnectionError> {
    socket.set_nodelay(true)?;
    let (read_half, write_half) = socket.into_split();
    let with_checksum = Arc::new(AtomicBool::new(false));
    let (out, writer) = spawn_writer(write_half, Arc::clone(&with_checksum));
    let (mut frames, frame_reader) = spawn_frame_reader(read_half);
    let drop_now = Arc::new(Notify::new());
    let streams: StreamTable = Arc::new(Mutex::new(HashMap::new()));
    let mut tasks = JoinSet::new();
    let mut conn = Conn::new(
        Runner {
            device,
            faults,
            drop_now: Arc::clone(&drop_now),
        },
        out,
        Arc::clone(&streams),
        with_checksum,
    );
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
        let packet = frame.and_then(|(header, data)| conn.decode(header, data));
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

/// Payloads up to this size are copied next to their header and sent in one write.
const SMALL_PAYLOAD: usize = 4096;

/// The writer task: sends the packets queued on the returned channel, with checksums
/// while `with_checksum` says the host wants them.
fn spawn_writer(
    mut write_half: OwnedWriteHalf,
    with_checksum: Arc<AtomicBool>,
) -> (mpsc::Sender<Packet>, JoinHandle<()>) {
    let (out_tx, mut out_rx) = mpsc::channel::<Packet>(64);
    let writer = tokio::spawn(async move {
        while let Some(packet) = out_rx.recv().await {
            let with_checksum = with_checksum.load(Ordering::SeqCst);
            // A large payload goes out from its shared buffer after the header (the socket
            // has no Nagle delay); a small one in one write with its header.
            let written = if packet.data.len() > SMALL_PAYLOAD {
                match write_half.write_all(&packet.header(with_checksum)).await {
                    Ok(()) => write_half.write_all(&packet.data).await,
                    Err(e) => Err(e),
                }
            } else {
                write_half.write_all(&packet.encode(with_checksum)).await
            };
            if let Err(e) = written {
                debug!(error = %e, "write to host failed");
                break;
            }
        }
        let _ = write_half.shutdown().await;
    });
    (out_tx, writer)
}

/// What the frame reader hands over: a whole frame, or why reading stopped.
type FrameResult = Result<(Header, Vec<u8>), ConnectionError>;

/// The frame reader task. Reading is not cancel-safe, so it runs in its own task and hands
/// over whole frames; the channel closes at a clean end of stream.
fn spawn_frame_reader(read_half: OwnedReadHalf) -> (mpsc::Receiver<FrameResult>, JoinHandle<()>) {
    let mut reader = BufReader::with_capacity(256 * 1024, read_half);
    let (frames_tx, frames) = mpsc::channel::<FrameResult>(16);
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
    (frames, frame_reader)
}

/// Reads one frame (header and payload); `Ok(None)` on a clean EOF between frames.
async fn read_frame(
    reader: &mut BufReader<OwnedReadHalf>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adb::packet::{
        A_CLSE, A_CNXN, A_OKAY, A_OPEN, A_WRTE, VERSION_MIN, VERSION_SKIP_CHECKSUM,
    };
    use crate::adb::{shell_v2, CommandOutput};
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
                        stdout: command_line.into_bytes().into(),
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

    /// The next frame from the phone, unchecked.
    async fn recv_frame(sock: &mut TcpStream) -> (Header, Vec<u8>) {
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
        (h, data)
    }

    async fn recv(sock: &mut TcpStream) -> Packet {
        let (h, data) = recv_frame(sock).await;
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
        send(
            &mut sock,
            Packet::new(A_OPEN, 5, 0, b"reverse:list-forward\0".to_vec()),
        )
        .await;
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
        let (h, data) = recv_frame(&mut sock).await;
        assert_eq!(h.arg0, VERSION_MIN);
        assert!(Packet::from_parts(h, data, true).is_ok());
    }
}
