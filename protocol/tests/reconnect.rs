//! A client that loses its router on a real bus (a router, a service and a caller on
//! loopback, the caller's link through a TCP relay that can drop it): a query asked as the
//! link drops waits for Zenoh to reconnect and is answered then, where it used to fail at
//! once with "nothing serves" (how a TLS link that Zenoh closed mid-task ended a task); one
//! asked while the router restarts is answered by the service through the new router; a
//! router that never comes back is said to be lost at the query's deadline; and with the
//! router there, a key nobody serves is still answered at once.

use std::time::{Duration, Instant};

use mobileuse_protocol::{
    Bus, BusConfig, Envelope, Heartbeat, InstanceId, Mode, QueryError, Role, Service,
};
use mobileuse_test_support::{free_port, within};

const STEP_S: u64 = 20;

fn config(mode: Mode, endpoint: &str) -> BusConfig {
    let (connect, listen) = match mode {
        Mode::Router => (vec![], vec![endpoint.to_owned()]),
        _ => (vec![endpoint.to_owned()], vec![]),
    };
    BusConfig {
        mode,
        connect,
        listen,
        zenoh_config: None,
        root: "reconnect".to_owned(),
        multicast_scouting: false,
        identity: None,
        secure_router: None,
    }
}

async fn open(mode: Mode, endpoint: &str, name: &str) -> Bus {
    within(
        STEP_S,
        "a bus",
        Bus::open(
            &config(mode, endpoint),
            Role::Test,
            InstanceId::new(name).unwrap(),
        ),
    )
    .await
    .unwrap_or_else(|e| panic!("{name} opens: {e}"))
}

/// A router on `endpoint`, a client of it serving `Heartbeat` echoes, and a client that asks,
/// connected through `caller_endpoint`.
async fn stack(endpoint: &str, caller_endpoint: &str) -> (Bus, Server, Bus, String) {
    let router = open(Mode::Router, endpoint, "router").await;
    let server = open(Mode::Client, endpoint, "server").await;
    let key = server
        .keys()
        .service(Role::Test, &InstanceId::new("echo").unwrap());
    let service = server
        .serve(&key, |request: Envelope<Heartbeat>| async move {
            Ok(request.body)
        })
        .await
        .unwrap();
    let caller = open(Mode::Client, caller_endpoint, "caller").await;
    // The service's declaration reaches the router a moment after `serve` returns.
    within(STEP_S, "the first echo", async {
        while echo(&caller, &key, 1, Duration::from_secs(5))
            .await
            .is_err()
        {
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    })
    .await;
    (router, Server(server, service), caller, key)
}

/// The serving client and its service; dropping the bus would close its session.
struct Server(#[allow(dead_code)] Bus, #[allow(dead_code)] Service);

async fn echo(caller: &Bus, key: &str, seq: u64, timeout: Duration) -> Result<u64, QueryError> {
    caller
        .query::<Heartbeat, Heartbeat>(
            key,
            Heartbeat {
                seq,
                note: String::new(),
            },
            timeout,
        )
        .await
        .map(|reply| reply.body.seq)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_query_asked_while_the_router_restarts_is_answered_once_it_is_back() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let (router, _server, caller, key) = stack(&endpoint, &endpoint).await;

    // The router goes away; a new one takes its place 800 ms later, and the service and the
    // caller reconnect to it.
    router.close().await;
    let restart = {
        let endpoint = endpoint.clone();
        tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(800)).await;
            open(Mode::Router, &endpoint, "router-again").await
        })
    };
    let asked = Instant::now();
    let reply = echo(&caller, &key, 2, Duration::from_secs(15)).await;
    assert_eq!(
        reply.unwrap(),
        2,
        "asked while the router was gone, answered once it was back"
    );
    assert!(
        asked.elapsed() >= Duration::from_millis(700) && asked.elapsed() < Duration::from_secs(8),
        "answered after the restart, not at the deadline: {:?}",
        asked.elapsed()
    );
    let _router = restart.await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_router_that_does_not_come_back_is_said_to_be_lost_at_the_deadline() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let (router, _server, caller, key) = stack(&endpoint, &endpoint).await;

    router.close().await;
    // Until the caller's session has seen its router go, a query may still be sent into the
    // closing link and come back with nothing; ask until the answer is about the router.
    let gone = Instant::now();
    let (err, took) = loop {
        let asked = Instant::now();
        match echo(&caller, &key, 2, Duration::from_secs(2)).await {
            Err(QueryError::NoService { .. }) if gone.elapsed() < Duration::from_secs(5) => {}
            Err(err) => break (err, asked.elapsed()),
            Ok(seq) => panic!("answered {seq} with the router gone"),
        }
    };
    assert!(matches!(err, QueryError::RouterLost { .. }), "{err:?}");
    let text = err.to_string();
    assert!(
        text.contains("link to the Zenoh router dropped") && text.contains("2000 ms"),
        "{text}"
    );
    assert!(
        took >= Duration::from_millis(1800) && took < Duration::from_secs(4),
        "said at the deadline: {took:?}"
    );
}

