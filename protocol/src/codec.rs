//! The envelope and the codec: the only place that names MessagePack.
//!
//! Every payload on the bus is one [`Envelope`] encoded as a MessagePack map with named
//! fields (`rmp_serde::to_vec_named`), so any language with a MessagePack library reads it by
//! field name. Decoding is strict: the bytes must be exactly one envelope, of a major schema
//! version we speak, whose `kind` is the expected message type, and no larger than that
//! kind's limit in [`crate::limits`] (checked before a byte is read). Unknown fields are
//! ignored, so a newer *minor* version that adds fields is still read.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::ids::InstanceId;
use crate::messages::Message;
use crate::role::Role;

/// The schema version this build writes. Major changes break readers; minor ones add fields.
pub const SCHEMA_MAJOR: u16 = 1;
pub const SCHEMA_MINOR: u16 = 0;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SchemaVersion {
    pub major: u16,
    pub minor: u16,
}

impl SchemaVersion {
    pub const CURRENT: SchemaVersion = SchemaVersion {
        major: SCHEMA_MAJOR,
        minor: SCHEMA_MINOR,
    };
}

/// Who sent a message, as the sender claims it. On an open bus anyone may claim anything;
/// on the secure profile the router's access-control list only lets a role's own identity
/// write the keys that role owns, which makes the claimed role trustworthy there.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Sender {
    pub role: Role,
    pub instance: InstanceId,
}

impl std::fmt::Display for Sender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.role, self.instance)
    }
}

/// A message whose claimed sender is not the role that alone writes where it was read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "a {kind:?} message claims to come from {sender}, but only the {expected} writes it; dropped"
)]
pub struct WrongSender {
    pub kind: String,
    pub expected: Role,
    pub sender: Sender,
}

/// W3C trace context, carried so one task's spans join up across processes.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TraceContext {
    /// `traceparent` header value, e.g. `00-<trace-id>-<span-id>-01`.
    pub traceparent: Option<String>,
}

/// The wrapper around every message on the bus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope<T> {
    pub schema: SchemaVersion,
    pub kind: String,
    pub sender: Sender,
    /// Milliseconds since the Unix epoch, by the sender's clock.
    pub sent_at_ms: u64,
    pub trace: TraceContext,
    pub body: T,
}

impl<T: Message> Envelope<T> {
    /// Wraps `body` with the current version and time.
    pub fn new(sender: Sender, body: T) -> Self {
        Self {
            schema: SchemaVersion::CURRENT,
            kind: T::KIND.to_owned(),
            sender,
            sent_at_ms: now_ms(),
            trace: TraceContext::default(),
            body,
        }
    }
}

impl<T> Envelope<T> {
    /// The envelope, when its claimed sender plays `role`; a [`WrongSender`] otherwise. The one
    /// check of "only this role writes this": [`crate::Bus`] applies it to every subscription
    /// and query reply on a key that [`crate::Keys::writer`] gives one writer.
    pub fn expect_sender(self, role: Role) -> Result<Self, WrongSender> {
        if self.sender.role == role {
            Ok(self)
        } else {
            Err(WrongSender {
                kind: self.kind,
                expected: role,
                sender: self.sender,
            })
        }
    }
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_millis() as u64)
        .unwrap_or(0)
}

/// Why bytes could not be read as a message.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("not a MobileUse envelope: {0}")]
    Malformed(String),
    #[error(
        "message uses schema version {major}.{minor}, this build speaks {SCHEMA_MAJOR}.x; \
         upgrade this process (or the sender) so both use the same major version"
    )]
    UnsupportedVersion { major: u16, minor: u16 },
    #[error("expected a {expected:?} message, got {found:?}")]
    WrongKind {
        expected: &'static str,
        found: String,
    },
    #[error("{trailing} unexpected bytes after the envelope")]
    TrailingBytes { trailing: usize },
    /// Over the kind's byte limit; nothing of it was read.
    #[error(transparent)]
    TooLarge(#[from] crate::limits::LimitError),
}

#[derive(Debug, thiserror::Error)]
#[error("cannot encode message: {0}")]
pub struct EncodeError(String);

/// Encodes an envelope as a MessagePack map with named fields.
pub fn encode<T: Message>(envelope: &Envelope<T>) -> Result<Vec<u8>, EncodeError> {
    rmp_serde::to_vec_named(envelope).map_err(|e| EncodeError(e.to_string()))
}

/// The fields of the envelope without the body, read first to check version and kind.
#[derive(Debug, Deserialize)]
pub struct EnvelopeHeader {
    pub schema: SchemaVersion,
    pub kind: String,
    pub sender: Sender,
    pub sent_at_ms: u64,
    pub trace: TraceContext,
}

