//! The `mobileuse` command, the user's front end:
//!
//! - `demo`: the simulated phone, the stack and a built-in plan-playing model, one task
//!   shown end to end, then everything stopped ([`demo`], on [`sim`]);
//! - `doctor`: one line per thing a setup needs, OK / WARN / FAIL with the fix ([`doctor`]);
//! - `monitor`: print every message on the bus ([`monitor`]);
//! - `up`: a local stack, a Zenoh router in this process and every role as a child ([`up`]);
//! - `devices`, `act`, `screenshot`: the phones the bridges serve, one action by hand, one
//!   frame to a file ([`devices`], [`act`], [`screenshot`]);
//! - `explore`: one exploration of an app, and what it learned ([`explore`]);
//! - `knowledge`: list, search, import and export the knowledge store ([`knowledge`]);
//! - `models check`: one screenshot to a model server, and what its reply parses to in the
//!   chosen (or `auto`) family ([`models`]);
//! - `runs list|show|rm`, `report`, `replay`: the recorder's run records, one HTML report of
//!   one run or two side by side, a run's device actions again on a phone ([`runs`],
//!   [`report`], [`replay`]);
//! - `console`: the web console on 127.0.0.1:7860: phones, a task form, live steps, cancel,
//!   the run history with reports, knowledge search ([`console`]);
//! - `secure`: the secure profile's certificates, passwords and access-control list
//!   ([`secure`]).

pub mod act;
pub mod cancel;
pub mod console;
pub mod demo;
pub mod devices;
pub mod doctor;
pub mod eval;
pub mod explore;
pub mod follow;
pub mod knowledge;
pub mod models;
pub mod monitor;
pub mod replay;
pub mod report;
pub mod run;
pub mod runs;
pub mod screenshot;
pub mod secure;
pub mod sim;
pub mod up;

use std::process::ExitCode;
use std::time::Duration;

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
    /// Seconds a command waits for the router before it says how to start one.
    #[arg(
        long = "wait",
        global = true,
        default_value_t = 10,
        env = "MOBILEUSE_WAIT_S"
    )]
    pub wait_s: u64,
    /// More log lines: -v shows Zenoh's own warnings and debug lines, -vv everything at
    /// debug (`RUST_LOG`, when set, wins).
    #[arg(short = 'v', long = "verbose", global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// See the agent at work: a simulated phone, the stack and a built-in model, one task.
    Demo(demo::DemoArgs),
    /// Check the setup: adb, phones, the ADB keyboard, the model, the router, the store.
    Doctor(doctor::DoctorArgs),
    /// Print the messages on the bus, decoded (and liveliness changes).
    Monitor(monitor::MonitorArgs),
    /// Start a local stack: a Zenoh router and every role as a child process.
    Up(up::UpArgs),
    /// Serve the web console: phones, a task form, live steps, history, reports, knowledge.
    Console(console::ConsoleArgs),
    /// Run a task: submit it to an operator and follow its steps until it ends.
    Run(run::RunArgs),
    /// Watch a task someone else started: its steps so far, then the live ones until it ends.
    Follow(follow::FollowArgs),
    /// Stop a running task, whichever operator runs it.
    Cancel(cancel::CancelArgs),
    /// Run a task suite on simulated phones and judge each end state (`--ablation`: the
    /// paper's six configurations).
    Eval(eval::EvalArgs),
    /// Run only a Zenoh router (what `deploy/compose.yaml` runs as its `router` service).
    Router(up::RouterArgs),
    /// List the phones the device bridges serve.
    Devices(devices::DevicesArgs),
    /// Run one action on a phone and print the outcome.
    Act(act::ActArgs),
    /// Save a fresh screenshot of a phone.
    Screenshot(screenshot::ScreenshotArgs),
    /// Explore an app on a phone (no instruction) and print the knowledge it learned.
    Explore(explore::ExploreArgs),
    /// List, search, import or export the knowledge store.
    Knowledge(knowledge::KnowledgeArgs),
    /// Make and manage the secure profile: certificates, passwords, the router's ACL.
    Secure(secure::SecureArgs),
    /// Check a model server: does its reply parse in the model's family?
    Models(models::ModelsArgs),
    /// List, show or delete the run records the recorder wrote.
    Runs(runs::RunsArgs),
    /// Write one self-contained HTML report of a run (or of two, side by side).
    Report(report::ReportArgs),
    /// Send a recorded run's device actions again and stop where the screen differs.
    Replay(replay::ReplayArgs),
}

