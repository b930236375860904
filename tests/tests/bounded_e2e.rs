//! Bounded work end to end: a 20 MB knowledge query to a running explorer and a 50 MB
//! action to a running device bridge are refused at once with `BadRequest`, both still
//! answer normal requests right after and stop within 2 s of SIGTERM; and a role whose
//! request holds a blocking thread, or even every async worker, still exits within 2 s of
//! SIGTERM. (Long `type` texts: `device-bridge/tests/actions.rs`.)

use std::path::PathBuf;
use std::time::{Duration, Instant};

use mobileuse_e2e::{knowledge, within, PhoneRig, Proc, Router};
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, ActionStatus, DeviceSerial, ErrorCode,
    Heartbeat, InstanceId, KnowledgeQuery, KnowledgeReply, QueryError, Role, SettleOptions,
};

const MB: usize = 1024 * 1024;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mobileuse-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Asserts `result` is a `BadRequest` whose message contains `needle`; returns the message.
fn bad_request<T: std::fmt::Debug>(result: Result<T, QueryError>, needle: &str) -> String {
    match result {
        Err(QueryError::Service(error)) => {
            assert_eq!(error.code, ErrorCode::BadRequest, "{error}");
            assert!(error.message.contains(needle), "{}", error.message);
            error.message
        }
        other => panic!("expected a BadRequest, got {other:?}"),
    }
}

