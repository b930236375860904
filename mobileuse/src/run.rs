//! `mobileuse run "instruction"`: submit a task to an operator and stream its steps, their
//! reflections and progress until it ends. Exit code 0 on success, 1 on any other end.
//! With `--sim`, a local stack and a simulated phone are started first and stopped after.

use std::process::{ExitCode, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::{
    Action, Bus, DeviceSerial, ProgressRecord, ReflectionOutcome, ReflectionRecord, Role,
    StepExecution, StepRecord, TaskAccepted, TaskEvent, TaskEventKind, TaskId, TaskOptions,
    TaskOutcome, TaskRequest, TaskResult, WorkerPool,
};
use mobileuse_runtime::shutdown::Shutdown;
use mobileuse_runtime::Common;
use tokio::process::Command;
use tracing::info;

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
    info!(%task_id, operator = %accepted.reply.body.operator, %device, "task submitted");
    eprintln!(
        "task {task_id} on {device}, run by {}",
        accepted.reply.body.operator
    );

    let deadline = tokio::time::sleep(Duration::from_secs(args.timeout_s));
    tokio::pin!(deadline);
    loop {
        tokio::select! {
            Some((_, Ok(env))) = events.recv() => {
                if args.json { println!("{}", serde_json::to_string(&env.body)?); }
                if let TaskEventKind::Finished { result } = env.body.event {
                    if !args.json { print_result(&result); }
                    return Ok(if result.outcome == TaskOutcome::Success { ExitCode::SUCCESS } else { ExitCode::FAILURE });
                } else if let TaskEventKind::Resumed { from_step } = env.body.event {
                    if !args.json { println!("(operator restarted; resuming from step {from_step})"); }
                }
            }
            Some((_, Ok(env))) = steps.recv() => {
                if args.json { println!("{}", serde_json::to_string(&env.body)?); } else { print_step(&env.body); }
            }
            Some((_, Ok(env))) = reflections.recv() => {
                if args.json { println!("{}", serde_json::to_string(&env.body)?); } else { print_reflection(&env.body); }
            }
            Some((_, Ok(env))) = progress.recv() => {
                if args.json { println!("{}", serde_json::to_string(&env.body)?); }
                else if let Some(p) = env.body.progress { println!("        progress: {p}"); }
            }
            () = &mut deadline => bail!("task {task_id} did not end within {} s; it goes on in the operator", args.timeout_s),
            () = shutdown.wait() => {
                eprintln!("stopped following task {task_id}; it goes on in the operator");
                return Ok(ExitCode::FAILURE);
            }
        }
    }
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
