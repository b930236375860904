//! Submitting a task and following it to its end.
//!
//! The result comes from the operator that accepted the task and from nowhere else: records
//! whose envelope names another sender are ignored with a warning, and a `Finished` event only
//! makes `run` ask that operator (`svc/operator/{instance}/status`); its reply's result is
//! the one printed. The same question every few seconds means a lost event cannot hang it.
//! `mobileuse run` prints what it follows ([`Watcher`] for the terminal); the web console
//! follows tasks with the same code and sends them to the page, and cancels them with
//! [`cancel`] (`svc/operator/{instance}/cancel`).

use std::collections::HashSet;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{bail, Context};
use mobileuse_protocol::{
    Bus, DeviceSerial, Envelope, InstanceId, ModelCallRecord, ProgressRecord, ReflectionRecord,
    Role, RunItem, Sender, StepOutcomeRecord, StepRecord, Subscription, TaskAccepted,
    TaskCancelReply, TaskCancelRequest, TaskEvent, TaskEventKind, TaskId, TaskRequest, TaskResult,
    TaskStatus, TaskStatusReply, TaskStatusRequest, WorkerPool,
};
use mobileuse_runtime::shutdown::Shutdown;
use serde::Serialize;
use tracing::{info, warn};

use super::print::{print_reflection, print_result, print_step};
use super::RunArgs;

/// How often `run` asks the operator how the task stands, and how long it waits for it.
const STATUS_EVERY: Duration = Duration::from_secs(3);
const STATUS_TIMEOUT: Duration = Duration::from_secs(5);
/// How long a result the operator confirmed waits for its `Finished` event (and the records
/// before it) before it is printed anyway.
const FINISHED_GRACE: Duration = Duration::from_secs(2);

/// Everything published about one task, subscribed before it is submitted.
struct Feeds {
    events: Subscription<TaskEvent>,
    steps: Subscription<StepRecord>,
    reflections: Subscription<ReflectionRecord>,
    progress: Subscription<ProgressRecord>,
    outcomes: Subscription<StepOutcomeRecord>,
    calls: Subscription<ModelCallRecord>,
}

impl Feeds {
    async fn subscribe(bus: &Bus, task_id: &TaskId) -> anyhow::Result<Feeds> {
        let keys = bus.keys();
        Ok(Feeds {
            events: bus.subscribe(&keys.task_event(task_id)).await?,
            steps: bus.subscribe(&keys.task_steps(task_id)).await?,
            reflections: bus.subscribe(&keys.task_reflections(task_id)).await?,
            progress: bus.subscribe(&keys.task_progress(task_id)).await?,
            outcomes: bus.subscribe(&keys.task_outcomes(task_id)).await?,
            calls: bus.subscribe(&keys.task_calls(task_id)).await?,
        })
    }
}

/// Where a followed task's records go: the terminal (`mobileuse run`) or the web console.
/// Only records from the operator that runs the task reach it.
pub(crate) trait Watcher: Send {
    fn step(&mut self, step: &StepRecord);
    fn reflection(&mut self, reflection: &ReflectionRecord);
    fn progress(&mut self, progress: &ProgressRecord);
    /// A lifecycle event other than `Finished` (the result comes from the operator's answer).
    fn event(&mut self, event: &TaskEvent);
    /// A step's frames and timings (what the recorder keeps); the terminal does not show it.
    fn outcome(&mut self, _outcome: &StepOutcomeRecord) {}
    /// A model call made for the task; the terminal does not show it.
    fn call(&mut self, _call: &ModelCallRecord) {}
}

/// A [`Watcher`] that passes each record on once. A task followed after it began is first given
/// what its run record holds ([`Once::replay`]), and the live feed, subscribed before the
/// record was read, may bring some of that again.
pub(crate) struct Once<W> {
    pub inner: W,
    seen: HashSet<String>,
}

impl<W: Watcher> Once<W> {
    pub fn new(inner: W) -> Self {
        Once {
            inner,
            seen: HashSet::new(),
        }
    }

