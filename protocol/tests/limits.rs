//! The size limits on a real bus (a router and a client on loopback): an oversized request
//! is answered `BadRequest` with the limit and never reaches the handler (nor the decoder: the
//! payload here is not even MessagePack), one at the limit is served, a field over its limit
//! is refused after decoding, and subscriptions and watches refuse oversized samples unread.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_protocol::limits::{self, MAX_INSTRUCTION_CHARS, MAX_PUBLISHED_BYTES};
use mobileuse_protocol::{
    decode, encode, Bus, BusConfig, BusEvent, DecodeError, Envelope, ErrorCode, Heartbeat,
    InstanceId, KnowledgeQuery, KnowledgeReply, Mode, QueryError, Role, Sender, Service, TaskEvent,
};

use mobileuse_test_support::{free_port, within};

/// The deadline of one step, in seconds.
const STEP_S: u64 = 10;
const STEP: Duration = Duration::from_secs(STEP_S);

/// A router-mode bus serving, a client bus of it, and a raw Zenoh session of the same router
/// for putting bytes that are not an envelope.
async fn buses(root: &str) -> (Bus, Bus, zenoh::Session) {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let config = |mode, connect: Vec<String>, listen: Vec<String>| BusConfig {
        mode,
        connect,
        listen,
        zenoh_config: None,
        root: root.to_owned(),
        multicast_scouting: false,
        identity: None,
        secure_router: None,
    };
    let server = within(
        STEP_S,
        "router",
        Bus::open(
            &config(Mode::Router, vec![], vec![endpoint.clone()]),
            Role::Test,
            InstanceId::new("server").unwrap(),
        ),
    )
    .await
    .unwrap();
    let client = within(
        STEP_S,
        "client",
        Bus::open(
            &config(Mode::Client, vec![endpoint.clone()], vec![]),
            Role::Cli,
            InstanceId::new("client").unwrap(),
        ),
    )
    .await
    .unwrap();
    let raw = config(Mode::Client, vec![endpoint], vec![])
        .zenoh_config()
        .unwrap();
    let raw = within(STEP_S, "raw session", async { zenoh::open(raw).await })
        .await
        .unwrap();
    (server, client, raw)
}

/// Serves `Heartbeat` and `KnowledgeQuery` on `svc/test/...`, counting the calls that reach
/// the handlers.
async fn serve_counted(
    server: &Bus,
    calls: Arc<AtomicUsize>,
) -> (String, String, Service, Service) {
    let heartbeat_key = server
        .keys()
        .service(Role::Test, &InstanceId::new("heartbeat").unwrap());
    let knowledge_key = server.keys().knowledge_query();
    let c = calls.clone();
    let heartbeat = server
        .serve(&heartbeat_key, move |request: Envelope<Heartbeat>| {
            c.fetch_add(1, Ordering::SeqCst);
            // The note's length only: the reply must fit its own limit.
            let body = Heartbeat {
                seq: request.body.seq,
                note: request.body.note.len().to_string(),
            };
            async move { Ok(body) }
        })
        .await
        .unwrap();
    // knowledge/** is written by the knowledge role only: replies from anyone else are dropped.
    let knowledge = server
        .as_role(Role::Knowledge)
        .serve(&knowledge_key, move |_: Envelope<KnowledgeQuery>| {
            calls.fetch_add(1, Ordering::SeqCst);
            async move { Ok(KnowledgeReply { items: Vec::new() }) }
        })
        .await
        .unwrap();
    (heartbeat_key, knowledge_key, heartbeat, knowledge)
}

/// Sends `payload` as it is to `key` and returns the service error it gets back.
async fn raw_query_error(
    raw: &zenoh::Session,
    key: &str,
    payload: Vec<u8>,
) -> mobileuse_protocol::ServiceError {
    let replies = raw.get(key).payload(payload).timeout(STEP).await.unwrap();
    let reply = within(STEP_S, "reply", replies.recv_async()).await.unwrap();
    let error = reply.result().expect_err("an error reply");
    decode::<mobileuse_protocol::ServiceError>(&error.payload().to_bytes())
        .expect("a ServiceError")
        .body
}

