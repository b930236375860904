use clap::Parser;
use mobileuse_reflectors::{ReflectorConfig, ReflectorKind};

/// Runs one reflector (action, trajectory or global) on the MobileUse bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Which reflector to run.
    #[arg(long, value_enum, env = "MOBILEUSE_REFLECTOR_ROLE")]
    role: ReflectorKind,
    #[command(flatten)]
    common: mobileuse_runtime::CommonArgs,
}

#[tokio::main(flavor = "multi_thread")]
async fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let kind = args.role;
    mobileuse_runtime::start(
        kind.level().role(),
        &args.common,
        |_| Ok(ReflectorConfig { kind }),
        |common, config| {
            format!(
                "reflector = {:?}\n{}",
                config.kind,
                mobileuse_runtime::print_common(common, &())
            )
        },
        mobileuse_reflectors::run,
    )
    .await
}
