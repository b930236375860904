//! Opening the bus and typed publish / subscribe / query / serve on it.
//!
//! [`BusArgs`] is the one set of bus flags every process shares (`--mode`, `--connect`,
//! `--listen`, `--zenoh-config`, `--bus-root`), resolved with environment variables and the
//! `[bus]` table of a TOML file into a [`BusConfig`]. [`Bus::open`] opens a Zenoh session
//! from it and keeps retrying while the router is not up, so processes start in any order.

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use tracing::{debug, warn};
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, QueryTarget};

use crate::codec::{self, DecodeError, Envelope, Sender};
use crate::ids::InstanceId;
use crate::keys::{BadRoot, Keys};
use crate::limits;
use crate::messages::{ErrorCode, Message, ServiceError};
use crate::role::Role;

/// The Zenoh mode of a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Peer,
    Client,
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// The router every process connects to unless told otherwise (what `mobileuse up` and
/// `deploy/compose.yaml` run).
pub const DEFAULT_ROUTER: &str = "tcp/127.0.0.1:7447";

/// Bus flags shared by every process. Flag > environment variable > TOML `[bus]` > default.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct BusArgs {
    /// Zenoh mode of this process [default: client].
    #[arg(long, env = "MOBILEUSE_ZENOH_MODE", value_enum)]
    pub mode: Option<Mode>,
    /// Endpoint(s) to connect to, e.g. tcp/192.168.1.10:7447 [default: tcp/127.0.0.1:7447].
    #[arg(long, env = "MOBILEUSE_ZENOH_CONNECT", value_delimiter = ',')]
    pub connect: Vec<String>,
    /// Endpoint(s) to listen on, e.g. tcp/0.0.0.0:7447.
    #[arg(long, env = "MOBILEUSE_ZENOH_LISTEN", value_delimiter = ',')]
    pub listen: Vec<String>,
    /// A Zenoh JSON5 configuration file (TLS, authentication, ...); the flags above override it.
    #[arg(long, env = "MOBILEUSE_ZENOH_CONFIG")]
    pub zenoh_config: Option<PathBuf>,
    /// Root of every key, to run several installations on one router [default: mobileuse].
    #[arg(long, env = "MOBILEUSE_BUS_ROOT")]
    pub bus_root: Option<String>,
    /// Find peers and routers by UDP multicast (off unless asked).
    #[arg(long, env = "MOBILEUSE_MULTICAST_SCOUTING")]
    pub multicast_scouting: Option<bool>,
}

/// The `[bus]` table of a TOML configuration file.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusFile {
    pub mode: Option<Mode>,
    pub connect: Option<Vec<String>>,
    pub listen: Option<Vec<String>>,
    pub zenoh_config: Option<PathBuf>,
    pub bus_root: Option<String>,
    pub multicast_scouting: Option<bool>,
}

/// The resolved bus settings of a process.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BusConfig {
    pub mode: Mode,
    pub connect: Vec<String>,
    pub listen: Vec<String>,
    pub zenoh_config: Option<PathBuf>,
    pub root: String,
    pub multicast_scouting: bool,
}

impl Default for BusConfig {
    fn default() -> Self {
        BusArgs::default().resolve(None)
    }
}

impl BusArgs {
    /// Flags and environment (already merged by clap) over the file over the defaults.
    pub fn resolve(&self, file: Option<&BusFile>) -> BusConfig {
        let file = file.cloned().unwrap_or_default();
        let mode = self.mode.or(file.mode).unwrap_or(Mode::Client);
        let listen = if self.listen.is_empty() {
            file.listen.unwrap_or_default()
        } else {
            self.listen.clone()
        };
        let connect = if !self.connect.is_empty() {
            self.connect.clone()
        } else if let Some(connect) = file.connect {
            connect
        } else if mode == Mode::Router {
            Vec::new()
        } else {
            vec![DEFAULT_ROUTER.to_owned()]
        };
        BusConfig {
            mode,
            connect,
            listen,
            zenoh_config: self.zenoh_config.clone().or(file.zenoh_config),
            root: self
                .bus_root
                .clone()
                .or(file.bus_root)
                .unwrap_or_else(|| crate::keys::DEFAULT_ROOT.to_owned()),
            multicast_scouting: self
                .multicast_scouting
                .or(file.multicast_scouting)
                .unwrap_or(false),
        }
    }
}

