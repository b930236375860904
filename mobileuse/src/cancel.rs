//! `mobileuse cancel TASK_ID`: stops a running task, wherever it runs. Every operator is asked
//! (`svc/operator/*/cancel`); the one running the task stops it before its next step, or
//! while it waits for the model (an action already sent to the phone completes first), and
//! ends it as cancelled (its run record says so).

use std::process::ExitCode;

use mobileuse_protocol::{Bus, TaskId};

#[derive(Debug, clap::Args)]
pub struct CancelArgs {
    /// The task to stop: its id, as `mobileuse run` printed it (`mobileuse runs list` shows
    /// the recorded ones).
    pub task_id: TaskId,
}

pub async fn run(bus: &Bus, args: CancelArgs) -> anyhow::Result<ExitCode> {
    let answers = crate::run::cancel_anywhere(bus, &args.task_id).await?;
    let task = &args.task_id;
    match answers.iter().find(|(_, cancelling)| *cancelling) {
        Some((operator, _)) => {
            println!("task {task}: operator {operator} is cancelling it");
            Ok(ExitCode::SUCCESS)
        }
        None if answers.is_empty() => {
            eprintln!("{}", crate::run::NO_OPERATOR_ANSWERED);
            Ok(ExitCode::FAILURE)
        }
        None => {
            eprintln!(
                "no operator is running task {task} (asked {}): it has ended, or never started; \
                 `mobileuse runs show {task}` shows how it ended",
                answers.len()
            );
            Ok(ExitCode::FAILURE)
        }
    }
}