pub async fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let common = cli.common.resolve(Role::Cli)?;
    if common.print_config {
        println!("{}", mobileuse_runtime::print_common(&common));
        return Ok(ExitCode::SUCCESS);
    }
    let shutdown = Shutdown::new();
    let wait = Duration::from_secs(cli.wait_s);
    match cli.command {
        Command::Monitor(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            monitor::run(&bus, args, shutdown.clone()).await?;
            if shutdown.is_triggered() {
                return Ok(interrupted());
            }
        }
        Command::Console(mut args) => {
            args.runs.resolve(&common)?;
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            console::run(&bus, args, shutdown.clone()).await?;
            bus.close().await;
        }
        Command::Secure(args) => secure::run(args)?,
        Command::Runs(mut args) => {
            args.dir.resolve(&common)?;
            runs::run(args)?
        }
        Command::Report(mut args) => {
            args.dir.resolve(&common)?;
            report::run(args)?;
        }
        Command::Replay(mut args) => {
            args.dir.resolve(&common)?;
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            match replay::run(&bus, args).await? {
                replay::Replayed::Same { steps } => {
                    eprintln!("replay done: {steps} steps gave the recorded screens")
                }
                replay::Replayed::Diverged { step, detail } => {
                    eprintln!(
                        "replay stopped at step {step}: the screen differs from the record: {detail}"
                    );
                    return Ok(ExitCode::FAILURE);
                }
            }
        }
        Command::Demo(args) => return demo::run(&common, args, shutdown).await,
        Command::Doctor(args) => return Ok(doctor::run(&common, args, wait).await),
        Command::Models(args) => {
            if !models::run(args).await? {
                return Ok(ExitCode::FAILURE);
            }
        }
        Command::Up(args) => up::run(&common, args, shutdown).await?,
        Command::Run(args) => return run::run(&common, args, wait, shutdown).await,
        Command::Eval(args) => return eval::run(&common, args, shutdown).await,
        Command::Router(args) => up::router(&common, args, shutdown).await?,
        Command::Follow(mut args) => {
            args.dir.resolve(&common)?;
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            let code = follow::run(&bus, args, &shutdown).await;
            bus.close().await;
            return code;
        }
        Command::Cancel(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            let code = cancel::run(&bus, args).await;
            bus.close().await;
            return code;
        }
        Command::Devices(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            devices::run(&bus, args).await?;
        }
        Command::Act(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            let outcome = act::run(&bus, args).await?;
            if outcome.status != mobileuse_protocol::ActionStatus::Executed {
                return Ok(ExitCode::FAILURE);
            }
        }
        Command::Screenshot(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            screenshot::run(&bus, args).await?;
        }
        Command::Explore(args) => {
            let Some(bus) = open(&common, wait, &shutdown).await? else {
                return Ok(interrupted());
            };
            explore::run(&bus, args).await?;
        }
        Command::Knowledge(args) => {
            let bus = match args.needs_bus() {
                true => match open(&common, wait, &shutdown).await? {
                    Some(bus) => Some(bus),
                    None => return Ok(interrupted()),
                },
                false => None,
            };
            knowledge::run(bus.as_ref(), args).await?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// An error and its causes on one line, each said once: a cause whose text its context
/// already holds (an error that prints its source in its own message) is not repeated.
pub fn error_text(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}

/// The exit code of a command stopped by Ctrl-C or SIGTERM before it was done.
pub fn interrupted() -> ExitCode {
    ExitCode::from(130)
}

/// Opens the bus as the CLI, waiting at most `wait` for the router; `None` when shutdown
/// came first.
pub async fn open(
    common: &mobileuse_runtime::Common,
    wait: Duration,
    shutdown: &Shutdown,
) -> anyhow::Result<Option<Bus>> {
    tokio::select! {
        bus = Bus::open_within(&common.bus, Role::Cli, common.instance.clone(), Some(wait)) => Ok(Some(bus?)),
        () = shutdown.wait() => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::error_text;

    #[derive(Debug, thiserror::Error)]
    #[error("knowledge store /x: {source}")]
    struct Repeats {
        source: std::io::Error,
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::other("file is not a database");
        let error = anyhow::Error::new(Repeats { source: io }).context("cannot import tips.json");
        assert_eq!(
            error_text(&error),
            "cannot import tips.json: knowledge store /x: file is not a database"
        );
        let plain = anyhow::anyhow!("root cause").context("outer");
        assert_eq!(error_text(&plain), "outer: root cause");
    }
}
