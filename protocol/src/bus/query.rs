//! Queries: one request to whoever serves a key, or to every service matching it.

use std::time::{Duration, Instant};

use tracing::warn;
use zenoh::qos::CongestionControl;
use zenoh::query::{ConsolidationMode, QueryTarget, Reply};

use super::{decode_payload, from_writer, zerr, Bus, BusError};
use crate::codec::{self, DecodeError, Envelope, WrongSender};
use crate::messages::{Message, ServiceError};
use crate::role::Role;

impl Bus {
    /// Sends `request` to whoever serves `key` and waits at most `timeout` for the reply.
    /// When one role alone serves `key` ([`crate::Keys::writer`]), a reply claiming another
    /// sender role is dropped (with a warning when another reply is returned) and the next
    /// reply awaited; if no other comes, the error is [`QueryError::WrongSender`].
    ///
    /// When this client's link to the router drops (a router restart, a network blip, a TLS
    /// link Zenoh closed), nothing serves anything until Zenoh has reconnected in the
    /// background; the query waits for the router and is sent again, within `timeout`. So a
    /// request may reach its service twice, and every service answers a repeat as it answered
    /// the first (action ids, task ids, run ids; see ARCHITECTURE.md, "Invariants").
    pub async fn query<Req: Message, Rep: Message>(
        &self,
        key: &str,
        request: Req,
        timeout: Duration,
    ) -> Result<Envelope<Rep>, QueryError> {
        let bytes = codec::encode(&self.envelope(request)).map_err(BusError::from)?;
        let asked = Asked::now(key, timeout);
        let mut retry = Retry::First;
        loop {
            match self.query_once(bytes.clone(), &asked).await {
                Err(QueryError::NoService { .. }) if self.ask_again(&asked, &mut retry).await? => {}
                other => return other,
            }
        }
    }