    /// A run record's items so far, as if heard live, in the order they were recorded; the
    /// result excepted (that comes from the operator, as for every followed task).
    pub fn replay<'a>(&mut self, items: impl Iterator<Item = &'a RunItem>) {
        for item in items {
            match item {
                RunItem::Event(e) if matches!(e.event, TaskEventKind::Finished { .. }) => {}
                RunItem::Event(e) => self.event(e),
                RunItem::Step(s) => self.step(s),
                RunItem::Outcome(o) => self.outcome(o),
                RunItem::Reflection(r) => self.reflection(r),
                RunItem::Progress(p) => self.progress(p),
                RunItem::Call(c) => self.call(c),
            }
        }
    }

    /// Whether the record named `key` comes for the first time.
    fn first_time(&mut self, key: String) -> bool {
        self.seen.insert(key)
    }
}

impl<W: Watcher> Watcher for Once<W> {
    fn step(&mut self, step: &StepRecord) {
        if self.first_time(format!("step {}", step.step)) {
            self.inner.step(step);
        }
    }

    fn reflection(&mut self, reflection: &ReflectionRecord) {
        let key = serde_json::to_string(reflection).unwrap_or_default();
        if self.first_time(format!("reflection {key}")) {
            self.inner.reflection(reflection);
        }
    }

    fn progress(&mut self, progress: &ProgressRecord) {
        if self.first_time(format!("progress {}", progress.step)) {
            self.inner.progress(progress);
        }
    }

    fn event(&mut self, event: &TaskEvent) {
        let key = serde_json::to_string(&event.event).unwrap_or_default();
        if self.first_time(format!("event {key}")) {
            self.inner.event(event);
        }
    }

    fn outcome(&mut self, outcome: &StepOutcomeRecord) {
        if self.first_time(format!("outcome {}", outcome.step)) {
            self.inner.outcome(outcome);
        }
    }

    fn call(&mut self, call: &ModelCallRecord) {
        if self.first_time(format!("call {}", call.seq)) {
            self.inner.call(call);
        }
    }
}

/// A task an operator took, subscribed to before it was submitted.
pub(crate) struct Submitted {
    pub task_id: TaskId,
    pub operator: InstanceId,
    feeds: Feeds,
}

/// Submits `request` to an alive operator, subscribing to the task's records first.
pub(crate) async fn submit(bus: &Bus, request: TaskRequest) -> anyhow::Result<Submitted> {
    let operators = WorkerPool::new(bus, Role::Operator).await?;
    if !operators.wait_for(1, Duration::from_secs(10)).await {
        bail!("no operator is alive; start the stack (`mobileuse up`) or a `mobileuse-operator`");
    }
    let task_id = request.task_id.clone();
    let device = request.device.clone();
    // Subscribe before submitting, so nothing is missed.
    let feeds = Feeds::subscribe(bus, &task_id).await?;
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
    Ok(Submitted {
        task_id,
        operator,
        feeds,
    })
}

/// What a command that asks every operator says when none answered.
pub(crate) const NO_OPERATOR_ANSWERED: &str = "no operator answered: is the stack up (`mobileuse \
    up`, or `mobileuse doctor` to check) and is this the bus it runs on?";

/// Subscribes to a task another client submitted, then finds the operator that runs it (every
/// operator is asked where the task stands; the one that knows it answers). Also how it
/// stands then: running at a step, or finished already.
pub(crate) async fn attach(bus: &Bus, task_id: &TaskId) -> anyhow::Result<(Submitted, TaskStatus)> {
    // Subscribe before asking, so nothing after the answer is missed.
    let feeds = Feeds::subscribe(bus, task_id).await?;
    let request = TaskStatusRequest {
        task_id: task_id.clone(),
    };
    let replies = bus
        .query_all::<TaskStatusRequest, TaskStatusReply>(
            &bus.keys().all_operator_statuses(),
            request,
            STATUS_TIMEOUT,
        )
        .await
        .context("cannot ask the operators about the task")?;
    let asked = replies.len();
    let known = replies
        .into_iter()
        .filter(|r| r.body.task_id == *task_id && r.body.status != TaskStatus::Unknown)
        // A running task before a finished one, should a task id ever be known twice.
        .min_by_key(|r| !matches!(r.body.status, TaskStatus::Running { .. }));
    let Some(reply) = known else {
        if asked == 0 {
            bail!(NO_OPERATOR_ANSWERED);
        }
        bail!(
            "no operator knows task {task_id} (asked {asked}): it never started, or its operator's \
             journal is gone; `mobileuse runs show {task_id}` shows its record"
        );
    };
    let submitted = Submitted {
        task_id: task_id.clone(),
        operator: reply.sender.instance,
        feeds,
    };
    Ok((submitted, reply.body.status))
}

