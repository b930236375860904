//! ADB message framing: the 24-byte header and its payload, exactly as adbd puts them on the
//! wire (all fields little-endian `u32`).
//!
//! ```text
//! command | arg0 | arg1 | data_length | data_check | magic (= command ^ 0xffff_ffff)
//! ```
//!
//! `data_check` is not a CRC despite its historical name: it is the sum of the payload bytes.
//! Peers at protocol version [`VERSION_SKIP_CHECKSUM`] or later send 0 and do not check it.

use bytes::Bytes;
use thiserror::Error;

/// `CNXN`: connection handshake.
pub const A_CNXN: u32 = 0x4e58_4e43;
/// `OPEN`: the host opens a stream to a service.
pub const A_OPEN: u32 = 0x4e45_504f;
/// `OKAY`: stream accepted, or the previous `WRTE` was consumed.
pub const A_OKAY: u32 = 0x5941_4b4f;
/// `WRTE`: stream payload.
pub const A_WRTE: u32 = 0x4554_5257;
/// `CLSE`: stream closed.
pub const A_CLSE: u32 = 0x4553_4c43;
/// `AUTH`: authentication (never sent by the simulated phone).
pub const A_AUTH: u32 = 0x4854_5541;
/// `STLS`: TLS upgrade (never sent by the simulated phone).
pub const A_STLS: u32 = 0x534c_5453;

/// The original protocol version: payload checksums are mandatory.
pub const VERSION_MIN: u32 = 0x0100_0000;
/// From this version on, checksums are neither sent nor checked.
pub const VERSION_SKIP_CHECKSUM: u32 = 0x0100_0001;
/// Largest payload the phone accepts or sends (adbd's `MAX_PAYLOAD`).
pub const MAX_PAYLOAD: u32 = 1024 * 1024;
/// Header size in bytes.
pub const HEADER_LEN: usize = 24;

/// Why a header or packet was refused.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum FrameError {
    /// `magic` is not `command ^ 0xffffffff`.
    #[error("bad magic {magic:#010x} for command {command:#010x}")]
    BadMagic {
        /// Command word as read.
        command: u32,
        /// Magic word as read.
        magic: u32,
    },
    /// The command word is not one ADB knows.
    #[error("unknown command {0:#010x}")]
    UnknownCommand(u32),
    /// The payload is larger than the negotiated maximum.
    #[error("payload of {len} bytes exceeds the limit of {max}")]
    TooLarge {
        /// Announced length.
        len: u32,
        /// Limit in force.
        max: u32,
    },
    /// The payload checksum does not match (only checked for old protocol versions).
    #[error("payload checksum {got:#x} does not match header {want:#x}")]
    BadChecksum {
        /// Computed over the payload.
        got: u32,
        /// From the header.
        want: u32,
    },
}

/// A decoded 24-byte header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// Command word (`A_CNXN`, ...).
    pub command: u32,
    /// First argument (meaning depends on the command).
    pub arg0: u32,
    /// Second argument.
    pub arg1: u32,
    /// Payload length in bytes.
    pub data_length: u32,
    /// Sum of payload bytes, or 0.
    pub data_check: u32,
}

impl Header {
    /// Parses and validates a header; `max_payload` bounds `data_length`.
    pub fn parse(bytes: &[u8; HEADER_LEN], max_payload: u32) -> Result<Self, FrameError> {
        let word =
            |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
        let command = word(0);
        let magic = word(20);
        if magic != command ^ 0xffff_ffff {
            return Err(FrameError::BadMagic { command, magic });
        }
        if !matches!(
            command,
            A_CNXN | A_OPEN | A_OKAY | A_WRTE | A_CLSE | A_AUTH | A_STLS
        ) {
            return Err(FrameError::UnknownCommand(command));
        }
        let data_length = word(12);
        if data_length > max_payload {
            return Err(FrameError::TooLarge {
                len: data_length,
                max: max_payload,
            });
        }
        Ok(Self {
            command,
            arg0: word(4),
            arg1: word(8),
            data_length,
            data_check: word(16),
        })
    }
}