/// A Heartbeat whose envelope is exactly `bytes` long.
fn heartbeat_of_size(bytes: usize) -> Heartbeat {
    let sender = Sender {
        role: Role::Cli,
        instance: InstanceId::new("client").unwrap(),
    };
    // Long enough that its MessagePack length header (str16) no longer grows.
    let mut note = "n".repeat(300);
    loop {
        let env = Envelope::new(
            sender.clone(),
            Heartbeat {
                seq: 1,
                note: note.clone(),
            },
        );
        let len = encode(&env).unwrap().len();
        if len >= bytes {
            assert_eq!(len, bytes, "the target is over what a str16 note reaches");
            return env.body;
        }
        note.push_str(&"n".repeat(bytes - len));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn oversized_requests_are_refused_unread_with_the_limit() {
    let (server, client, raw) = buses("limits-serve").await;
    let calls = Arc::new(AtomicUsize::new(0));
    let (heartbeat_key, knowledge_key, _h, _k) = serve_counted(&server, calls.clone()).await;

    // 20 MB that are not even MessagePack: a decoder would say "not a MobileUse envelope".
    let max = limits::max_bytes::<KnowledgeQuery>();
    let started = Instant::now();
    let error = raw_query_error(&raw, &knowledge_key, vec![0xc1; 20 * 1024 * 1024]).await;
    assert_eq!(error.code, ErrorCode::BadRequest);
    assert_eq!(
        error.message,
        format!(
            "a KnowledgeQuery may be at most {max} bytes; got {}; shorten the instruction",
            20 * 1024 * 1024
        )
    );
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );

    // One byte over a Heartbeat's limit, garbage again: the limit, not a decode error.
    let max = limits::max_bytes::<Heartbeat>();
    let error = raw_query_error(&raw, &heartbeat_key, vec![0xc1; max + 1]).await;
    assert_eq!(error.code, ErrorCode::BadRequest);
    assert!(
        error
            .message
            .contains(&format!("at most {max} bytes; got {}", max + 1)),
        "{}",
        error.message
    );
    // At the limit, garbage is read, and found not to be an envelope.
    let error = raw_query_error(&raw, &heartbeat_key, vec![0xc1; max]).await;
    assert!(
        error.message.contains("not a MobileUse envelope"),
        "{}",
        error.message
    );
    assert_eq!(
        calls.load(Ordering::SeqCst),
        0,
        "no handler saw any of these"
    );

    // A real message exactly at the limit is served; one byte more is refused.
    let at_limit = heartbeat_of_size(max);
    let echoed = within(
        STEP_S,
        "query at the limit",
        client.query::<Heartbeat, Heartbeat>(&heartbeat_key, at_limit.clone(), STEP),
    )
    .await
    .expect("a request at the limit is served");
    assert_eq!(echoed.body.note, at_limit.note.len().to_string());
    let over = heartbeat_of_size(max + 1);
    match within(
        STEP_S,
        "query over the limit",
        client.query::<Heartbeat, Heartbeat>(&heartbeat_key, over, STEP),
    )
    .await
    {
        Err(QueryError::Service(e)) => {
            assert_eq!(e.code, ErrorCode::BadRequest);
            assert!(
                e.message.contains(&format!("got {}", max + 1)),
                "{}",
                e.message
            );
        }
        other => panic!("expected BadRequest, got {other:?}"),
    }
    assert_eq!(calls.load(Ordering::SeqCst), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_field_over_its_limit_is_refused_after_decoding() {
    let (server, client, _raw) = buses("limits-fields").await;
    let calls = Arc::new(AtomicUsize::new(0));
    let (_, knowledge_key, _h, _k) = serve_counted(&server, calls.clone()).await;
    let query = |n: usize| KnowledgeQuery {
        instruction: "a".repeat(n),
        app: None,
        limit: 5,
    };
    within(
        STEP_S,
        "query at the field limit",
        client.query::<KnowledgeQuery, KnowledgeReply>(
            &knowledge_key,
            query(MAX_INSTRUCTION_CHARS),
            STEP,
        ),
    )
    .await
    .expect("an instruction at the limit is served");
    let refused = within(
        STEP_S,
        "query over the field limit",
        client.query::<KnowledgeQuery, KnowledgeReply>(
            &knowledge_key,
            query(MAX_INSTRUCTION_CHARS + 1),
            STEP,
        ),
    )
    .await;
    match refused {
        Err(QueryError::Service(e)) => {
            assert_eq!(e.code, ErrorCode::BadRequest);
            assert_eq!(
                e.message,
                format!(
                    "a KnowledgeQuery's instruction may be at most {MAX_INSTRUCTION_CHARS} \
                     characters; got {}; shorten the instruction",
                    MAX_INSTRUCTION_CHARS + 1
                )
            );
        }
        other => panic!("expected BadRequest, got {other:?}"),
    }
    assert_eq!(calls.load(Ordering::SeqCst), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn subscriptions_and_watches_refuse_oversized_samples_unread() {
    let (server, client, raw) = buses("limits-sub").await;
    let key = server.keys().all_task_events();
    let subscription = client.subscribe::<TaskEvent>(&key).await.unwrap();
    let watch = client.watch(&key).await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let put_key = key.replace('*', "task-big");
    let max = limits::max_bytes::<TaskEvent>();
    assert!(max < MAX_PUBLISHED_BYTES);
    // Over a TaskEvent's limit, under what a watch accepts; then over both.
    for size in [max + 1, MAX_PUBLISHED_BYTES + 1] {
        raw.put(&put_key, vec![0xc1u8; size])
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await
            .unwrap();
    }
    for size in [max + 1, MAX_PUBLISHED_BYTES + 1] {
        let (_, message) = within(STEP_S, "subscription", subscription.recv())
            .await
            .unwrap();
        match message {
            Err(DecodeError::TooLarge(e)) => {
                assert!(e.to_string().contains(&format!("got {size}")), "{e}")
            }
            other => panic!("expected TooLarge, got {other:?}"),
        }
    }
    // The watch reads the first (and finds garbage), but not the second.
    let mut seen = Vec::new();
    while seen.len() < 2 {
        if let Some(BusEvent::Message { message, .. }) = within(STEP_S, "watch", watch.recv()).await
        {
            seen.push(message);
        }
    }
    assert!(
        matches!(seen[0], Err(DecodeError::Malformed(_))),
        "{:?}",
        seen[0]
    );
    assert!(
        matches!(seen[1], Err(DecodeError::TooLarge(_))),
        "{:?}",
        seen[1]
    );
}
