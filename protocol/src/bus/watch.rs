//! Watching a key expression for messages of every kind and for liveliness changes, as
//! `mobileuse monitor` does.

use super::{zerr, Bus, BusError};
use crate::codec::{self, DecodeError, DynamicEnvelope};
use crate::limits;

/// What a monitor sees: messages of any kind and liveliness changes.
#[derive(Debug)]
pub enum BusEvent {
    Message {
        key: String,
        message: Result<DynamicEnvelope, DecodeError>,
    },
    Alive {
        key: String,
    },
    Gone {
        key: String,
    },
}

/// Everything on a key expression, decoded without knowing its types; see [`Bus::watch`].
pub struct Watch {
    samples: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    tokens: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

impl Watch {
    /// The next event; `None` when the session closed.
    pub async fn recv(&self) -> Option<BusEvent> {
        tokio::select! {
            sample = self.samples.recv_async() => {
                let sample = sample.ok()?;
                let payload = sample.payload();
                let message = match limits::check_published_size(payload.len()) {
                    Ok(()) => codec::decode_dynamic(&payload.to_bytes()),
                    Err(e) => Err(DecodeError::TooLarge(e)),
                };
                Some(BusEvent::Message {
                    key: sample.key_expr().as_str().to_owned(),
                    message,
                })
            }
            token = self.tokens.recv_async() => {
                let token = token.ok()?;
                let key = token.key_expr().as_str().to_owned();
                Some(match token.kind() {
                    zenoh::sample::SampleKind::Put => BusEvent::Alive { key },
                    zenoh::sample::SampleKind::Delete => BusEvent::Gone { key },
                })
            }
        }
    }
}

impl Bus {
    /// Watches `key` for messages of every kind and for liveliness tokens (those present
    /// now included), as `mobileuse monitor` does.
    pub async fn watch(&self, key: &str) -> Result<Watch, BusError> {
        let samples = self
            .session
            .declare_subscriber(key.to_owned())
            .await
            .map_err(zerr)?;
        let tokens = self
            .session
            .liveliness()
            .declare_subscriber(key.to_owned())
            .history(true)
            .await
            .map_err(zerr)?;
        Ok(Watch { samples, tokens })
    }
}