fn read_exact<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, DecodeError> {
    let mut de = rmp_serde::Deserializer::new(std::io::Cursor::new(bytes));
    let value = T::deserialize(&mut de).map_err(|e| DecodeError::Malformed(e.to_string()))?;
    let consumed = de.position() as usize;
    if consumed != bytes.len() {
        return Err(DecodeError::TrailingBytes {
            trailing: bytes.len() - consumed,
        });
    }
    Ok(value)
}

/// Reads and checks the header of an envelope of any kind.
pub fn decode_header(bytes: &[u8]) -> Result<EnvelopeHeader, DecodeError> {
    let header: EnvelopeHeader = read_exact(bytes)?;
    if header.schema.major != SCHEMA_MAJOR {
        return Err(DecodeError::UnsupportedVersion {
            major: header.schema.major,
            minor: header.schema.minor,
        });
    }
    Ok(header)
}

/// Decodes an envelope of message type `T`. Never panics, whatever the bytes; bytes over
/// `T`'s limit ([`crate::limits`]) are refused without being read.
pub fn decode<T: Message>(bytes: &[u8]) -> Result<Envelope<T>, DecodeError> {
    crate::limits::check_size(T::KIND, bytes.len())?;
    let header = decode_header(bytes)?;
    if header.kind != T::KIND {
        return Err(DecodeError::WrongKind {
            expected: T::KIND,
            found: header.kind,
        });
    }
    read_exact(bytes)
}

/// An envelope whose body is kept as a generic value, for monitors and tools that print
/// messages of every kind. Binary fields become `{"bytes": N}`.
#[derive(Debug, Clone, Serialize)]
pub struct DynamicEnvelope {
    pub schema: SchemaVersion,
    pub kind: String,
    pub sender: Sender,
    pub sent_at_ms: u64,
    pub trace: TraceContext,
    pub body: serde_json::Value,
}

/// Decodes any envelope, keeping the body as JSON-like data. Its kind is not known before
/// decoding, so bytes over the largest published message ([`crate::limits::MAX_PUBLISHED_BYTES`])
/// are refused unread.
pub fn decode_dynamic(bytes: &[u8]) -> Result<DynamicEnvelope, DecodeError> {
    crate::limits::check_published_size(bytes.len())?;
    let header = decode_header(bytes)?;
    #[derive(Deserialize)]
    struct BodyOnly {
        body: rmpv::Value,
    }
    let BodyOnly { body } = read_exact(bytes)?;
    Ok(DynamicEnvelope {
        schema: header.schema,
        kind: header.kind,
        sender: header.sender,
        sent_at_ms: header.sent_at_ms,
        trace: header.trace,
        body: to_json(body),
    })
}

