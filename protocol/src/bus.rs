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

use crate::codec::{self, DecodeError, Envelope, Sender, WrongSender};
use crate::ids::InstanceId;
use crate::keys::{BadRoot, Keys};
use crate::limits;
use crate::messages::{ErrorCode, Message, ServiceError};
use crate::role::Role;
use crate::secure;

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
    /// This process's identity for the secure profile: a directory made by `mobileuse secure
    /// init` (DIR/identities/NAME). Sets mutual TLS, user and password, and the router to dial.
    #[arg(long, env = "MOBILEUSE_IDENTITY")]
    pub identity: Option<PathBuf>,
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
    pub identity: Option<PathBuf>,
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
    /// The identity directory (secure profile), if any.
    pub identity: Option<PathBuf>,
    /// For a router: the deployment directory whose TLS, passwords and access-control list it
    /// enforces (`mobileuse router --secure DIR`). Not a flag of its own.
    pub secure_router: Option<PathBuf>,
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
        let identity = self.identity.clone().or(file.identity);
        // An unreadable identity is reported when the bus opens, with what to do.
        let identity_file = identity
            .as_ref()
            .and_then(|dir| secure::IdentityDir::new(dir).load().ok());
        let listen = if self.listen.is_empty() {
            file.listen.unwrap_or_default()
        } else {
            self.listen.clone()
        };
        let root = self
            .bus_root
            .clone()
            .or(file.bus_root.clone())
            .unwrap_or_else(|| crate::keys::DEFAULT_ROOT.to_owned());
        let connect = if !self.connect.is_empty() {
            self.connect.clone()
        } else if let Some(connect) = file.connect {
            connect
        } else if mode == Mode::Router {
            Vec::new()
        } else if let Some(identity) = &identity_file {
            identity.connect.clone()
        } else {
            vec![DEFAULT_ROUTER.to_owned()]
        };
        BusConfig {
            mode,
            connect,
            listen,
            zenoh_config: self.zenoh_config.clone().or(file.zenoh_config),
            multicast_scouting: self
                .multicast_scouting
                .or(file.multicast_scouting)
                .unwrap_or(false),
            root: identity_file
                .as_ref()
                .filter(|_| self.bus_root.is_none() && file.bus_root.is_none())
                .map(|i| i.bus_root.clone())
                .unwrap_or(root),
            identity,
            secure_router: None,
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
    #[error("authentication failed: {0}")]
    Auth(String),
    #[error("{0}")]
    Unreachable(String),
    #[error(transparent)]
    Secure(#[from] secure::SecureError),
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
        if let Some(dir) = &self.identity {
            let dir = secure::IdentityDir::new(dir);
            let identity = dir.load()?;
            secure::apply(&mut config, &secure::identity_settings(&dir, &identity)?)?;
        }
        if let Some(dir) = &self.secure_router {
            secure::apply(&mut config, &secure::router_settings(dir, &self.listen)?)?;
        }
        Ok(config)
    }
}

/// Whether any `tcp/` or `tls/` endpoint accepts a TCP connection (a router is there).
async fn any_reachable(endpoints: &[String]) -> bool {
    for endpoint in endpoints {
        let Some(address) = endpoint
            .strip_prefix("tcp/")
            .or_else(|| endpoint.strip_prefix("tls/"))
        else {
            continue;
        };
        let address = address.split(['#', '?']).next().unwrap_or(address);
        let connect = tokio::net::TcpStream::connect(address.to_owned());
        if let Ok(Ok(_)) = tokio::time::timeout(Duration::from_secs(1), connect).await {
            return true;
        }
    }
    false
}

