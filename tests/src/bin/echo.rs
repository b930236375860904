//! A test service for the worker-pool and shutdown tests: serves `Heartbeat -> Heartbeat` on
//! `svc/test/{instance}` behind a liveliness token, answering with its instance name in
//! `note` after `--delay-ms`. `--blocking-ms` and `--stall-worker-ms` make each request hold
//! a blocking thread or an async worker as long, like a handler that runs a long SQLite
//! query or image decode on the right or the wrong kind of thread.

use std::time::Duration;

use clap::Parser;
use mobileuse_protocol::{Heartbeat, Role};

#[derive(Debug, Parser)]
struct Args {
    /// How long each reply takes.
    #[arg(long, default_value_t = 5)]
    delay_ms: u64,
    /// Each request first holds a blocking thread (`spawn_blocking`) this long.
    #[arg(long, default_value_t = 0)]
    blocking_ms: u64,
    /// Each request first holds its async worker thread this long (a bug a role must survive).
    #[arg(long, default_value_t = 0)]
    stall_worker_ms: u64,
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let delay = Duration::from_millis(args.delay_ms);
    let blocking = Duration::from_millis(args.blocking_ms);
    let stall = Duration::from_millis(args.stall_worker_ms);
    mobileuse_runtime::start(
        Role::Test,
        &args.common,
        |_| Ok(()),
        |common, ()| mobileuse_runtime::print_common(common),
        |(), bus, shutdown| async move {
            let me = bus.sender().instance.clone();
            let key = bus.keys().service(Role::Test, &me);
            let note = me.to_string();
            let _service = bus
                .serve::<Heartbeat, Heartbeat, _, _>(&key, move |request| {
                    let note = note.clone();
                    async move {
                        if !blocking.is_zero() {
                            println!("holding a blocking thread for {} ms", blocking.as_millis());
                            let _ =
                                tokio::task::spawn_blocking(move || std::thread::sleep(blocking))
                                    .await;
                        }
                        if !stall.is_zero() {
                            println!("stalling a worker for {} ms", stall.as_millis());
                            std::thread::sleep(stall);
                        }
                        tokio::time::sleep(delay).await;
                        Ok(Heartbeat {
                            seq: request.body.seq,
                            note,
                        })
                    }
                })
                .await?;
            println!("serving {key}");
            shutdown.wait().await;
            Ok(())
        },
    )
    .await
}
