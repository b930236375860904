use clap::Parser;
use mobileuse_reflectors::ReflectorArgs;

/// Runs one reflector (action, trajectory or global) on the MobileUse bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    #[command(flatten)]
    reflector: ReflectorArgs,
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    mobileuse_runtime::start(
        args.reflector.role.level().role(),
        &args.common,
        |common| args.reflector.resolve(common),
        mobileuse_reflectors::print_config,
        mobileuse_reflectors::run,
    )
    .await
}