/// What to tell a process whose router is up but refuses its session.
fn refusal_advice(config: &BusConfig) -> String {
    let at = config.connect.join(", ");
    let Some(dir) = &config.identity else {
        return format!(
            "the router at {at} is up but refused this process, which has no credentials; \
             it runs the secure profile: pass --identity DIR/identities/NAME (or set \
             MOBILEUSE_IDENTITY) with a directory made by `mobileuse secure init`"
        );
    };
    let identity = secure::IdentityDir::new(dir).load();
    let name = identity
        .as_ref()
        .map(|i| i.name.clone())
        .unwrap_or_else(|_| dir.display().to_string());
    if let Ok(identity) = &identity {
        let now_s = codec::now_ms() / 1000;
        if identity.not_after_s <= now_s {
            return format!(
                "the router at {at} refused identity {name}: its certificate expired {} s \
                 ago; make a new one with `mobileuse secure rotate DIR {name}`",
                now_s - identity.not_after_s
            );
        }
    }
    format!(
        "the router at {at} is up but refused identity {name} ({}); check that the identity \
         was made by the same `mobileuse secure init` as the router (same CA), that its \
         password matches the router's passwords.txt, and that the router's host name is one \
         its certificate names",
        dir.display()
    )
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
    /// it against a shutdown signal: it does not give up on its own, except when the router
    /// refuses it, see [`Bus::open_within`]); a router fails at once when it cannot listen.
    pub async fn open(
        config: &BusConfig,
        role: Role,
        instance: InstanceId,
    ) -> Result<Bus, BusError> {
        Bus::open_within(config, role, instance, None).await
    }

    /// Like [`Bus::open`], giving up after `wait` (command-line tools) with an error that says
    /// how to start a router. A router that is reachable but refuses the session twice in a
    /// row (missing or wrong credentials, a certificate from another CA or an expired one) is
    /// [`BusError::Auth`] at once, whatever `wait` is: retrying would not help.
    pub async fn open_within(
        config: &BusConfig,
        role: Role,
        instance: InstanceId,
        wait: Option<Duration>,
    ) -> Result<Bus, BusError> {
        let keys = Keys::new(&config.root)?;
        let zconfig = config.zenoh_config()?;
        let started = Instant::now();
        let mut delay = Duration::from_millis(100);
        let mut attempt = 0u32;
        let mut refused = 0u32;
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
                    if any_reachable(&config.connect).await {
                        refused += 1;
                        if refused >= 2 {
                            return Err(BusError::Auth(refusal_advice(config)));
                        }
                        tokio::time::sleep(Duration::from_millis(200)).await;
                        continue;
                    }
                    refused = 0;
                    if let Some(wait) = wait {
                        if started.elapsed() >= wait {
                            return Err(BusError::Unreachable(format!(
                                "no Zenoh router answered at {} within {} s; start one \
                                 (`mobileuse up` for a whole local stack, `mobileuse router`, \
                                 or `docker compose -f deploy/compose.yaml up router`) or point \
                                 --connect at the one you run",
                                config.connect.join(", "),
                                wait.as_secs()
                            )));
                        }
                    }
                    // Zenoh's own error names its source files; keep it for debugging.
                    debug!(connect = ?config.connect, "zenoh open failed: {e}");
                    // A command line tool says it once, when it gives up; a role says it now
                    // and then while it keeps trying.
                    if wait.is_none() && (attempt == 1 || attempt.is_multiple_of(10)) {
                        warn!(
                            connect = ?config.connect,
                            "cannot reach the Zenoh router yet; retrying. Is the router \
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

    /// Subscribes to messages of type `T` on `key` (may contain wildcards). When one role
    /// alone writes there ([`Keys::writer`]), a message claiming another sender role is
    /// dropped with a warning and never returned.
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

    /// The liveliness tokens alive now under `key` (e.g. `alive/**`).
    pub async fn alive_keys(&self, key: &str) -> Result<Vec<String>, BusError> {
        let replies = self
            .session
            .liveliness()
            .get(key.to_owned())
            .timeout(Duration::from_secs(2))
            .await
            .map_err(zerr)?;
        let mut keys = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            if let Ok(sample) = reply.result() {
                keys.push(sample.key_expr().as_str().to_owned());
            }
        }
        Ok(keys)
    }

    /// Sends `request` to whoever serves `key` and waits at most `timeout` for the reply.
    /// When one role alone serves `key` ([`Keys::writer`]), a reply claiming another sender
    /// role is dropped (with a warning when another reply is returned) and the next reply
    /// awaited; if no other comes, the error is [`QueryError::WrongSender`].
    pub async fn query<Req: Message, Rep: Message>(
        &self,
        key: &str,
        request: Req,
        timeout: Duration,
    ) -> Result<Envelope<Rep>, QueryError> {
        let bytes = codec::encode(&self.envelope(request)).map_err(BusError::from)?;
        let writer = self.keys.writer(key);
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
        let timed_out = || started.elapsed() + Duration::from_millis(50) >= timeout;
        let mut dropped = None;
        loop {
            let next = tokio::time::timeout_at(
                (started + timeout + Duration::from_millis(500)).into(),
                replies.recv_async(),
            )
            .await
            .ok()
            .and_then(Result::ok);
            let Some(reply) = next else {
                return Err(if let Some(wrong) = dropped {
                    QueryError::WrongSender(wrong)
                } else if timed_out() {
                    QueryError::Timeout {
                        key: key.to_owned(),
                        timeout_ms: timeout.as_millis() as u64,
                    }
                } else {
                    QueryError::NoService {
                        key: key.to_owned(),
                    }
                });
            };
            let result = match reply.result() {
                Ok(sample) => decode_payload::<Rep>(sample.payload())
                    .map_err(QueryError::from)
                    .and_then(|env| from_writer(env, writer).map_err(QueryError::WrongSender)),
                Err(err) => {
                    let bytes = err.payload().to_bytes();
                    match decode_payload::<ServiceError>(err.payload()) {
                        Ok(env) => match from_writer(env, writer) {
                            Ok(env) => Err(QueryError::Service(env.body)),
                            Err(wrong) => Err(QueryError::WrongSender(wrong)),
                        },
                        // Zenoh itself answers a query that ran out of time with an error reply.
                        Err(_) if timed_out() => Err(QueryError::Timeout {
                            key: key.to_owned(),
                            timeout_ms: timeout.as_millis() as u64,
                        }),
                        // Zenoh's own error replies are short text; show no more than a line.
                        Err(_) => Err(QueryError::Bus(BusError::Zenoh(
                            String::from_utf8_lossy(&bytes[..bytes.len().min(512)]).into_owned(),
                        ))),
                    }
                }
            };
            // A dropped reply is logged when another answer is returned, and returned when it
            // was the last word.
            match result {
                Err(QueryError::WrongSender(wrong)) => {
                    if let Some(earlier) = dropped.replace(wrong) {
                        warn!(%key, "{earlier}");
                    }
                }
                other => {
                    if let Some(earlier) = dropped.take() {
                        warn!(%key, "{earlier}");
                    }
                    return other;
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
        let writer = self.keys.writer(key);
        let mut out = Vec::new();
        let collect = async {
            while let Ok(reply) = replies.recv_async().await {
                if let Ok(sample) = reply.result() {
                    match decode_payload::<Rep>(sample.payload()) {
                        Ok(env) => match from_writer(env, writer) {
                            Ok(env) => out.push(env),
                            Err(wrong) => warn!(key = %sample.key_expr(), "{wrong}"),
                        },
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

/// `env` when `writer` is `None` or its claimed sender plays `writer`.
fn from_writer<T>(env: Envelope<T>, writer: Option<Role>) -> Result<Envelope<T>, WrongSender> {
    match writer {
        Some(role) => env.expect_sender(role),
        None => Ok(env),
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

/// Why a query got no usable reply.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("no reply on {key} within {timeout_ms} ms; the service may be overloaded or stuck")]
    Timeout { key: String, timeout_ms: u64 },
    #[error("nothing serves {key}; is that process running and connected to the same router? (On the secure profile the router also drops queries this identity may not send: `mobileuse secure acl` lists who may query what.)")]
    NoService { key: String },
    #[error("service error: {0}")]
    Service(ServiceError),
    /// The only reply claimed a sender that does not serve this key.
    #[error("{0}")]
    WrongSender(WrongSender),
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
            QueryError::Timeout { .. }
                | QueryError::NoService { .. }
                | QueryError::Bus(_)
                | QueryError::WrongSender(_)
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