/// How following a task ended.
pub(crate) enum Followed {
    /// The result, as the operator that runs the task gave it.
    Finished(TaskResult),
    /// Shutdown came first; the task goes on in the operator.
    Interrupted,
}

/// Follows a submitted task until its operator confirms a result, `timeout` passes
/// (an error), or `shutdown`.
pub(crate) async fn follow(
    bus: &Bus,
    submitted: Submitted,
    watcher: &mut dyn Watcher,
    timeout: Duration,
    shutdown: &Shutdown,
) -> anyhow::Result<Followed> {
    let Submitted {
        task_id,
        operator,
        feeds,
    } = submitted;
    let follow = Follow {
        bus,
        watcher,
        owner: Sender {
            role: Role::Operator,
            instance: operator.clone(),
        },
        status: StatusWatch::new(bus, &operator, &task_id),
        task_id,
        confirmed: None,
    };
    follow.run(feeds, timeout, shutdown).await
}

/// Asks the operator that accepted `task_id` to cancel it; whether it was running there.
pub(crate) async fn cancel(
    bus: &Bus,
    operator: &InstanceId,
    task_id: &TaskId,
) -> anyhow::Result<bool> {
    let request = TaskCancelRequest {
        task_id: task_id.clone(),
    };
    let reply = bus
        .query::<TaskCancelRequest, TaskCancelReply>(
            &bus.keys().operator_cancel(operator),
            request,
            STATUS_TIMEOUT,
        )
        .await
        .with_context(|| format!("operator {operator} did not answer the cancel request"))?;
    Ok(reply.body.cancelling)
}

/// Asks every operator to cancel `task_id` (for a caller that does not know which runs it):
/// each operator that answered, and whether the task was running there.
pub(crate) async fn cancel_anywhere(
    bus: &Bus,
    task_id: &TaskId,
) -> anyhow::Result<Vec<(InstanceId, bool)>> {
    let request = TaskCancelRequest {
        task_id: task_id.clone(),
    };
    let replies = bus
        .query_all::<TaskCancelRequest, TaskCancelReply>(
            &bus.keys().all_operator_cancels(),
            request,
            STATUS_TIMEOUT,
        )
        .await
        .context("cannot ask the operators to cancel")?;
    Ok(replies
        .into_iter()
        .map(|r| {
            (
                r.sender.instance,
                r.body.cancelling && r.body.task_id == *task_id,
            )
        })
        .collect())
}

/// Submits the task on `device` to an alive operator, then follows it; the exit code says
/// whether it succeeded.
pub(crate) async fn submit_and_follow(
    bus: &Bus,
    args: &RunArgs,
    device: DeviceSerial,
    shutdown: &Shutdown,
) -> anyhow::Result<ExitCode> {
    let request = TaskRequest {
        task_id: TaskId::random(),
        instruction: args.instruction.clone(),
        device: device.clone(),
        options: args.options(),
    };
    let submitted = submit(bus, request).await?;
    eprintln!(
        "task {} on {device}, run by {}",
        submitted.task_id, submitted.operator
    );
    let timeout = Duration::from_secs(args.timeout_s);
    let terminal = Once::new(Terminal::new(args.json));
    follow_in_terminal(bus, submitted, terminal, timeout, shutdown).await
}

/// `mobileuse follow TASK_ID`: a task another client submitted, shown as `mobileuse run` shows
/// its own: what `recorded` holds of it so far (its run record, when there is one), then the
/// live records; the exit code says whether it succeeded.
pub(crate) async fn attach_and_follow(
    bus: &Bus,
    task_id: &TaskId,
    recorded: impl FnOnce() -> Option<Vec<RunItem>>,
    json: bool,
    timeout: Duration,
    shutdown: &Shutdown,
) -> anyhow::Result<ExitCode> {
    let (submitted, status) = attach(bus, task_id).await?;
    let stands = match status {
        TaskStatus::Running { step } => format!("at step {step}"),
        _ => "finished".to_owned(),
    };
    eprintln!("task {task_id}, run by {}, {stands}", submitted.operator);
    let mut terminal = Once::new(Terminal::new(json));
    // Read after subscribing: nothing falls between the record and the live feed.
    match recorded() {
        Some(items) => terminal.replay(items.iter()),
        None => eprintln!("(no run record of it yet: showing its records from now on)"),
    }
    follow_in_terminal(bus, submitted, terminal, timeout, shutdown).await
}

