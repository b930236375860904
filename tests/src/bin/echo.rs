//! A test service for the worker-pool tests: serves `Heartbeat -> Heartbeat` on
//! `svc/test/{instance}` behind a liveliness token, answering with its instance name in
//! `note` after `--delay-ms`.

use std::time::Duration;

use clap::Parser;
use mobileuse_protocol::{Heartbeat, Role};

#[derive(Debug, Parser)]
struct Args {
    /// How long each reply takes.
    #[arg(long, default_value_t = 5)]
    delay_ms: u64,
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let delay = Duration::from_millis(args.delay_ms);
    mobileuse_runtime::start(
        Role::Test,
        &args.common,
        |_| Ok(()),
        mobileuse_runtime::print_common,
        |(), bus, shutdown| async move {
            let me = bus.sender().instance.clone();
            let key = bus.keys().service(Role::Test, &me);
            let note = me.to_string();
            let _service = bus
                .serve::<Heartbeat, Heartbeat, _, _>(&key, move |request| {
                    let note = note.clone();
                    async move {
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
