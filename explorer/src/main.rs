use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the Explorer on the MobileUse bus.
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
        Role::Explorer,
        &args.common,
        |_| Ok(()),
        mobileuse_runtime::print_common,
        mobileuse_explorer::run,
    )
    .await
}