/// Everything that can go wrong on the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    #[error("bus configuration: {0}")]
    Config(String),
    #[error(transparent)]
    Root(#[from] BadRoot),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error(transparent)]
    Encode(#[from] codec::EncodeError),
}

fn zerr(e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh(e.to_string())
}

impl BusConfig {
    /// The Zenoh configuration this resolves to.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, BusError> {
        let mut config = match &self.zenoh_config {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| {
                BusError::Config(format!(
                    "cannot read Zenoh config {}: {e}; check the path given to --zenoh-config",
                    path.display()
                ))
            })?,
            None => zenoh::Config::default(),
        };
        let set = |config: &mut zenoh::Config, key: &str, value: String| {
            config
                .insert_json5(key, &value)
                .map_err(|e| BusError::Config(format!("{key} = {value}: {e}")))
        };
        set(&mut config, "mode", format!("{:?}", self.mode.as_str()))?;
        if !self.connect.is_empty() {
            set(
                &mut config,
                "connect/endpoints",
                serde_json::to_string(&self.connect).expect("strings serialize"),
            )?;
        }
        if !self.listen.is_empty() {
            set(
                &mut config,
                "listen/endpoints",
                serde_json::to_string(&self.listen).expect("strings serialize"),
            )?;
        }
        set(
            &mut config,
            "scouting/multicast/enabled",
            self.multicast_scouting.to_string(),
        )?;
        Ok(config)
    }
}

/// An open bus: a Zenoh session, the keys of this installation, and who we are.
#[derive(Clone)]
pub struct Bus {
    session: zenoh::Session,
    keys: Keys,
    sender: Sender,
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
    /// Opens the bus. A peer or client retries with backoff until the router answers (race
    /// it against a shutdown signal: it does not give up on its own); a router fails at once
    /// when it cannot listen.
    pub async fn open(
        config: &BusConfig,
        role: Role,
        instance: InstanceId,
    ) -> Result<Bus, BusError> {
        let keys = Keys::new(&config.root)?;
        let zconfig = config.zenoh_config()?;
        let mut delay = Duration::from_millis(100);
        let mut attempt = 0u32;
        let session = loop {
            attempt += 1;
            match zenoh::open(zconfig.clone()).await {
                Ok(session) => break session,
                // A router that cannot listen will not do better by waiting.
                Err(e) if config.mode == Mode::Router => {
                    return Err(BusError::Zenoh(format!(
                        "cannot start a router listening on {:?}: {e}",
                        config.listen
                    )))
                }
                Err(e) => {
                    if attempt == 1 || attempt.is_multiple_of(10) {
                        warn!(
                            connect = ?config.connect,
                            "cannot reach the Zenoh router yet ({e}); retrying. Is the router \
                             running (`mobileuse up` or `docker compose up router`) and is \
                             --connect right?"
                        );
                    }
                    tokio::time::sleep(delay).await;
                    delay = (delay * 2).min(Duration::from_secs(2));
                }
            }
        };
        debug!(zid = %session.zid(), mode = config.mode.as_str(), "bus open");
        Ok(Bus::from_session(session, keys, Sender { role, instance }))
    }