    /// One try of [`Bus::query`], in the time `asked` has left.
    async fn query_once<Rep: Message>(
        &self,
        bytes: Vec<u8>,
        asked: &Asked<'_>,
    ) -> Result<Envelope<Rep>, QueryError> {
        let key = asked.key;
        let writer = self.keys.writer(key);
        let replies = self
            .send_bytes(key, bytes, QueryTarget::BestMatching, asked.left())
            .await?;
        let mut dropped = None;
        loop {
            let next = tokio::time::timeout_at(
                (asked.started + asked.timeout + Duration::from_millis(500)).into(),
                replies.recv_async(),
            )
            .await
            .ok()
            .and_then(Result::ok);
            let Some(reply) = next else {
                return Err(match dropped {
                    Some(wrong) => QueryError::WrongSender(wrong),
                    None => asked.no_reply(),
                });
            };
            // A dropped reply is logged when another answer is returned, and returned when it
            // was the last word.
            match read_reply::<Rep>(&reply, writer, asked) {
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

    /// After "nothing serves": whether to send the query again. A client that lost its link
    /// to the router gets this answer for everything until Zenoh has reconnected, and may get
    /// it just as the link drops, before the session has seen it go. So: with no router, wait
    /// for it (within the time left; `Err` when it does not come back) and ask again, and
    /// keep asking for a moment after it is back (the services rejoin it one by one); with a
    /// router, look once more a little later. Only then is "nothing serves" the answer.
    async fn ask_again(&self, asked: &Asked<'_>, state: &mut Retry) -> Result<bool, QueryError> {
        if !self.client || asked.left() < SECOND_LOOK {
            return Ok(false);
        }
        if self.has_router().await {
            match *state {
                Retry::First => {
                    tokio::time::sleep(SECOND_LOOK).await;
                    *state = Retry::LookedAgain;
                    if self.has_router().await {
                        return Ok(true);
                    }
                }
                Retry::LookedAgain => return Ok(false),
                Retry::Rejoined(at) => {
                    let just_back = at.elapsed() < REJOIN_GRACE;
                    if just_back {
                        tokio::time::sleep(RETRY_PAUSE).await;
                    }
                    return Ok(just_back);
                }
            }
        }
        warn!(
            key = %asked.key,
            "the link to the Zenoh router dropped; asking again once it is back"
        );
        if !self.router_back(asked.left()).await {
            return Err(QueryError::RouterLost {
                key: asked.key.to_owned(),
                timeout_ms: asked.timeout.as_millis() as u64,
            });
        }
        *state = Retry::Rejoined(Instant::now());
        Ok(true)
    }

    /// Sends `request` to every queryable matching `key` and collects their replies until
    /// `timeout` (e.g. every bridge's `device/*/info`). Replies that do not decode are
    /// logged and left out. When none came because this client's link to the router dropped,
    /// it asks again as [`Bus::query`] does (and gives back none if the router stays away).
    pub async fn query_all<Req: Message, Rep: Message>(
        &self,
        key: &str,
        request: Req,
        timeout: Duration,
    ) -> Result<Vec<Envelope<Rep>>, BusError> {
        let bytes = codec::encode(&self.envelope(request))?;
        let asked = Asked::now(key, timeout);
        let mut retry = Retry::First;
        loop {
            let replies = self
                .send_bytes(key, bytes.clone(), QueryTarget::All, asked.left())
                .await?;
            let out = collect_all::<Rep>(replies, self.keys.writer(key), &asked).await;
            // No answer at all before the deadline: as for `query`, the link may have dropped.
            if out.is_empty()
                && !asked.timed_out()
                && matches!(self.ask_again(&asked, &mut retry).await, Ok(true))
            {
                continue;
            }
            return Ok(out);
        }
    }
}

impl Bus {
    /// Sends an encoded request to the queryables of `key` that `target` picks; the replies
    /// arrive on the returned channel until `timeout`. Every reply is kept (no consolidation)
    /// so a reply from the wrong sender cannot hide the right one.
    async fn send_bytes(
        &self,
        key: &str,
        bytes: Vec<u8>,
        target: QueryTarget,
        timeout: Duration,
    ) -> Result<Replies, BusError> {
        self.session
            .get(key.to_owned())
            .payload(bytes)
            .target(target)
            .consolidation(ConsolidationMode::None)
            .congestion_control(CongestionControl::Block)
            .timeout(timeout)
            .await
            .map_err(zerr)
    }
}

/// The replies to one query, as Zenoh delivers them.
type Replies = zenoh::handlers::FifoChannelHandler<Reply>;

/// How long after its router came back a client still asks again when nothing serves a key:
/// the services reconnect too, each on its own schedule (every 250-500 ms, `BusConfig`).
const REJOIN_GRACE: Duration = Duration::from_secs(2);

/// The pause between two tries while the router or the services rejoin.
const RETRY_PAUSE: Duration = Duration::from_millis(100);

/// How long a client with its router waits before asking again once: a link that just
/// dropped is gone or back by then (so "nothing serves" takes this long to be sure).
const SECOND_LOOK: Duration = Duration::from_millis(250);

/// How far a query has got with asking again after "nothing serves" ([`Bus::ask_again`]).
#[derive(Debug, Clone, Copy)]
enum Retry {
    First,
    LookedAgain,
    Rejoined(Instant),
}

/// One query on its way: where it went, when, and how long it may take.
struct Asked<'a> {
    key: &'a str,
    started: Instant,
    timeout: Duration,
}

impl<'a> Asked<'a> {
    /// A query of `key` sent now, with `timeout` to answer.
    fn now(key: &'a str, timeout: Duration) -> Self {
        Asked {
            key,
            started: Instant::now(),
            timeout,
        }
    }

    /// The time this query has left.
    fn left(&self) -> Duration {
        self.timeout.saturating_sub(self.started.elapsed())
    }

    fn timed_out(&self) -> bool {
        self.started.elapsed() + Duration::from_millis(50) >= self.timeout
    }

    fn timeout_error(&self) -> QueryError {
        QueryError::Timeout {
            key: self.key.to_owned(),
            timeout_ms: self.timeout.as_millis() as u64,
        }
    }

    /// Why no reply came: the time ran out, or nothing serves the key.
    fn no_reply(&self) -> QueryError {
        if self.timed_out() {
            self.timeout_error()
        } else {
            QueryError::NoService {
                key: self.key.to_owned(),
            }
        }
    }
}

/// Every answer to a query sent to all, until its replies end or its time is up. Replies that
/// do not decode, or come from a sender that does not serve the key, are logged and left out.
async fn collect_all<Rep: Message>(
    replies: Replies,
    writer: Option<Role>,
    asked: &Asked<'_>,
) -> Vec<Envelope<Rep>> {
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
    let deadline = asked.started + asked.timeout + Duration::from_millis(500);
    let _ = tokio::time::timeout_at(deadline.into(), collect).await;
    out
}

/// One reply: the service's answer, its error reply, or Zenoh's own error.
fn read_reply<Rep: Message>(
    reply: &Reply,
    writer: Option<Role>,
    asked: &Asked<'_>,
) -> Result<Envelope<Rep>, QueryError> {
    match reply.result() {
        Ok(sample) => decode_payload::<Rep>(sample.payload())
            .map_err(QueryError::from)
            .and_then(|env| from_writer(env, writer).map_err(QueryError::WrongSender)),
        Err(err) => match decode_payload::<ServiceError>(err.payload()) {
            Ok(env) => match from_writer(env, writer) {
                Ok(env) => Err(QueryError::Service(env.body)),
                Err(wrong) => Err(QueryError::WrongSender(wrong)),
            },
            // Zenoh itself answers a query that ran out of time with an error reply.
            Err(_) if asked.timed_out() => Err(asked.timeout_error()),
            // Zenoh's own error replies are short text; show no more than a line.
            Err(_) => {
                let bytes = err.payload().to_bytes();
                Err(QueryError::Bus(BusError::Zenoh(
                    String::from_utf8_lossy(&bytes[..bytes.len().min(512)]).into_owned(),
                )))
            }
        },
    }
}

/// Why a query got no usable reply.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    #[error("no reply on {key} within {timeout_ms} ms; the service may be overloaded or stuck")]
    Timeout { key: String, timeout_ms: u64 },
    #[error("nothing serves {key}; is that process running and connected to the same router? (On the secure profile the router also drops queries this identity may not send: `mobileuse secure acl` lists who may query what.)")]
    NoService { key: String },
    #[error("the link to the Zenoh router dropped while asking {key} and did not come back within {timeout_ms} ms; is the router running? (`mobileuse doctor` checks the bus)")]
    RouterLost { key: String, timeout_ms: u64 },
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
                | QueryError::RouterLost { .. }
                | QueryError::Bus(_)
                | QueryError::WrongSender(_)
        )
    }
}