/// One ADB message: header fields plus payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// Command word.
    pub command: u32,
    /// First argument.
    pub arg0: u32,
    /// Second argument.
    pub arg1: u32,
    /// Payload: shared, so a large write is sent in slices of one buffer, never copied
    /// into a packet of its own.
    pub data: Bytes,
}

impl Packet {
    /// Builds a packet.
    pub fn new(command: u32, arg0: u32, arg1: u32, data: impl Into<Bytes>) -> Self {
        Self {
            command,
            arg0,
            arg1,
            data: data.into(),
        }
    }

    /// Serialises header and payload; the checksum is filled in when `with_checksum`.
    pub fn encode(&self, with_checksum: bool) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER_LEN + self.data.len());
        out.extend_from_slice(&self.header(with_checksum));
        out.extend_from_slice(&self.data);
        out
    }

    /// The 24-byte header; the checksum is filled in when `with_checksum`.
    pub fn header(&self, with_checksum: bool) -> [u8; HEADER_LEN] {
        let check = if with_checksum {
            checksum(&self.data)
        } else {
            0
        };
        // Payloads are bounded by MAX_PAYLOAD, so the length always fits.
        let len = u32::try_from(self.data.len()).unwrap_or(u32::MAX);
        let mut out = [0u8; HEADER_LEN];
        for (i, word) in [
            self.command,
            self.arg0,
            self.arg1,
            len,
            check,
            self.command ^ 0xffff_ffff,
        ]
        .iter()
        .enumerate()
        {
            out[i * 4..i * 4 + 4].copy_from_slice(&word.to_le_bytes());
        }
        out
    }

    /// Decodes one whole packet from `bytes` (header and payload), checking the payload sum
    /// when `verify_checksum`. Returns the packet and the number of bytes used, or `None`
    /// when more bytes are needed.
    pub fn decode(
        bytes: &[u8],
        max_payload: u32,
        verify_checksum: bool,
    ) -> Result<Option<(Self, usize)>, FrameError> {
        let Some(head) = bytes.get(..HEADER_LEN) else {
            return Ok(None);
        };
        let mut fixed = [0u8; HEADER_LEN];
        fixed.copy_from_slice(head);
        let header = Header::parse(&fixed, max_payload)?;
        let total = HEADER_LEN + header.data_length as usize;
        let Some(data) = bytes.get(HEADER_LEN..total) else {
            return Ok(None);
        };
        let packet = Self::from_parts(header, data.to_vec(), verify_checksum)?;
        Ok(Some((packet, total)))
    }

    /// Joins a parsed header with its payload.
    pub fn from_parts(
        header: Header,
        data: Vec<u8>,
        verify_checksum: bool,
    ) -> Result<Self, FrameError> {
        if verify_checksum {
            let got = checksum(&data);
            if got != header.data_check {
                return Err(FrameError::BadChecksum {
                    got,
                    want: header.data_check,
                });
            }
        }
        Ok(Self {
            command: header.command,
            arg0: header.arg0,
            arg1: header.arg1,
            data: Bytes::from(data),
        })
    }
}

/// The "checksum" of old ADB versions: the sum of all payload bytes.
pub fn checksum(data: &[u8]) -> u32 {
    data.iter()
        .fold(0u32, |acc, b| acc.wrapping_add(u32::from(*b)))
}

