use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the Progressor on the MobileUse bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
    #[command(flatten)]
    progressor: mobileuse_progressor::ProgressorArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    mobileuse_runtime::start(
        Role::Progressor,
        &args.common,
        |common| args.progressor.resolve(common),
        mobileuse_progressor::print_config,
        mobileuse_progressor::run,
    )
    .await
}
