use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the Progressor on the MobileUse bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    mobileuse_runtime::start(
        Role::Progressor,
        &args.common,
        |_| Ok(()),
        mobileuse_runtime::print_common,
        mobileuse_progressor::run,
    )
    .await
}
