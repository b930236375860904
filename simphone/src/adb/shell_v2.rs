//! Shell protocol v2 packets: `[id: u8][length: u32 LE][data]`.

/// Host to phone: standard input bytes.
pub const ID_STDIN: u8 = 0;
/// Phone to host: standard output bytes.
pub const ID_STDOUT: u8 = 1;
/// Phone to host: standard error bytes.
pub const ID_STDERR: u8 = 2;
/// Phone to host: exit status (one byte).
pub const ID_EXIT: u8 = 3;
/// Host to phone: standard input is closed.
pub const ID_CLOSE_STDIN: u8 = 4;
/// Host to phone: terminal window size changed.
pub const ID_WINDOW_SIZE_CHANGE: u8 = 5;

/// Encodes one packet.
pub fn encode(id: u8, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(5 + data.len());
    out.push(id);
    out.extend_from_slice(&u32::try_from(data.len()).unwrap_or(u32::MAX).to_le_bytes());
    out.extend_from_slice(data);
    out
}

/// Reassembles v2 packets from a byte stream split arbitrarily across `WRTE`s.
#[derive(Debug, Default)]
pub struct Decoder {
    buf: Vec<u8>,
}

impl Decoder {
    /// Feeds bytes; returns every packet now complete.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<(u8, Vec<u8>)> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        while let Some(head) = self.buf.get(..5) {
            let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
            let id = head[0];
            let Some(data) = self.buf.get(5..5usize.saturating_add(len)) else {
                break;
            };
            out.push((id, data.to_vec()));
            self.buf.drain(..5 + len);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoder_reassembles_split_packets() {
        let mut bytes = encode(ID_STDIN, b"echo hi\n");
        bytes.extend(encode(ID_CLOSE_STDIN, b""));
        let mut d = Decoder::default();
        let mut got = Vec::new();
        for b in &bytes {
            got.extend(d.feed(std::slice::from_ref(b)));
        }
        assert_eq!(
            got,
            vec![
                (ID_STDIN, b"echo hi\n".to_vec()),
                (ID_CLOSE_STDIN, Vec::new())
            ]
        );
    }

    #[test]
    fn exit_packet_layout() {
        assert_eq!(encode(ID_EXIT, &[127]), vec![3, 1, 0, 0, 0, 127]);
    }
}