/// A TCP relay from a port of its own to `target`; `cut` drops every connection through it
/// (a network blip), `cut_for` also refuses new ones for a while (a longer outage).
struct Relay {
    port: u16,
    /// Until when connections are refused; every change drops those open.
    down_until: tokio::sync::watch::Sender<Instant>,
}

impl Relay {
    async fn start(target: std::net::SocketAddr) -> Relay {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let port = listener.local_addr().unwrap().port();
        let (down_until, cuts) = tokio::sync::watch::channel(Instant::now());
        tokio::spawn(async move {
            while let Ok((mut inbound, _)) = listener.accept().await {
                let mut cuts = cuts.clone();
                if *cuts.borrow_and_update() > Instant::now() {
                    continue; // refused: dropping it closes it
                }
                tokio::spawn(async move {
                    let Ok(mut outbound) = tokio::net::TcpStream::connect(target).await else {
                        return;
                    };
                    tokio::select! {
                        _ = tokio::io::copy_bidirectional(&mut inbound, &mut outbound) => {}
                        _ = cuts.changed() => {}
                    }
                });
            }
        });
        Relay { port, down_until }
    }

    fn cut(&self) {
        self.cut_for(Duration::ZERO);
    }

    fn cut_for(&self, down: Duration) {
        self.down_until.send_replace(Instant::now() + down);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_query_asked_as_the_link_drops_is_answered_once_the_link_is_back() {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let relay = Relay::start(format!("127.0.0.1:{port}").parse().unwrap()).await;
    let via_relay = format!("tcp/127.0.0.1:{}", relay.port);
    let (_router, _server, caller, key) = stack(&endpoint, &via_relay).await;

    // The caller's link to the router drops; it is asked at once. Until Zenoh has the link
    // back, nothing serves anything: the query waits for it instead of failing.
    relay.cut();
    let asked = Instant::now();
    let reply = echo(&caller, &key, 2, Duration::from_secs(10)).await;
    assert_eq!(
        reply.unwrap(),
        2,
        "asked as the link dropped, answered once it was back"
    );
    assert!(
        asked.elapsed() < Duration::from_secs(5),
        "answered soon after the link came back, not at the deadline: {:?}",
        asked.elapsed()
    );
    assert_eq!(
        echo(&caller, &key, 3, Duration::from_secs(5))
            .await
            .unwrap(),
        3
    );

    // The same for a query sent to every service of a key.
    tokio::time::sleep(Duration::from_secs(2)).await; // past the rejoin grace
    relay.cut();
    let all = caller
        .query_all::<Heartbeat, Heartbeat>(
            &key,
            Heartbeat {
                seq: 4,
                note: String::new(),
            },
            Duration::from_secs(5),
        )
        .await
        .unwrap();
    assert_eq!(
        all.iter().map(|r| r.body.seq).collect::<Vec<_>>(),
        [4],
        "asked every service as the link dropped"
    );

    // With the router there, a key nobody serves is still said at once.
    tokio::time::sleep(Duration::from_secs(2)).await; // past the rejoin grace
    let unserved = caller
        .keys()
        .service(Role::Test, &InstanceId::new("nobody").unwrap());
    let asked = Instant::now();
    let err = echo(&caller, &unserved, 5, Duration::from_secs(10))
        .await
        .unwrap_err();
    assert!(
        matches!(err, QueryError::NoService { .. }),
        "nothing serves it: {err}"
    );
    assert!(
        asked.elapsed() < Duration::from_secs(2),
        "said at once: {:?}",
        asked.elapsed()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_message_published_while_the_link_is_down_arrives_once_it_is_back() {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let relay = Relay::start(format!("127.0.0.1:{port}").parse().unwrap()).await;
    let via_relay = format!("tcp/127.0.0.1:{}", relay.port);
    let (_router, server, caller, _) = stack(&endpoint, &via_relay).await;
    let key = caller.keys().root().to_owned() + "/test/published";
    let heard = server.0.subscribe::<Heartbeat>(&key).await.unwrap();
    let hear = |seq: u64| {
        let heard = &heard;
        async move {
            loop {
                let (_, message) = heard.recv().await.expect("subscribed");
                if message.unwrap().body.seq == seq {
                    return;
                }
            }
        }
    };
    let beat = |seq| Heartbeat {
        seq,
        note: String::new(),
    };
    // The subscription reaches the router a moment after `subscribe` returns.
    within(STEP_S, "the first message", async {
        loop {
            caller.publish(&key, beat(1)).await.unwrap();
            if tokio::time::timeout(Duration::from_millis(200), hear(1))
                .await
                .is_ok()
            {
                return;
            }
        }
    })
    .await;

    // The caller's link drops and stays down for a second; it publishes meanwhile.
    relay.cut_for(Duration::from_secs(1));
    tokio::time::sleep(Duration::from_millis(200)).await; // it has seen the link go
    let published = Instant::now();
    caller.publish(&key, beat(2)).await.unwrap();
    assert!(
        published.elapsed() >= Duration::from_millis(500),
        "the publication waited for the router: {:?}",
        published.elapsed()
    );
    within(5, "the message published while the link was down", hear(2)).await;
}
