//! The bus: one Zenoh session of this installation, spoken only through typed messages.
//!
//! - [`config`]: [`BusConfig`], the resolved settings of a process, and the Zenoh
//!   configuration they make. The flags and files behind it are read in `mobileuse-runtime`.
//! - [`open`]: [`Bus::open`] retries while the router is not up, so processes start in any
//!   order, and tells a router that refuses this process from one that is not there.
//! - [`pubsub`], [`query`], [`serve`]: typed publish / subscribe, query and serve, with the
//!   limits of [`crate::limits`] checked before a payload is read.
//! - [`alive`]: liveliness tokens; [`watch`]: everything on a key, for monitors.
//!
//! No session is handed out: every byte on the bus goes through these functions.

pub mod alive;
pub mod config;
pub mod open;
pub mod pubsub;
pub mod query;
pub mod serve;
pub mod watch;

pub use alive::AliveToken;
pub use config::{BusConfig, Mode, UnknownMode, DEFAULT_ROUTER};
pub use pubsub::Subscription;
pub use query::QueryError;
pub use serve::Service;
pub use watch::{BusEvent, Watch};

use std::time::{Duration, Instant};

use crate::codec::{self, DecodeError, Envelope, Sender, WrongSender};
use crate::keys::{BadRoot, Keys};
use crate::limits;
use crate::messages::Message;
use crate::role::Role;
use crate::secure;

/// Everything that can go wrong on the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("bus configuration: {0}")]
    Config(String),
    #[error(transparent)]
    Root(#[from] BadRoot),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("authentication failed: {0}")]
    Auth(String),
    #[error("{0}")]
    Unreachable(String),
    #[error(transparent)]
    Secure(#[from] secure::SecureError),
    #[error(transparent)]
    Encode(#[from] codec::EncodeError),
}

/// How often a client without its router looks whether Zenoh has it back.
const ROUTER_POLL: Duration = Duration::from_millis(50);

fn zerr(e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh(e.to_string())
}

/// An open bus: a Zenoh session, the keys of this installation, and who we are.
#[derive(Clone)]
pub struct Bus {
    session: zenoh::Session,
    keys: Keys,
    sender: Sender,
    /// A client of a router (Zenoh's `client` mode): it can lose its router and get it back.
    client: bool,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("root", &self.keys.root())
            .field("sender", &self.sender)
            .finish()
    }
}

impl Bus {
    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    pub fn sender(&self) -> &Sender {
        &self.sender
    }

    /// The Zenoh session, for the rest of this crate (the worker pool's liveliness).
    pub(crate) fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The same session speaking as another role (e.g. the explorer process also serves the
    /// knowledge role).
    pub fn as_role(&self, role: Role) -> Bus {
        self.as_sender(Sender {
            role,
            instance: self.sender.instance.clone(),
        })
    }

    /// Whether this session is connected to a router now.
    async fn has_router(&self) -> bool {
        self.session.info().routers_zid().await.next().is_some()
    }

    /// Waits until this session is connected to a router again, at most `within`; whether it
    /// is. Zenoh reconnects a client in the background (every 250-500 ms, [`BusConfig`]).
    async fn router_back(&self, within: Duration) -> bool {
        let until = Instant::now() + within;
        while !self.has_router().await {
            if Instant::now() + ROUTER_POLL >= until {
                return false;
            }
            tokio::time::sleep(ROUTER_POLL).await;
        }
        true
    }

    /// The same session with another envelope sender (a test playing a second caller).
    pub fn as_sender(&self, sender: Sender) -> Bus {
        Bus {
            session: self.session.clone(),
            keys: self.keys.clone(),
            sender,
            client: self.client,
        }
    }

    pub fn envelope<T: Message>(&self, body: T) -> Envelope<T> {
        Envelope::new(self.sender.clone(), body)
    }
}

/// Decodes a payload of type `T`, refusing one over `T`'s limit before it is copied or read.
fn decode_payload<T: Message>(payload: &zenoh::bytes::ZBytes) -> Result<Envelope<T>, DecodeError> {
    limits::check_size(T::KIND, payload.len())?;
    codec::decode::<T>(&payload.to_bytes())
}

/// `env` when `writer` is `None` or its claimed sender plays `writer`.
fn from_writer<T>(env: Envelope<T>, writer: Option<Role>) -> Result<Envelope<T>, WrongSender> {
    match writer {
        Some(role) => env.expect_sender(role),
        None => Ok(env),
    }
}