    pub fn from_session(session: zenoh::Session, keys: Keys, sender: Sender) -> Bus {
        Bus {
            session,
            keys,
            sender,
        }
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    pub fn sender(&self) -> &Sender {
        &self.sender
    }

    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The same session speaking as another role (e.g. the explorer process also serves the
    /// knowledge role).
    pub fn as_role(&self, role: Role) -> Bus {
        Bus {
            session: self.session.clone(),
            keys: self.keys.clone(),
            sender: Sender {
                role,
                instance: self.sender.instance.clone(),
            },
        }
    }

    pub fn envelope<T: Message>(&self, body: T) -> Envelope<T> {
        Envelope::new(self.sender.clone(), body)
    }

    /// Publishes one message. Always with blocking congestion control: a dropped step record
    /// or frame is a lost run, and the default `Drop` loses large payloads under load.
    pub async fn publish<T: Message>(&self, key: &str, body: T) -> Result<(), BusError> {
        let bytes = codec::encode(&self.envelope(body))?;
        self.session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(zerr)
    }

    /// Subscribes to messages of type `T` on `key` (may contain wildcards).
    pub async fn subscribe<T: Message>(&self, key: &str) -> Result<Subscription<T>, BusError> {
        let inner = self
            .session
            .declare_subscriber(key.to_owned())
            .await
            .map_err(zerr)?;
        Ok(Subscription {
            inner,
            _ty: std::marker::PhantomData,
        })
    }

    /// Declares this process's liveliness token (`alive/{role}/{instance}`). Keep it for as
    /// long as the process is alive.
    pub async fn declare_alive(&self) -> Result<zenoh::liveliness::LivelinessToken, BusError> {
        let key = self.keys.alive(self.sender.role, &self.sender.instance);
        self.declare_token(&key).await
    }

    pub async fn declare_token(
        &self,
        key: &str,
    ) -> Result<zenoh::liveliness::LivelinessToken, BusError> {
        self.session
            .liveliness()
            .declare_token(key.to_owned())
            .await
            .map_err(zerr)
    }

    /// Sends `request` to whoever serves `key` and waits at most `timeout` for the reply.
    pub async fn query<Req: Message, Rep: Message>(
        &self,
        key: &str,
        request: Req,
        timeout: Duration,
    ) -> Result<Envelope<Rep>, QueryError> {
        let bytes = codec::encode(&self.envelope(request)).map_err(BusError::from)?;
        let started = Instant::now();
        let replies = self
            .session
            .get(key.to_owned())
            .payload(bytes)
            .target(QueryTarget::BestMatching)
            .consolidation(ConsolidationMode::None)
            .congestion_control(CongestionControl::Block)
            .timeout(timeout)
            .await
            .map_err(zerr)?;
        let first =
            tokio::time::timeout(timeout + Duration::from_millis(500), replies.recv_async())
                .await
                .ok()
                .and_then(Result::ok);
        let Some(reply) = first else {
            return Err(
                if started.elapsed() + Duration::from_millis(50) >= timeout {
                    QueryError::Timeout {
                        key: key.to_owned(),
                        timeout_ms: timeout.as_millis() as u64,
                    }
                } else {
                    QueryError::NoService {
                        key: key.to_owned(),
                    }
                },
            );
        };
        match reply.result() {
            Ok(sample) => Ok(decode_payload::<Rep>(sample.payload())?),
            Err(err) => {
                match decode_payload::<ServiceError>(err.payload()) {
                    Ok(env) => Err(QueryError::Service(env.body)),
                    // Zenoh itself answers a query that ran out of time with an error reply.
                    Err(_) if started.elapsed() + Duration::from_millis(50) >= timeout => {
                        Err(QueryError::Timeout {
                            key: key.to_owned(),
                            timeout_ms: timeout.as_millis() as u64,
                        })
                    }
                    Err(_) => {
                        // Zenoh's own error replies are short text; show no more than a line.
                        let bytes = err.payload().to_bytes();
                        let shown = &bytes[..bytes.len().min(512)];
                        Err(QueryError::Bus(BusError::Zenoh(
                            String::from_utf8_lossy(shown).into_owned(),
                        )))
                    }
                }
            }
        }
    }

    /// Serves `Req -> Rep` queries on `key` until the returned [`Service`] is dropped. Each
    /// query runs in its own task, so a slow request does not hold up the next. The handler
    /// sees only requests within their limits ([`crate::limits`]): a payload over `Req`'s
    /// byte limit is answered `BadRequest` before it is read, and one with a field over its
    /// limit after it is decoded.
    pub async fn serve<Req, Rep, F, Fut>(&self, key: &str, handler: F) -> Result<Service, BusError>
    where
        Req: Message + Send + 'static,
        Rep: Message + Send + 'static,
        F: Fn(Envelope<Req>) -> Fut + Send + Sync + 'static,
        Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
    {
        self.serve_keyed(key, move |_key, request| handler(request))
            .await
    }

    /// Like [`Bus::serve`], for a `key` with wildcards: the handler also gets the concrete key
    /// the query was sent to (e.g. which frame id of `device/{serial}/frame/*`).
    pub async fn serve_keyed<Req, Rep, F, Fut>(
        &self,
        key: &str,
        handler: F,
    ) -> Result<Service, BusError>
    where
        Req: Message + Send + 'static,
        Rep: Message + Send + 'static,
        F: Fn(String, Envelope<Req>) -> Fut + Send + Sync + 'static,
        Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
    {
        let queryable = self
            .session
            .declare_queryable(key.to_owned())
            .await
            .map_err(zerr)?;
        let handler = Arc::new(handler);
        let sender = self.sender.clone();
        let task = tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let handler = handler.clone();
                let sender = sender.clone();
                tokio::spawn(async move {
                    let key = query.key_expr().as_str().to_owned();
                    let result = match read_request::<Req>(query.payload()).await {
                        Ok(request) => handler(key, request).await,
                        Err(error) => {
                            warn!(%key, "refused a {} request: {}", Req::KIND, error.message);
                            Err(error)
                        }
                    };
                    let sent = match result {
                        Ok(reply) => match codec::encode(&Envelope::new(sender, reply)) {
                            Ok(bytes) => query
                                .reply(query.key_expr().clone(), bytes)
                                .await
                                .map_err(|e| e.to_string()),
                            Err(e) => Err(e.to_string()),
                        },
                        Err(error) => match codec::encode(&Envelope::new(sender, error)) {
                            Ok(bytes) => query.reply_err(bytes).await.map_err(|e| e.to_string()),
                            Err(e) => Err(e.to_string()),
                        },
                    };
                    if let Err(e) = sent {
                        warn!(key = %query.key_expr(), "could not send reply: {e}");
                    }
                });
            }
        });
        Ok(Service { task })
    }

    /// Sends `request` to every queryable matching `key` and collects their replies until
    /// `timeout` (e.g. every bridge's `device/*/info`). Replies that do not decode are
    /// logged and left out.
    pub async fn query_all<Req: Message, Rep: Message>(
        &self,
        key: &str,
        request: Req,
        timeout: Duration,
    ) -> Result<Vec<Envelope<Rep>>, BusError> {
        let bytes = codec::encode(&self.envelope(request))?;
        let replies = self
            .session
            .get(key.to_owned())
            .payload(bytes)
            .target(QueryTarget::All)
            .consolidation(ConsolidationMode::None)
            .congestion_control(CongestionControl::Block)
            .timeout(timeout)
            .await
            .map_err(zerr)?;
        let mut out = Vec::new();
        let collect = async {
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    match decode_payload::<Rep>(sample.payload()) {
                        Ok(env) => out.push(env),
                        Err(e) => warn!(key = %sample.key_expr(), "unreadable reply: {e}"),
                    }
                }
            }
        };
        let _ = tokio::time::timeout(timeout + Duration::from_millis(500), collect).await;
        Ok(out)
    }
}

