use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the Explorer on the MobileUse bus: exploration of unfamiliar apps and the knowledge
/// store's retrieval service.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
    #[command(flatten)]
    explorer: mobileuse_explorer::ExplorerArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    mobileuse_runtime::start(
        Role::Explorer,
        &args.common,
        |common| args.explorer.resolve(common),
        mobileuse_explorer::print_config,
        mobileuse_explorer::run,
    )
    .await
}