/// SIGTERM, and the exit must come within 2 s.
async fn stops_within_2_s(proc: &mut Proc) -> std::process::ExitStatus {
    let started = Instant::now();
    let status = proc.terminate(2).await;
    assert!(
        started.elapsed() < Duration::from_secs(2),
        "{} took {:?} to stop",
        proc.name,
        started.elapsed()
    );
    status
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn oversized_requests_are_refused_at_once_and_the_roles_still_serve_and_stop() {
    let router = Router::start().await;
    let mut rig = PhoneRig::start(&router).await;
    let dir = temp_dir("bounded");
    let db = dir.join("knowledge.sqlite");
    let tips = dir.join("tips.json");
    std::fs::write(&tips, r#"{"Notes": "New notes start with the + button."}"#).unwrap();
    let mut import = knowledge(&db, &["import", tips.to_str().unwrap()]);
    assert!(within(30, "knowledge import", import.child.wait())
        .await
        .unwrap()
        .success());
    // No model: exploration is refused, knowledge is served.
    let mut explorer = Proc::spawn(
        "mobileuse-explorer",
        &[
            "--connect",
            &router.endpoint,
            "--instance",
            "explorer-bounded",
            "--knowledge-db",
            db.to_str().unwrap(),
        ],
    );
    explorer.wait_for_line("explorer serving", 30).await;
    let client = router.client(Role::Cli, "bounded-client").await;
    let keys = client.keys().clone();

    // 20 MB of instruction: refused with the limit, without being read.
    let started = Instant::now();
    let huge = client
        .query::<KnowledgeQuery, KnowledgeReply>(
            &keys.knowledge_query(),
            KnowledgeQuery {
                instruction: "remember the milk ".repeat(20 * MB / 18),
                app: None,
                limit: 5,
            },
            Duration::from_secs(20),
        )
        .await;
    let message = bad_request(huge, "a KnowledgeQuery may be at most 65536 bytes; got");
    assert!(message.contains("shorten the instruction"), "{message}");
    let refused_in = started.elapsed();
    assert!(refused_in < Duration::from_secs(2), "took {refused_in:?}");

    // Under the byte limit but over the instruction limit: refused after decoding.
    let long = client
        .query::<KnowledgeQuery, KnowledgeReply>(
            &keys.knowledge_query(),
            KnowledgeQuery {
                instruction: "a".repeat(9000),
                app: None,
                limit: 5,
            },
            Duration::from_secs(5),
        )
        .await;
    bad_request(
        long,
        "a KnowledgeQuery's instruction may be at most 8192 characters; got 9000",
    );

    // The explorer still answers at once.
    let started = Instant::now();
    let reply = client
        .query::<KnowledgeQuery, KnowledgeReply>(
            &keys.knowledge_query(),
            KnowledgeQuery {
                instruction: "Create a note".into(),
                app: None,
                limit: 5,
            },
            Duration::from_secs(5),
        )
        .await
        .expect("a normal query is answered");
    assert_eq!(reply.body.items.len(), 1, "{:?}", reply.body);
    assert!(reply.body.items[0].item.text.contains("+ button"));
    assert!(started.elapsed() < Duration::from_secs(2));

    // 50 MB on device/{serial}/act: refused, nothing typed.
    let device = DeviceSerial::new(rig.serial.clone()).unwrap();
    let started = Instant::now();
    let huge = client
        .query::<ActionRequest, ActionOutcome>(
            &keys.act(&device),
            ActionRequest {
                action_id: ActionId::new("bounded.huge").unwrap(),
                action: Action::Type {
                    text: "x".repeat(50 * MB),
                },
                settle: SettleOptions::default(),
                then_encode: None,
            },
            Duration::from_secs(20),
        )
        .await;
    bad_request(huge, "an ActionRequest may be at most 131072 bytes; got");
    let refused_in = started.elapsed();
    assert!(refused_in < Duration::from_secs(2), "took {refused_in:?}");

    // The bridge still acts: open Notes.
    let outcome = client
        .query::<ActionRequest, ActionOutcome>(
            &keys.act(&device),
            ActionRequest {
                action_id: ActionId::new("bounded.open").unwrap(),
                action: Action::Open {
                    text: "Notes".into(),
                },
                settle: SettleOptions::default(),
                then_encode: None,
            },
            Duration::from_secs(20),
        )
        .await
        .expect("a normal action is answered");
    assert_eq!(outcome.body.status, ActionStatus::Executed, "{outcome:?}");
    let state = rig.state().await;
    assert_eq!(state["foreground"], "com.simphone.notes", "{state}");

    let status = stops_within_2_s(&mut explorer).await;
    assert!(status.success(), "explorer: {status}");
    let status = stops_within_2_s(&mut rig.bridge).await;
    assert!(status.success(), "bridge: {status}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn echo(router: &Router, instance: &str, flag: &str, ms: &str) -> Proc {
    Proc::spawn(
        "mobileuse-test-echo",
        &[
            "--connect",
            &router.endpoint,
            "--instance",
            instance,
            flag,
            ms,
        ],
    )
}

/// A request that holds a blocking thread (or, worse, an async worker) for 30 s does not keep
/// the process alive after SIGTERM: without a bound, the runtime would wait for it.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_busy_role_still_stops_within_2_s_of_sigterm() {
    let router = Router::start().await;
    let client = router.client(Role::Cli, "busy-client").await;
    for (instance, flag, requests) in [
        ("echo-blocking", "--blocking-ms", 1),
        // More requests than the process has workers: every worker is stalled.
        ("echo-stalled", "--stall-worker-ms", 8),
    ] {
        let mut echo = echo(&router, instance, flag, "30000");
        echo.wait_for_line("serving", 20).await;
        let key = client
            .keys()
            .service(Role::Test, &InstanceId::new(instance).unwrap());
        for seq in 0..requests {
            let client = client.clone();
            let key = key.clone();
            // Until the router knows the new queryable, a query finds nothing: try again.
            tokio::spawn(async move {
                while let Err(QueryError::NoService { .. }) = client
                    .query::<Heartbeat, Heartbeat>(
                        &key,
                        Heartbeat {
                            seq,
                            note: String::new(),
                        },
                        Duration::from_secs(40),
                    )
                    .await
                {
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
            });
        }
        echo.wait_for_line(
            if flag == "--blocking-ms" {
                "holding"
            } else {
                "stalling"
            },
            10,
        )
        .await;
        tokio::time::sleep(Duration::from_millis(300)).await;
        stops_within_2_s(&mut echo).await;
    }
}