/// Decodes a payload of type `T`, refusing one over `T`'s limit before it is copied or read.
fn decode_payload<T: Message>(payload: &zenoh::bytes::ZBytes) -> Result<Envelope<T>, DecodeError> {
    limits::check_size(T::KIND, payload.len())?;
    codec::decode::<T>(&payload.to_bytes())
}

/// Payloads up to this size are decoded on the async worker; larger ones (a long history)
/// on a blocking thread.
const INLINE_DECODE_BYTES: usize = 64 * 1024;

/// A served request: its size checked before anything is read, then decoded, then its field
/// limits checked. Every refusal is a `BadRequest` that says the limit and what came.
async fn read_request<Req: Message + Send + 'static>(
    payload: Option<&zenoh::bytes::ZBytes>,
) -> Result<Envelope<Req>, ServiceError> {
    let bad = |message: String| ServiceError::new(ErrorCode::BadRequest, message);
    let Some(payload) = payload else {
        return Err(bad(format!("a {} query needs a payload", Req::KIND)));
    };
    limits::check_size(Req::KIND, payload.len()).map_err(|e| bad(e.to_string()))?;
    let bytes = payload.to_bytes().into_owned();
    let decoded = if bytes.len() <= INLINE_DECODE_BYTES {
        codec::decode::<Req>(&bytes)
    } else {
        tokio::task::spawn_blocking(move || codec::decode::<Req>(&bytes))
            .await
            .map_err(|e| ServiceError::new(ErrorCode::Internal, format!("decoding stopped: {e}")))?
    };
    let request = decoded.map_err(|e| bad(e.to_string()))?;
    request
        .body
        .check_fields()
        .map_err(|e| bad(e.to_string()))?;
    Ok(request)
}

