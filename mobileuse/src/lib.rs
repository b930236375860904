//! The `mobileuse` command, the user's front end:
//!
//! - `monitor`: print every message on the bus ([`monitor`]);
//! - `up`: a local stack, a Zenoh router in this process and every role as a child ([`up`]).

pub mod monitor;
pub mod up;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mobileuse_protocol::{Bus, Role};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::CommonArgs;

/// MobileUse: a GUI agent that operates Android phones.
#[derive(Debug, Parser)]
#[command(version, propagate_version = true)]
pub struct Cli {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the messages on the bus, decoded (and liveliness changes).
    Monitor(monitor::MonitorArgs),
    /// Start a local stack: a Zenoh router and every role as a child process.
    Up(up::UpArgs),
}

pub async fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let common = cli.common.resolve(Role::Cli)?;
    if common.print_config {
        println!("{}", mobileuse_runtime::print_common(&common, &()));
        return Ok(ExitCode::SUCCESS);
    }
    let shutdown = Shutdown::new();
    match cli.command {
        Command::Monitor(args) => {
            let bus = tokio::select! {
                bus = Bus::open(&common.bus, Role::Cli, common.instance.clone()) => bus?,
                () = shutdown.wait() => return Ok(ExitCode::SUCCESS),
            };
            monitor::run(&bus, args, shutdown).await?;
        }
        Command::Up(args) => up::run(&common, args, shutdown).await?,
    }
    Ok(ExitCode::SUCCESS)
}
