//! Worker pool across real processes: two instances of the echo service share requests, and
//! a SIGKILL of one in the middle of a run costs no request.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use futures::stream::{self, StreamExt};
use mobileuse_e2e::{within, Proc, Router};
use mobileuse_protocol::{Heartbeat, Role, WorkerPool};

fn echo(router: &Router, instance: &str, delay_ms: u64) -> Proc {
    Proc::spawn(
        "mobileuse-test-echo",
        &[
            "--connect",
            &router.endpoint,
            "--instance",
            instance,
            "--delay-ms",
            &delay_ms.to_string(),
        ],
    )
}

async fn run_requests(
    pool: Arc<WorkerPool>,
    range: std::ops::Range<u64>,
    concurrency: usize,
) -> Vec<(u64, String)> {
    stream::iter(range)
        .map(|seq| {
            let pool = pool.clone();
            async move {
                let served = pool
                    .request::<Heartbeat, Heartbeat>(
                        Heartbeat {
                            seq,
                            note: String::new(),
                        },
                        Duration::from_secs(2),
                    )
                    .await
                    .unwrap_or_else(|e| panic!("request {seq} failed: {e}"));
                assert_eq!(served.reply.body.seq, seq, "reply matches its request");
                assert_eq!(served.reply.body.note, served.instance.as_str());
                (seq, served.instance.to_string())
            }
        })
        .buffer_unordered(concurrency)
        .collect()
        .await
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_instances_share_and_survive_a_kill() {
    let router = Router::start().await;
    let mut a = echo(&router, "echo-a", 10);
    let mut b = echo(&router, "echo-b", 10);
    a.wait_for_line("serving", 20).await;
    b.wait_for_line("serving", 20).await;

    let caller = router.client(Role::Cli, "caller").await;
    let pool = Arc::new(
        within(10, "pool", WorkerPool::new(&caller, Role::Test))
            .await
            .unwrap(),
    );
    assert!(
        pool.wait_for(2, Duration::from_secs(10)).await,
        "both instances seen alive"
    );

    // 200 requests, 8 at a time: both instances get a share.
    let results = within(60, "200 requests", run_requests(pool.clone(), 0..200, 8)).await;
    assert_eq!(results.len(), 200);
    let mut share: BTreeMap<String, usize> = BTreeMap::new();
    for (_, instance) in &results {
        *share.entry(instance.clone()).or_default() += 1;
    }
    assert_eq!(share.len(), 2, "both instances served: {share:?}");
    assert!(
        share.values().all(|n| *n >= 40),
        "work is spread: {share:?}"
    );

    // 200 more; instance a is SIGKILLed after the run has started. Every request is answered.
    let killer = {
        let pid = a.pid();
        tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(100)).await;
            assert!(mobileuse_runtime::process::kill(pid), "SIGKILL delivered");
        })
    };
    let results = within(
        90,
        "200 requests with a kill",
        run_requests(pool.clone(), 200..400, 8),
    )
    .await;
    killer.await.unwrap();
    assert_eq!(results.len(), 200, "every request answered");
    // The kill really came mid-run: a served the start of it, b alone the end.
    let by_a = results.iter().filter(|(_, i)| i == "echo-a").count();
    assert!(by_a > 0, "a was killed before the run started");
    assert!(
        results
            .iter()
            .filter(|(seq, _)| *seq >= 380)
            .all(|(_, i)| i == "echo-b"),
        "requests after the kill went to b"
    );
    let _ = within(10, "a reaped", a.child.wait()).await;
    assert!(
        pool.wait_for(1, Duration::from_secs(5)).await
            && !pool.live().iter().any(|i| i.as_str() == "echo-a"),
        "the killed instance left the pool: {:?}",
        pool.live()
    );
    assert!(b.terminate(5).await.success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn absent_role_fails_at_once() {
    let router = Router::start().await;
    let caller = router.client(Role::Cli, "caller").await;
    let pool = WorkerPool::new(&caller, Role::Progressor).await.unwrap();
    let started = std::time::Instant::now();
    let err = pool
        .request::<Heartbeat, Heartbeat>(
            Heartbeat {
                seq: 1,
                note: String::new(),
            },
            Duration::from_secs(5),
        )
        .await
        .unwrap_err();
    assert!(
        matches!(err, mobileuse_protocol::PoolError::NoInstance { .. }),
        "{err}"
    );
    assert!(
        started.elapsed() < Duration::from_millis(500),
        "skipped without waiting"
    );
}