/// Four-letter name of a command word, for logs.
pub fn command_name(command: u32) -> &'static str {
    match command {
        A_CNXN => "CNXN",
        A_OPEN => "OPEN",
        A_OKAY => "OKAY",
        A_WRTE => "WRTE",
        A_CLSE => "CLSE",
        A_AUTH => "AUTH",
        A_STLS => "STLS",
        _ => "????",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn command_words_spell_their_names() {
        for (cmd, name) in [
            (A_CNXN, b"CNXN"),
            (A_OPEN, b"OPEN"),
            (A_OKAY, b"OKAY"),
            (A_WRTE, b"WRTE"),
            (A_CLSE, b"CLSE"),
        ] {
            assert_eq!(&cmd.to_le_bytes(), name);
        }
    }

    #[test]
    fn golden_cnxn_bytes() {
        let p = Packet::new(A_CNXN, VERSION_SKIP_CHECKSUM, MAX_PAYLOAD, b"ab".to_vec());
        let bytes = p.encode(true);
        let mut want = Vec::new();
        want.extend_from_slice(b"CNXN");
        want.extend_from_slice(&[0x01, 0x00, 0x00, 0x01]);
        want.extend_from_slice(&[0x00, 0x00, 0x10, 0x00]);
        want.extend_from_slice(&[2, 0, 0, 0]);
        want.extend_from_slice(&[0xc3, 0, 0, 0]); // 'a' + 'b' = 97 + 98
        want.extend_from_slice(&(A_CNXN ^ 0xffff_ffff).to_le_bytes());
        want.extend_from_slice(b"ab");
        assert_eq!(bytes, want);
        assert_eq!(Packet::decode(&bytes, MAX_PAYLOAD, true), Ok(Some((p, 26))));
    }

    #[test]
    fn partial_input_asks_for_more() {
        let bytes = Packet::new(A_WRTE, 1, 2, vec![7; 10]).encode(false);
        for cut in 0..bytes.len() {
            assert_eq!(
                Packet::decode(&bytes[..cut], MAX_PAYLOAD, false),
                Ok(None),
                "cut at {cut}"
            );
        }
    }

    #[test]
    fn refuses_bad_magic_unknown_command_and_oversize() {
        let mut bytes = Packet::new(A_OKAY, 1, 2, Vec::new()).encode(false);
        bytes[20] ^= 1;
        assert!(matches!(
            Packet::decode(&bytes, MAX_PAYLOAD, false),
            Err(FrameError::BadMagic { .. })
        ));

        let mut bytes = Packet::new(0x1234_5678, 1, 2, Vec::new()).encode(false);
        bytes[20..24].copy_from_slice(&(0x1234_5678u32 ^ 0xffff_ffff).to_le_bytes());
        assert_eq!(
            Packet::decode(&bytes, MAX_PAYLOAD, false),
            Err(FrameError::UnknownCommand(0x1234_5678))
        );

        let bytes = Packet::new(A_WRTE, 1, 2, vec![0; 100]).encode(false);
        assert_eq!(
            Packet::decode(&bytes, 50, false),
            Err(FrameError::TooLarge { len: 100, max: 50 })
        );
    }

    #[test]
    fn checksum_is_verified_only_when_asked() {
        let mut bytes = Packet::new(A_WRTE, 1, 2, b"hello".to_vec()).encode(true);
        bytes[16] ^= 0xff;
        assert!(matches!(
            Packet::decode(&bytes, MAX_PAYLOAD, true),
            Err(FrameError::BadChecksum { .. })
        ));
        assert!(Packet::decode(&bytes, MAX_PAYLOAD, false).is_ok());
    }

    proptest! {
        #[test]
        fn decode_never_panics_on_garbage(bytes in proptest::collection::vec(any::<u8>(), 0..200), check in any::<bool>()) {
            let _ = Packet::decode(&bytes, 64, check);
        }

        #[test]
        fn decode_never_panics_on_valid_header_with_garbage(cmd_i in 0usize..7, a0 in any::<u32>(), a1 in any::<u32>(),
                len in any::<u32>(), sum in any::<u32>(), tail in proptest::collection::vec(any::<u8>(), 0..100)) {
            let cmd = [A_CNXN, A_OPEN, A_OKAY, A_WRTE, A_CLSE, A_AUTH, A_STLS][cmd_i];
            let mut bytes = Vec::new();
            for w in [cmd, a0, a1, len, sum, cmd ^ 0xffff_ffff] { bytes.extend_from_slice(&w.to_le_bytes()); }
            bytes.extend_from_slice(&tail);
            let _ = Packet::decode(&bytes, MAX_PAYLOAD, true);
        }

        #[test]
        fn roundtrip(cmd_i in 0usize..5, a0 in any::<u32>(), a1 in any::<u32>(), data in proptest::collection::vec(any::<u8>(), 0..300)) {
            let cmd = [A_CNXN, A_OPEN, A_OKAY, A_WRTE, A_CLSE][cmd_i];
            let p = Packet::new(cmd, a0, a1, data);
            let bytes = p.encode(true);
            prop_assert_eq!(Packet::decode(&bytes, MAX_PAYLOAD, true), Ok(Some((p, bytes.len()))));
        }
    }
}
