//! `mobileuse run "instruction"`: submit a task to an operator and stream its steps, their
//! reflections and progress until it ends. Exit code 0 on success, 1 on any other end.
//!
//! The result comes from the operator that accepted the task and from nowhere else: records
//! whose envelope names another sender are ignored with a warning, and a `Finished` event only
//! makes `run` ask that operator (`svc/operator/{instance}/status`); its reply's result is
//! the one printed. The same question every few seconds means a lost event cannot hang it.
//! With `--sim`, a local stack and a simulated phone are started first and stopped after.

use std::process::{ExitCode, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::{
    Action, Bus, DeviceSerial, InstanceId, ProgressRecord, ReflectionOutcome, ReflectionRecord,
    Role, Sender, StepExecution, StepRecord, TaskAccepted, TaskEvent, TaskEventKind, TaskId,
    TaskOptions, TaskOutcome, TaskRequest, TaskResult, TaskStatus, TaskStatusReply,
    TaskStatusRequest, WorkerPool,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::Common;
use tokio::process::Command;
use tracing::{info, warn};

use crate::up::{self, Stack, UpArgs};

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// What to do, e.g. "Create a note called Groceries with milk and eggs".
    pub instruction: String,
    /// The phone's serial [default: the only phone the bridges serve].
    #[arg(long)]
    pub device: Option<String>,
    /// Step budget.
    #[arg(long, default_value_t = TaskOptions::default().max_steps)]
    pub max_steps: u32,
    /// Reflection-on-Demand threshold: reflect when confidence <= theta (0 reflects always).
    #[arg(long, default_value_t = TaskOptions::default().theta, allow_hyphen_values = true)]
    pub theta: f64,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub action_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub trajectory_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub global_reflector: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub progressor: bool,
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub knowledge: bool,
    /// Give up waiting for the task after this long.
    #[arg(long, default_value_t = 1800)]
    pub timeout_s: u64,
    /// Print each record as one JSON object per line.
    #[arg(long)]
    pub json: bool,
    /// Start a local stack and a simulated phone first (for trying it without a phone).
    #[arg(long)]
    pub sim: bool,
}

impl RunArgs {
    fn options(&self) -> TaskOptions {
        TaskOptions {
            max_steps: self.max_steps,
            action_reflector: self.action_reflector,
            trajectory_reflector: self.trajectory_reflector,
            global_reflector: self.global_reflector,
            progressor: self.progressor,
            knowledge: self.knowledge,
            theta: self.theta,
        }
    }
}

pub async fn run(
    common: &Common,
    args: RunArgs,
    wait: Duration,
    shutdown: Shutdown,
) -> anyhow::Result<ExitCode> {
    if !args.sim {
        let Some(bus) = crate::open(common, wait, &shutdown).await? else {
            return Ok(crate::interrupted());
        };
        return submit_and_follow(&bus, &args, &shutdown).await;
    }

    // --sim: a simulated phone, then the stack with a bridge that connects to it.
    let port = free_port()?;
    let serial = format!("127.0.0.1:{port}");
    let mut phone = Command::new(up::sibling_dir()?.join("simphone"))
        .args(["--listen", &serial])
        .stdin(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .context("cannot start simphone; build the workspace first (`cargo build --workspace`)")?;
    let _ = Command::new("adb").arg("start-server").status().await;
    let up_args = UpArgs {
        router_listen: Some(format!("tcp/127.0.0.1:{}", free_port()?)),
        bin_dir: None,
        grace_s: 5,
        exposure: up::Exposure::default(),
        join_timeout_s: 60,
    };
    let mut stack =
        Stack::start(common, &up_args, &["--adb-connect".into(), serial.clone()]).await?;
    let mut client = common.bus.clone();
    client.mode = mobileuse_protocol::Mode::Client;
    client.connect = vec![stack.connect.clone()];
    let bus = Bus::open(&client, Role::Cli, common.instance.clone()).await?;
    let mut args = args;
    args.device.get_or_insert(serial);
    let result = submit_and_follow(&bus, &args, &shutdown).await;
    stack.stop(Duration::from_secs(5)).await;
    let _ = phone.kill().await;
    result
}

fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

async fn pick_device(bus: &Bus, wanted: Option<&str>) -> anyhow::Result<DeviceSerial> {
    // A bridge may still be connecting its phones: ask for a few seconds.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(15);
    loop {
        let devices = crate::devices::list(bus, Duration::from_millis(1500)).await?;
        match wanted {
            Some(serial) if devices.iter().any(|d| d.serial.as_str() == serial) => {
                return Ok(DeviceSerial::new(serial)?);
            }
            None if devices.len() == 1 => return Ok(devices[0].serial.clone()),
            None if devices.len() > 1 => {
                let names: Vec<&str> = devices.iter().map(|d| d.serial.as_str()).collect();
                bail!(
                    "several phones are served ({}); choose one with --device",
                    names.join(", ")
                );
            }
            _ => {}
        }
        if tokio::time::Instant::now() >= deadline {
            match wanted {
                Some(serial) => bail!(
                    "no bridge serves {serial}; `mobileuse devices` lists what is served, and \
                     `adb devices` what adb sees"
                ),
                None => bail!(
                    "no phone is served: start a device bridge (`mobileuse up` starts one) and \
                     check that `adb devices` lists the phone"
                ),
            }
        }
    }
}

async fn submit_and_follow(
    bus: &Bus,
    args: &RunArgs,
    shutdown: &Shutdown,
) -> anyhow::Result<ExitCode> {
    let device = pick_device(bus, args.device.as_deref()).await?;
    let operators = WorkerPool::new(bus, Role::Operator).await?;
    if !operators.wait_for(1, Duration::from_secs(10)).await {
        bail!("no operator is alive; start the stack (`mobileuse up`) or a `mobileuse-operator`");
    }
    let task_id = TaskId::random();
    let keys = bus.keys();
    // Subscribe before submitting, so nothing is missed.
    let events = bus
        .subscribe::<TaskEvent>(&keys.task_event(&task_id))
        .await?;
    let steps = bus
        .subscribe::<StepRecord>(&keys.task_steps(&task_id))
        .await?;
    let reflections = bus
        .subscribe::<ReflectionRecord>(&keys.task_reflections(&task_id))
        .await?;
    let progress = bus
        .subscribe::<ProgressRecord>(&keys.task_progress(&task_id))
        .await?;

    let request = TaskRequest {
        task_id: task_id.clone(),
        instruction: args.instruction.clone(),
        device: device.clone(),
        options: args.options(),
    };
    let accepted = operators
        .request::<TaskRequest, TaskAccepted>(request, Duration::from_secs(30))
        .await
        .context("the operator did not take the task")?;
    let operator = accepted.reply.body.operator.clone();
    if operator != accepted.instance {
        bail!(
            "operator {} answered for task {task_id} in the name of {operator}; not following it",
            accepted.instance
        );
    }
    info!(%task_id, %operator, %device, "task submitted");
    eprintln!("task {task_id} on {device}, run by {operator}");
    let mut operator = operator;
    let mut owner = Sender {
        role: Role::Operator,
        instance: operator.clone(),
    };

    let deadline = tokio::time::sleep(Duration::from_secs(args.timeout_s));
    tokio::pin!(deadline);
    let mut poll =
        tokio::time::interval_at(tokio::time::Instant::now() + STATUS_EVERY, STATUS_EVERY);
    poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut status = StatusWatch::new(bus, &operator, &task_id);
    // A result the operator gave when asked unprompted: printed when its `Finished` event
    // (published after every record) arrives, or after a short grace if that event is lost.
    let mut confirmed: Option<TaskResult> = None;
    let grace = tokio::time::sleep(Duration::ZERO);
    tokio::pin!(grace);
    loop {
        tokio::select! {
            Some((_, Ok(env))) = events.recv() => {
                // An operator restarted under another name resumes the task: follow it once
                // it says so itself, on its own status key.
                if let (TaskEventKind::Resumed { .. }, true) =
                    (&env.body.event, env.sender.role == Role::Operator && env.sender != owner)
                {
                    let mut candidate = StatusWatch::new(bus, &env.sender.instance, &task_id);
                    if let Some(TaskStatus::Running { .. }) = candidate.ask().await {
                        info!(%task_id, from = %operator, to = %env.sender.instance, "the task moved to another operator");
                        operator = env.sender.instance.clone();
                        owner = env.sender.clone();
                        status = candidate;
                    }
                }
                if !sent_by(&owner, &env.sender, "task event") { continue; }
                match env.body.event {
                    TaskEventKind::Finished { .. } => {
                        if let Some(result) = confirmed.take() {
                            return finish(args, &task_id, result);
                        }
                        // Anyone who can publish could have sent this: only the operator's own
                        // answer ends the run.
                        match status.ask().await {
                            Some(TaskStatus::Finished { result }) => {
                                return finish(args, &task_id, result);
                            }
                            Some(other) => warn!(
                                %task_id, %operator,
                                "ignored a finished event the operator does not confirm: it says the task is {}",
                                describe_status(&other)
                            ),
                            None => {}
                        }
                    }
                    TaskEventKind::Resumed { from_step } => {
                        if args.json { println!("{}", serde_json::to_string(&env.body)?); }
                        else { println!("(operator restarted; resuming from step {from_step})"); }
                    }
                    _ => if args.json { println!("{}", serde_json::to_string(&env.body)?); },
                }
            }
            Some((_, Ok(env))) = steps.recv() => {
                if !sent_by(&owner, &env.sender, "step record") { continue; }
                if args.json { println!("{}", serde_json::to_string(&env.body)?); } else { print_step(&env.body); }
            }
            Some((_, Ok(env))) = reflections.recv() => {
                if !sent_by(&owner, &env.sender, "reflection record") { continue; }
                if args.json { println!("{}", serde_json::to_string(&env.body)?); } else { print_reflection(&env.body); }
            }
            Some((_, Ok(env))) = progress.recv() => {
                if !sent_by(&owner, &env.sender, "progress record") { continue; }
                if args.json { println!("{}", serde_json::to_string(&env.body)?); }
                else if let Some(p) = env.body.progress { println!("        progress: {p}"); }
            }
            // A lost event must not hang the run: ask the operator now and then.
            _ = poll.tick(), if confirmed.is_none() => match status.ask().await {
                Some(TaskStatus::Finished { result }) => {
                    confirmed = Some(result);
                    grace.as_mut().reset(tokio::time::Instant::now() + FINISHED_GRACE);
                }
                Some(TaskStatus::Unknown) => bail!(
                    "operator {operator} no longer knows task {task_id} (its journal is gone?)"
                ),
                Some(TaskStatus::Running { .. }) | None => {}
            },
            () = &mut grace, if confirmed.is_some() => {
                if let Some(result) = confirmed.take() {
                    return finish(args, &task_id, result);
                }
            }
            () = &mut deadline => bail!("task {task_id} did not end within {} s; it goes on in the operator", args.timeout_s),
            () = shutdown.wait() => {
                eprintln!("stopped following task {task_id}; it goes on in the operator");
                return Ok(ExitCode::FAILURE);
            }
        }
    }
}

/// How often `run` asks the operator how the task stands, and how long it waits for it.
const STATUS_EVERY: Duration = Duration::from_secs(3);
const STATUS_TIMEOUT: Duration = Duration::from_secs(5);
/// How long a result the operator confirmed waits for its `Finished` event (and the records
/// before it) before it is printed anyway.
const FINISHED_GRACE: Duration = Duration::from_secs(2);

/// Whether a record came from the operator that accepted the task; warns when not.
fn sent_by(owner: &Sender, sender: &Sender, what: &str) -> bool {
    if sender == owner {
        return true;
    }
    warn!(
        %sender, operator = %owner.instance,
        "ignored a {what} not sent by the operator that accepted the task"
    );
    false
}

/// Asks the operator that accepted the task where it stands, warning once per outage.
struct StatusWatch<'a> {
    bus: &'a Bus,
    key: String,
    task_id: TaskId,
    failing: bool,
}

impl<'a> StatusWatch<'a> {
    fn new(bus: &'a Bus, operator: &InstanceId, task_id: &TaskId) -> Self {
        StatusWatch {
            bus,
            key: bus.keys().operator_status(operator),
            task_id: task_id.clone(),
            failing: false,
        }
    }

    /// The operator's answer; `None` when it gave none (logged the first time in a row).
    async fn ask(&mut self) -> Option<TaskStatus> {
        let request = TaskStatusRequest {
            task_id: self.task_id.clone(),
        };
        let reply = self
            .bus
            .query::<TaskStatusRequest, TaskStatusReply>(&self.key, request, STATUS_TIMEOUT)
            .await;
        match reply {
            Ok(env) if env.body.task_id == self.task_id => {
                self.failing = false;
                Some(env.body.status)
            }
            Ok(env) => {
                warn!(key = %self.key, "the operator answered for task {} instead", env.body.task_id);
                None
            }
            Err(e) => {
                if !self.failing {
                    warn!(key = %self.key, "cannot ask the operator how the task stands: {e}; asking again every {} s", STATUS_EVERY.as_secs());
                }
                self.failing = true;
                None
            }
        }
    }
}

fn describe_status(status: &TaskStatus) -> String {
    match status {
        TaskStatus::Running { step } => format!("running at step {step}"),
        TaskStatus::Finished { result } => format!("finished: {:?}", result.outcome),
        TaskStatus::Unknown => "unknown to it".into(),
    }
}

/// Prints the result the operator confirmed and gives the exit code.
fn finish(args: &RunArgs, task_id: &TaskId, result: TaskResult) -> anyhow::Result<ExitCode> {
    let code = if result.outcome == TaskOutcome::Success {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    };
    if args.json {
        let event = TaskEvent {
            task_id: task_id.clone(),
            event: TaskEventKind::Finished { result },
        };
        println!("{}", serde_json::to_string(&event)?);
    } else {
        print_result(&result);
    }
    Ok(code)
}

fn describe(action: &Action) -> String {
    match action {
        Action::Click { coordinate: p } => format!("click ({}, {})", p.x, p.y),
        Action::LongPress {
            coordinate: p,
            time_ms,
        } => format!("long_press ({}, {}) {time_ms} ms", p.x, p.y),
        Action::Swipe {
            coordinate: a,
            coordinate2: b,
        } => format!("swipe ({}, {}) -> ({}, {})", a.x, a.y, b.x, b.y),
        Action::Type { text }
        | Action::Key { text }
        | Action::Open { text }
        | Action::TakeNote { text }
        | Action::Answer { text } => {
            format!("{} {text:?}", action.name())
        }
        Action::SystemButton { button } => format!("system_button {button:?}"),
        Action::Wait { time_ms } => format!("wait {time_ms} ms"),
        Action::Terminate { status } => format!("terminate {status:?}"),
        Action::ClearText => "clear_text".into(),
    }
}

fn print_step(step: &StepRecord) {
    let confidence = step.confidence.map_or("n/a".into(), |c| format!("{c:.4}"));
    let failed = match &step.execution {
        StepExecution::Failed { error } => format!("  FAILED: {error}"),
        _ => String::new(),
    };
    println!(
        "step {:>3}  {}  — {}  (confidence {confidence}){failed}",
        step.step,
        describe(&step.action),
        step.description
    );
}

fn print_reflection(record: &ReflectionRecord) {
    let text = match &record.outcome {
        ReflectionOutcome::Skipped { reason } => format!("skipped: {reason}"),
        ReflectionOutcome::Action(a) => {
            format!("{:?} {}", a.verdict, a.error.clone().unwrap_or_default())
        }
        ReflectionOutcome::Trajectory(t) => {
            format!("{:?} ({:?}) {}", t.verdict, t.trigger, t.advice)
        }
        ReflectionOutcome::Global(g) => format!("{:?} {}", g.verdict, g.reason),
    };
    println!("        {} reflection: {text}", record.level.as_str());
}

fn print_result(result: &TaskResult) {
    println!(
        "finished: {:?} after {} steps — {}",
        result.outcome, result.steps, result.reason
    );
    if let Some(answer) = &result.answer {
        println!("answer: {answer}");
    }
    let c = &result.counters;
    println!(
        "model calls: operator {} (parse retries {}), reflections: action {} (skipped {}), trajectory {} (skipped {}), global {}; progress {}; tokens {} in / {} out",
        c.operator_calls, c.parse_retries, c.action_reflections, c.action_reflections_skipped,
        c.trajectory_reflections, c.trajectory_reflections_skipped, c.global_reflections,
        c.progress_updates, c.prompt_tokens, c.completion_tokens
    );
}