/// Follows `submitted` with the terminal's watcher; the exit code says whether it succeeded.
async fn follow_in_terminal(
    bus: &Bus,
    submitted: Submitted,
    mut terminal: Once<Terminal>,
    timeout: Duration,
    shutdown: &Shutdown,
) -> anyhow::Result<ExitCode> {
    let task_id = submitted.task_id.clone();
    match follow(bus, submitted, &mut terminal, timeout, shutdown).await? {
        Followed::Finished(result) => terminal.inner.finish(&task_id, result),
        Followed::Interrupted => {
            eprintln!(
                "stopped following task {task_id}; it goes on in the operator (`mobileuse cancel {task_id}` stops it)"
            );
            Ok(crate::interrupted())
        }
    }
}

/// `mobileuse run`'s watcher: one line per record, or JSON lines with `--json`.
struct Terminal {
    json: bool,
    /// Whether the task's knowledge was shown.
    knowledge_shown: bool,
}

impl Terminal {
    fn new(json: bool) -> Self {
        Terminal {
            json,
            knowledge_shown: false,
        }
    }

    fn json_line<T: Serialize>(&self, body: &T) -> bool {
        if self.json {
            match serde_json::to_string(body) {
                Ok(line) => println!("{line}"),
                Err(e) => warn!("cannot write a record as JSON: {e}"),
            }
        }
        self.json
    }

    /// Prints the result the operator confirmed and gives the exit code.
    fn finish(&self, task_id: &TaskId, result: TaskResult) -> anyhow::Result<ExitCode> {
        let code = if result.outcome == mobileuse_protocol::TaskOutcome::Success {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        };
        if self.json {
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
}

impl Watcher for Terminal {
    fn step(&mut self, step: &StepRecord) {
        if self.json_line(step) {
            return;
        }
        print_step(step);
        // Once per task, how much knowledge the operator's prompts carry (from the explorer).
        let used = step.knowledge_used.len();
        if !self.knowledge_shown && used > 0 {
            self.knowledge_shown = true;
            println!("        knowledge: {used} item(s) from the explorer's store in the prompt");
        }
    }

    fn reflection(&mut self, reflection: &ReflectionRecord) {
        if !self.json_line(reflection) {
            print_reflection(reflection);
        }
    }

    fn progress(&mut self, progress: &ProgressRecord) {
        if !self.json_line(progress) {
            if let Some(p) = &progress.progress {
                println!("        progress: {p}");
            }
        }
    }

    fn event(&mut self, event: &TaskEvent) {
        if self.json_line(event) {
            return;
        }
        if let TaskEventKind::Resumed { from_step } = &event.event {
            println!("(operator restarted; resuming from step {from_step})");
        }
    }
}

/// A submitted task being followed.
struct Follow<'a> {
    bus: &'a Bus,
    watcher: &'a mut dyn Watcher,
    task_id: TaskId,
    /// The operator that runs the task (it changes when another one resumes it).
    owner: Sender,
    status: StatusWatch<'a>,
    /// A result the operator gave when asked unprompted: given when its `Finished` event
    /// (published after every record) arrives, or after a short grace if that event is lost.
    confirmed: Option<TaskResult>,
}

impl Follow<'_> {
    async fn run(
        mut self,
        feeds: Feeds,
        timeout: Duration,
        shutdown: &Shutdown,
    ) -> anyhow::Result<Followed> {
        let deadline = tokio::time::sleep(timeout);
        tokio::pin!(deadline);
        let first_poll = tokio::time::Instant::now() + STATUS_EVERY;
        let mut poll = tokio::time::interval_at(first_poll, STATUS_EVERY);
        poll.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let grace = tokio::time::sleep(Duration::ZERO);
        tokio::pin!(grace);
        loop {
            tokio::select! {
                Some((_, Ok(env))) = feeds.events.recv() => {
                    if let Some(result) = self.on_event(env).await {
                        return Ok(Followed::Finished(result));
                    }
                }
                Some((_, Ok(env))) = feeds.steps.recv() => {
                    if self.sent_by_owner(&env.sender, "step record") {
                        self.watcher.step(&env.body);
                    }
                }
                Some((_, Ok(env))) = feeds.reflections.recv() => {
                    if self.sent_by_owner(&env.sender, "reflection record") {
                        self.watcher.reflection(&env.body);
                    }
                }
                Some((_, Ok(env))) = feeds.progress.recv() => {
                    if self.sent_by_owner(&env.sender, "progress record") {
                        self.watcher.progress(&env.body);
                    }
                }
                Some((_, Ok(env))) = feeds.outcomes.recv() => {
                    if self.sent_by_owner(&env.sender, "step outcome") {
                        self.watcher.outcome(&env.body);
                    }
                }
                Some((_, Ok(env))) = feeds.calls.recv() => {
                    if self.sent_by_owner(&env.sender, "model call record") {
                        self.watcher.call(&env.body);
                    }
                }
                // A lost event must not hang the run: ask the operator now and then.
                _ = poll.tick(), if self.confirmed.is_none() => {
                    if self.poll().await? {
                        grace.as_mut().reset(tokio::time::Instant::now() + FINISHED_GRACE);
                    }
                }
                () = &mut grace, if self.confirmed.is_some() => {
                    if let Some(result) = self.confirmed.take() {
                        return Ok(Followed::Finished(result));
                    }
                }
                () = &mut deadline => bail!(
                    "task {} did not end within {} s; it goes on in the operator \
                     (`mobileuse cancel {}` stops it)",
                    self.task_id, timeout.as_secs(), self.task_id
                ),
                () = shutdown.wait() => return Ok(Followed::Interrupted),
            }
        }
    }

