use clap::Parser;
use mobileuse_protocol::Role;

/// Runs the Operator on the MobileUse bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
    #[command(flatten)]
    operator: mobileuse_operator::OperatorArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    mobileuse_runtime::start(
        Role::Operator,
        &args.common,
        |common| args.operator.resolve(common),
        mobileuse_operator::print_config,
        mobileuse_operator::run,
    )
    .await
}
