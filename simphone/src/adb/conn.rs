//! One host connection's packet dispatch after the handshake: `CNXN` (version and payload
//! limit), `OPEN` (a service on a new stream, run in its own task), `OKAY`/`WRTE`/`CLSE`
//! forwarded to the stream they name.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use thiserror::Error;
use tokio::sync::mpsc;
use tokio::task::JoinSet;
use tracing::debug;

use super::packet::{
    command_name, FrameError, Header, Packet, A_AUTH, A_CLSE, A_CNXN, A_OKAY, A_OPEN, A_STLS,
    A_WRTE, MAX_PAYLOAD, VERSION_MIN, VERSION_SKIP_CHECKSUM,
};
use super::service;
use super::session::{run_service, Runner};
use super::stream::{lock_table, Stream, StreamEvent, StreamTable};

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

/// The state of one host connection.
pub(super) struct Conn {
    /// Runs the commands of every stream.
    runner: Runner,
    out: mpsc::Sender<Packet>,
    streams: StreamTable,
    with_checksum: Arc<AtomicBool>,
    /// Negotiated protocol version, 0 before CNXN.
    version: u32,
    /// Negotiated payload limit for what we send.
    max_payload: u32,
    next_local_id: u32,
}

impl Conn {
    /// A connection before `CNXN`: packets go to `out`, streams are registered in `streams`,
    /// and `with_checksum` tells the writer whether to checksum.
    pub(super) fn new(
        runner: Runner,
        out: mpsc::Sender<Packet>,
        streams: StreamTable,
        with_checksum: Arc<AtomicBool>,
    ) -> Self {
        Self {
            runner,
            out,
            streams,
            with_checksum,
            version: 0,
            max_payload: MAX_PAYLOAD,
            next_local_id: 1,
        }
    }

    /// A packet from a frame read, its payload checksum verified where the host sends one.
    pub(super) fn decode(&self, header: Header, data: Vec<u8>) -> Result<Packet, ConnectionError> {
        // Old hosts (before 0x01000001) checksum every payload; so may a host before CNXN.
        let verify = if self.version == 0 {
            header.data_check != 0
        } else {
            self.version < VERSION_SKIP_CHECKSUM
        };
        Ok(Packet::from_parts(header, data, verify)?)
    }

    async fn send(&self, packet: Packet) -> Result<(), ConnectionError> {
        self.out
            .send(packet)
            .await
            .map_err(|_| ConnectionError::Io(std::io::ErrorKind::BrokenPipe.into()))
    }

    /// Handles one packet from the host.
    pub(super) async fn dispatch(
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
                let banner = self.runner.device.banner();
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
                        let _ = tx.send(StreamEvent::Data(Vec::from(packet.data)));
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
        let runner = self.runner.clone();
        tasks.spawn(async move {
            let _ = run_service(service, stream, runner).await;
        });
        Ok(())
    }
}
