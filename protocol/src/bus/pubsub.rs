//! Publishing messages and typed subscriptions to them.

use std::time::Duration;

use tracing::warn;
use zenoh::qos::CongestionControl;

use super::{decode_payload, from_writer, zerr, Bus, BusError};
use crate::codec::{self, DecodeError, Envelope};
use crate::messages::Message;
use crate::role::Role;

/// How long a publication waits for a client's router to come back.
pub const PUBLISH_WAIT: Duration = Duration::from_secs(5);

impl Bus {
    /// Publishes one message. Always with blocking congestion control: a dropped step record
    /// or frame is a lost run, and the default `Drop` loses large payloads under load. A
    /// client whose link to the router just dropped would send it nowhere, so it waits for
    /// Zenoh to reconnect, at most [`PUBLISH_WAIT`], and then publishes (with a warning, to
    /// nobody, if the router is still away).
    pub async fn publish<T: Message>(&self, key: &str, body: T) -> Result<(), BusError> {
        let bytes = codec::encode(&self.envelope(body))?;
        if self.client && !self.has_router().await && !self.router_back(PUBLISH_WAIT).await {
            warn!(
                %key,
                "published with no link to the Zenoh router for {} s: nobody hears it; is the \
                 router running?",
                PUBLISH_WAIT.as_secs()
            );
        }
        self.session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(zerr)
    }

    /// Subscribes to messages of type `T` on `key` (may contain wildcards). When one role
    /// alone writes there ([`crate::Keys::writer`]), a message claiming another sender role
    /// is dropped with a warning and never returned.
    pub async fn subscribe<T: Message>(&self, key: &str) -> Result<Subscription<T>, BusError> {
        let inner = self
            .session
            .declare_subscriber(key.to_owned())
            .await
            .map_err(zerr)?;
        Ok(Subscription {
            inner,
            writer: self.keys.writer(key),
            _ty: std::marker::PhantomData,
        })
    }
}

/// Messages of one type from a subscription.
pub struct Subscription<T> {
    inner: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    /// The one role that writes on the subscribed key, if one does.
    writer: Option<Role>,
    _ty: std::marker::PhantomData<T>,
}

impl<T: Message> Subscription<T> {
    /// The next message with its key; `None` when the subscription is closed. A message that
    /// does not decode, or is over `T`'s limit (then it is not read at all), is returned as
    /// an error, so the caller can log it and go on. A message
    /// whose claimed sender is not the key's one writer is dropped here with a warning.
    pub async fn recv(&self) -> Option<(String, Result<Envelope<T>, DecodeError>)> {
        loop {
            let sample = self.inner.recv_async().await.ok()?;
            let key = sample.key_expr().as_str().to_owned();
            match decode_payload::<T>(sample.payload()) {
                Ok(env) => match from_writer(env, self.writer) {
                    Ok(env) => return Some((key, Ok(env))),
                    Err(wrong) => warn!(%key, "{wrong}"),
                },
                Err(e) => return Some((key, Err(e))),
            }
        }
    }
}