/// A running queryable; dropping it stops serving.
#[derive(Debug)]
pub struct Service {
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Service {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Messages of one type from a subscription.
pub struct Subscription<T> {
    inner: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    _ty: std::marker::PhantomData<T>,
}

impl<T: Message> Subscription<T> {
    /// The next message with its key; `None` when the subscription is closed. A message that
    /// does not decode, or is over `T`'s limit (then it is not read at all), is returned as
    /// an error, so the caller can log it and go on.
    pub async fn recv(&self) -> Option<(String, Result<Envelope<T>, DecodeError>)> {
        let sample = self.inner.recv_async().await.ok()?;
        let key = sample.key_expr().as_str().to_owned();
        Some((key, decode_payload::<T>(sample.payload())))
    }
}

/// Why a query got no usable reply.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("no reply on {key} within {timeout_ms} ms; the service may be overloaded or stuck")]
    Timeout { key: String, timeout_ms: u64 },
    #[error("nothing serves {key}; is that process running and connected to the same router?")]
    NoService { key: String },
    #[error("service error: {0}")]
    Service(ServiceError),
    #[error("reply does not decode: {0}")]
    Decode(#[from] DecodeError),
    #[error(transparent)]
    Bus(#[from] BusError),
}

impl QueryError {
    /// Whether another instance might succeed where this one failed.
    pub fn is_transport(&self) -> bool {
        matches!(
            self,
            QueryError::Timeout { .. } | QueryError::NoService { .. } | QueryError::Bus(_)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_beat_file_beats_default() {
        let file = BusFile {
            mode: Some(Mode::Peer),
            connect: Some(vec!["tcp/10.0.0.1:7447".into()]),
            bus_root: Some("lab".into()),
            ..Default::default()
        };
        let defaults = BusArgs::default().resolve(None);
        assert_eq!(defaults.mode, Mode::Client);
        assert_eq!(defaults.connect, vec![DEFAULT_ROUTER.to_owned()]);
        assert_eq!(defaults.root, "mobileuse");
        assert!(!defaults.multicast_scouting);

        let from_file = BusArgs::default().resolve(Some(&file));
        assert_eq!(from_file.mode, Mode::Peer);
        assert_eq!(from_file.root, "lab");

        let flags = BusArgs {
            connect: vec!["tcp/127.0.0.1:9000".into()],
            ..Default::default()
        }
        .resolve(Some(&file));
        assert_eq!(flags.connect, vec!["tcp/127.0.0.1:9000".to_owned()]);
        assert_eq!(flags.mode, Mode::Peer);
    }

    #[test]
    fn router_mode_does_not_connect_to_itself() {
        let cfg = BusArgs {
            mode: Some(Mode::Router),
            ..Default::default()
        }
        .resolve(None);
        assert!(cfg.connect.is_empty());
        assert!(cfg.zenoh_config().is_ok());
    }
}

/// What a monitor sees: messages of any kind and liveliness changes.
#[derive(Debug)]
pub enum BusEvent {
    Message {
        key: String,
        message: Result<crate::codec::DynamicEnvelope, DecodeError>,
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