fn to_json(value: rmpv::Value) -> serde_json::Value {
    use rmpv::Value as V;
    use serde_json::Value as J;
    match value {
        V::Nil => J::Null,
        V::Boolean(b) => J::Bool(b),
        V::Integer(i) => i
            .as_i64()
            .map(J::from)
            .or_else(|| i.as_u64().map(J::from))
            .unwrap_or(J::Null),
        V::F32(f) => serde_json::Number::from_f64(f as f64).map_or(J::Null, J::Number),
        V::F64(f) => serde_json::Number::from_f64(f).map_or(J::Null, J::Number),
        V::String(s) => J::String(s.into_str().unwrap_or_default()),
        V::Binary(b) => serde_json::json!({ "bytes": b.len() }),
        V::Array(items) => J::Array(items.into_iter().map(to_json).collect()),
        V::Map(entries) => J::Object(
            entries
                .into_iter()
                .map(|(k, v)| {
                    let key = match k {
                        V::String(s) => s.into_str().unwrap_or_default(),
                        other => other.to_string(),
                    };
                    (key, to_json(v))
                })
                .collect(),
        ),
        V::Ext(tag, data) => serde_json::json!({ "ext": tag, "bytes": data.len() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Heartbeat;
    use proptest::prelude::*;

    fn sample() -> Envelope<Heartbeat> {
        Envelope {
            schema: SchemaVersion::CURRENT,
            kind: Heartbeat::KIND.into(),
            sender: Sender {
                role: Role::Test,
                instance: InstanceId::new("t1").unwrap(),
            },
            sent_at_ms: 1,
            trace: TraceContext::default(),
            body: Heartbeat {
                seq: 7,
                note: "hi".into(),
            },
        }
    }

    #[test]
    fn round_trip() {
        let env = sample();
        let bytes = encode(&env).unwrap();
        assert_eq!(decode::<Heartbeat>(&bytes).unwrap(), env);
    }

    #[test]
    fn newer_major_is_refused_with_advice() {
        let mut env = sample();
        env.schema.major = 2;
        let bytes = rmp_serde::to_vec_named(&env).unwrap();
        let err = decode::<Heartbeat>(&bytes).unwrap_err();
        assert!(matches!(
            err,
            DecodeError::UnsupportedVersion { major: 2, .. }
        ));
        assert!(err.to_string().contains("upgrade"));
    }

    #[test]
    fn newer_minor_with_extra_fields_is_read() {
        #[derive(Serialize)]
        struct Future<'a> {
            schema: SchemaVersion,
            kind: &'a str,
            sender: Sender,
            sent_at_ms: u64,
            trace: TraceContext,
            body: serde_json::Value,
            added_later: u8,
        }
        let env = sample();
        let bytes = rmp_serde::to_vec_named(&Future {
            schema: SchemaVersion { major: 1, minor: 9 },
            kind: &env.kind,
            sender: env.sender.clone(),
            sent_at_ms: 1,
            trace: TraceContext::default(),
            body: serde_json::json!({"seq": 7, "note": "hi", "priority": 3}),
            added_later: 1,
        })
        .unwrap();
        assert_eq!(decode::<Heartbeat>(&bytes).unwrap().body.seq, 7);
    }

    #[test]
    fn expect_sender_checks_the_claimed_role() {
        let env = sample();
        assert_eq!(env.clone().expect_sender(Role::Test), Ok(env.clone()));
        let err = env.expect_sender(Role::Operator).unwrap_err();
        assert_eq!(err.expected, Role::Operator);
        assert_eq!(err.sender.to_string(), "test/t1");
        assert!(
            err.to_string().contains("only the operator writes it"),
            "{err}"
        );
    }

    #[test]
    fn wrong_kind_and_trailing_bytes_are_refused() {
        let mut bytes = encode(&sample()).unwrap();
        assert!(matches!(
            decode::<crate::messages::ServiceError>(&bytes),
            Err(DecodeError::WrongKind { .. })
        ));
        bytes.push(0xc0);
        assert!(matches!(
            decode::<Heartbeat>(&bytes),
            Err(DecodeError::TrailingBytes { trailing: 1 })
        ));
    }

    #[test]
    fn dynamic_decode_summarises_bytes() {
        let env = Envelope::new(
            sample().sender,
            crate::messages::Frame {
                meta: crate::messages::FrameMeta {
                    frame_id: crate::ids::FrameId::new("f1").unwrap(),
                    device: crate::ids::DeviceSerial::new("emulator-5554").unwrap(),
                    format: crate::messages::ImageFormat::Png,
                    width: 2,
                    height: 3,
                    captured_at_ms: 5,
                    capture_method: "screencap-raw".into(),
                    content_hash: None,
                },
                bytes: vec![1, 2, 3, 4],
            },
        );
        let dynamic = decode_dynamic(&encode(&env).unwrap()).unwrap();
        assert_eq!(dynamic.kind, "device.frame");
        assert_eq!(dynamic.body["bytes"]["bytes"], 4);
        assert_eq!(dynamic.body["meta"]["width"], 2);
    }

    #[test]
    fn oversized_bytes_are_refused_unread() {
        // Not even MessagePack: had it been read, this would be `Malformed`.
        let limit = crate::limits::max_bytes::<Heartbeat>();
        let garbage = vec![0xc1u8; limit + 1];
        let err = decode::<Heartbeat>(&garbage).unwrap_err();
        assert!(
            matches!(err, DecodeError::TooLarge(_)),
            "{err}: the payload was read"
        );
        assert!(err.to_string().contains(&format!("at most {limit} bytes")));
        assert!(matches!(
            decode_dynamic(&vec![0xc1u8; crate::limits::MAX_PUBLISHED_BYTES + 1]),
            Err(DecodeError::TooLarge(_))
        ));
        // At the limit it is read (and found malformed).
        assert!(matches!(
            decode::<Heartbeat>(&garbage[..limit]),
            Err(DecodeError::Malformed(_))
        ));
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let _ = decode::<Heartbeat>(&bytes);
            let _ = decode_dynamic(&bytes);
        }

        #[test]
        fn truncations_are_errors(cut in 0usize..60) {
            let bytes = encode(&sample()).unwrap();
            let cut = cut.min(bytes.len() - 1);
            prop_assert!(decode::<Heartbeat>(&bytes[..cut]).is_err());
            prop_assert!(decode_dynamic(&bytes[..cut]).is_err());
        }

        #[test]
        fn flipped_bytes_never_panic(pos in 0usize..60, val in any::<u8>()) {
            let mut bytes = encode(&sample()).unwrap();
            let pos = pos % bytes.len();
            bytes[pos] = val;
            let _ = decode::<Heartbeat>(&bytes);
        }
    }
}