    /// A task event: shown, and the task's result once its operator confirms it.
    async fn on_event(&mut self, env: Envelope<TaskEvent>) -> Option<TaskResult> {
        if let TaskEventKind::Resumed { .. } = &env.body.event {
            self.maybe_move(&env.sender).await;
        }
        if !self.sent_by_owner(&env.sender, "task event") {
            return None;
        }
        match &env.body.event {
            TaskEventKind::Finished { .. } => {
                if let Some(result) = self.confirmed.take() {
                    return Some(result);
                }
                // Anyone who can publish could have sent this: only the operator's own
                // answer ends the run.
                match self.status.ask().await {
                    Some(TaskStatus::Finished { result }) => return Some(result),
                    Some(other) => warn!(
                        task_id = %self.task_id, operator = %self.owner.instance,
                        "ignored a finished event the operator does not confirm: it says the task is {}",
                        describe_status(&other)
                    ),
                    None => {}
                }
            }
            _ => self.watcher.event(&env.body),
        }
        None
    }

    /// An operator restarted under another name resumes the task: follow it once it says so
    /// itself, on its own status key.
    async fn maybe_move(&mut self, sender: &Sender) {
        if sender.role != Role::Operator || *sender == self.owner {
            return;
        }
        let mut candidate = StatusWatch::new(self.bus, &sender.instance, &self.task_id);
        if let Some(TaskStatus::Running { .. }) = candidate.ask().await {
            info!(
                task_id = %self.task_id, from = %self.owner.instance, to = %sender.instance,
                "the task moved to another operator"
            );
            self.owner = sender.clone();
            self.status = candidate;
        }
    }

    /// Asks the operator unprompted; `true` when it has just confirmed a result.
    async fn poll(&mut self) -> anyhow::Result<bool> {
        match self.status.ask().await {
            Some(TaskStatus::Finished { result }) => {
                self.confirmed = Some(result);
                Ok(true)
            }
            Some(TaskStatus::Unknown) => bail!(
                "operator {} no longer knows task {} (its journal is gone?)",
                self.owner.instance,
                self.task_id
            ),
            Some(TaskStatus::Running { .. }) | None => Ok(false),
        }
    }

    /// Whether a record came from the operator that runs the task; warns when not.
    fn sent_by_owner(&self, sender: &Sender, what: &str) -> bool {
        if *sender == self.owner {
            return true;
        }
        warn!(
            %sender, operator = %self.owner.instance,
            "ignored a {what} not sent by the operator that accepted the task"
        );
        false
    }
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
