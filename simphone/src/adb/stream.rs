//! One open stream: the host's bytes and `OKAY`s arrive through a channel from the reader
//! loop, and writes wait for the host's `OKAY` after each `WRTE` (one in flight, as adbd).

use std::collections::HashMap;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use bytes::Bytes;
use tokio::sync::mpsc;

use super::packet::{Packet, A_CLSE, A_WRTE};

/// What the reader loop forwards to a stream's task.
#[derive(Debug)]
pub(super) enum StreamEvent {
    /// The host consumed our last `WRTE`.
    Okay,
    /// The host wrote bytes to the stream.
    Data(Vec<u8>),
}

/// The open streams of a connection by local id: where the reader loop forwards each one's
/// events.
pub(super) type StreamTable = Arc<Mutex<HashMap<u32, mpsc::UnboundedSender<StreamEvent>>>>;

pub(super) fn lock_table(
    table: &StreamTable,
) -> MutexGuard<'_, HashMap<u32, mpsc::UnboundedSender<StreamEvent>>> {
    table.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The host closed the stream (or the connection went away).
#[derive(Debug)]
pub(super) struct StreamClosed;

/// One open stream, owned by its task.
pub(super) struct Stream {
    pub(super) local_id: u32,
    pub(super) remote_id: u32,
    pub(super) out: mpsc::Sender<Packet>,
    pub(super) events: mpsc::UnboundedReceiver<StreamEvent>,
    /// Host bytes that arrived while we waited for an OKAY.
    pub(super) pending: Vec<Vec<u8>>,
    pub(super) max_payload: usize,
    pub(super) streams: StreamTable,
}

impl Stream {
    /// Sends `bytes` as WRTEs, waiting for the host's OKAY after each one.
    pub(super) async fn write(&mut self, bytes: &[u8]) -> Result<(), StreamClosed> {
        self.write_shared(Bytes::copy_from_slice(bytes)).await
    }

    /// Like [`Stream::write`], each WRTE a slice of `bytes` (a 10 MB screenshot is never
    /// copied on its way to the socket).
    pub(super) async fn write_shared(&mut self, bytes: Bytes) -> Result<(), StreamClosed> {
        let mut at = 0;
        while at < bytes.len() {
            let chunk = bytes.slice(at..bytes.len().min(at + self.max_payload));
            at += chunk.len();
            self.out
                .send(Packet::new(A_WRTE, self.local_id, self.remote_id, chunk))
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
    pub(super) async fn read(&mut self) -> Result<Vec<u8>, StreamClosed> {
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
    pub(super) async fn close(self) {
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
