//! One task from instruction to result: the step loop of DESIGN.md section 4.
//!
//! Each step: the current frame (the after-frame of the last step), a model call with the
//! instruction, notes, history, last feedback and last progress ([`plan`]), the action
//! journaled, executed on the bridge or by the operator for `take_note`, `answer` and
//! `terminate` ([`device`]), the step record published, the reflectors ([`reflection`]) and
//! the progressor ([`progress`]) asked when they are on and alive, and the step journaled as
//! done ([`step`]). [`state`] is what a task knows, rebuilt from the journal on resume;
//! [`knowledge`] is K_I, retrieved once at the start.

mod answer;
mod device;
mod knowledge;
mod plan;
mod progress;
mod reflection;
mod state;
mod step;

use std::sync::Arc;

use mobileuse_model::{CoordinateContract, ModelClient, ModelError};
use mobileuse_protocol::{
    Bus, Device, DeviceClock, Message, ModelCall, ModelCallRecord, QueryError, Role, RunItem,
    TaskEvent, TaskEventKind, TaskOutcome, TaskResult, WorkerPool,
};
use tracing::{info, info_span, warn, Instrument};

use crate::journal::{Entry, Journal, JournalError, Planned};
use crate::OperatorConfig;

pub use state::TaskState;

/// What every task of one operator shares.
pub struct Shared {
    pub bus: Bus,
    pub model: Arc<ModelClient>,
    pub journal: Journal,
    pub config: OperatorConfig,
    pub pools: Pools,
    /// What was published about each task, for a recorder that missed some of it.
    pub logs: Arc<crate::log::TaskLogs>,
}

/// The callers' side of every service the operator asks.
pub struct Pools {
    pub action: WorkerPool,
    pub trajectory: WorkerPool,
    pub global: WorkerPool,
    pub progressor: WorkerPool,
}

/// How a step ended the task, if it did.
enum Next {
    Continue,
    Finish(TaskOutcome, String),
}

#[derive(Debug, thiserror::Error)]
enum TaskError {
    #[error(transparent)]
    Journal(#[from] JournalError),
    #[error("{0}")]
    Fatal(String),
    /// Someone asked the operator to stop the task (`svc/operator/{instance}/cancel`).
    #[error("{0}")]
    Cancelled(String),
}

/// How a running task hears that it is to stop: the reason, once someone asked. The task
/// looks before each step and while it waits for the model; an action already sent to the
/// phone completes first.
pub type CancelReceiver = tokio::sync::watch::Receiver<Option<String>>;

/// The reason to stop, once given (at once if it already was).
pub(crate) async fn cancelled_reason(cancel: &CancelReceiver) -> String {
    let mut cancel = cancel.clone();
    let reason = match cancel.wait_for(Option::is_some).await {
        Ok(reason) => reason.clone(),
        Err(_) => None,
    };
    match reason {
        Some(reason) => reason,
        // The operator dropped the sender: it is stopping, and the task stays in the
        // journal to resume; never end the task for that.
        None => std::future::pending().await,
    }
}

/// What one task works with: the operator's shared parts and the task's phone.
struct Ctx<'a> {
    shared: &'a Shared,
    device: Device,
    contract: CoordinateContract,
    /// The phone's clock when the task (or its resume) began, and when that was here.
    clock: Option<(DeviceClock, std::time::Instant)>,
    cancel: CancelReceiver,
}

/// Runs a task to its end and returns its result (also journaled and published).
pub async fn run(shared: Arc<Shared>, state: TaskState, cancel: CancelReceiver) -> TaskResult {
    let span = info_span!("task", task_id = %state.request.task_id, device = %state.request.device);
    async move {
        let mut state = state;
        let result = match drive(&shared, &mut state, cancel).await {
            Ok((outcome, reason)) => state.result(outcome, reason),
            Err(TaskError::Cancelled(reason)) => state.result(TaskOutcome::Cancelled, reason),
            Err(e) => {
                warn!("task stopped: {e}");
                state.result(TaskOutcome::Error, e.to_string())
            }
        };
        info!(outcome = ?result.outcome, steps = result.steps, "task finished: {}", result.reason);
        let device = Device::new(&shared.bus, state.request.device.clone());
        if let Err(e) = device.release(state.request.task_id.as_str()).await {
            warn!("could not give the phone back (it frees itself when this operator stops): {e}");
        }
        let finished = Entry::Finished {
            result: result.clone(),
        };
        if let Err(e) = shared
            .journal
            .append(&state.request.task_id, &finished)
            .await
        {
            tracing::error!("could not journal the result: {e}");
        }
        let event = TaskEventKind::Finished {
            result: result.clone(),
        };
        publish_event(&shared, &state, event).await;
        shared.logs.finish(&state.request.task_id);
        result
    }
    .instrument(span)
    .await
}

/// Announces the task, prepares it, then plans and executes steps until one ends it.
async fn drive(
    shared: &Shared,
    state: &mut TaskState,
    cancel: CancelReceiver,
) -> Result<(TaskOutcome, String), TaskError> {
    shared.logs.begin(&state.request);
    announce(shared, state).await;
    let ctx = prepare(shared, state, cancel).await?;
    let mut unparseable_rounds = 0u32;
    loop {
        if let Some(reason) = ctx.cancel.borrow().clone() {
            return Err(TaskError::Cancelled(reason));
        }
        let planned = match state.pending.take() {
            Some(planned) => {
                info!(
                    step = planned.step,
                    action = planned.action.name(),
                    "re-sending the action the operator stopped in"
                );
                planned
            }
            None => {
                if let Some(end) = state.budget_exhausted() {
                    return Ok(end);
                }
                let event = TaskEventKind::StepStarted { step: state.step };
                publish_event(shared, state, event).await;
                match plan_step(&ctx, state, &mut unparseable_rounds).await? {
                    Some(planned) => planned,
                    None => continue,
                }
            }
        };
        let step_span = info_span!("step", step = planned.step);
        let next = step::execute(&ctx, state, planned)
            .instrument(step_span)
            .await?;
        if let Next::Finish(outcome, reason) = next {
            if outcome == TaskOutcome::Success {
                answer::write_if_missing(&ctx, state).await;
            }
            return Ok((outcome, reason));
        }
    }
}

/// Publishes that the task was accepted, or resumed from a step.
async fn announce(shared: &Shared, state: &TaskState) {
    let bus = &shared.bus;
    let event = match state.resumed_from {
        Some(from_step) => {
            info!(from_step, "resuming task");
            TaskEventKind::Resumed { from_step }
        }
        None => {
            info!(instruction = %state.request.instruction, "task accepted");
            TaskEventKind::Accepted {
                instruction: state.request.instruction.clone(),
                device: state.request.device.clone(),
                operator: bus.sender().instance.clone(),
            }
        }
    };
    publish_event(shared, state, event).await;
}

/// Reaches the phone, fixes the coordinate contract from its screen and retrieves K_I once.
async fn prepare<'a>(
    shared: &'a Shared,
    state: &mut TaskState,
    cancel: CancelReceiver,
) -> Result<Ctx<'a>, TaskError> {
    let device = Device::new(&shared.bus, state.request.device.clone());
    take_phone(&device, state.request.task_id.as_str()).await?;
    let info = device.info("operator").await.map_err(|e| {
        TaskError::Fatal(format!(
            "device {} is not available ({}); is a device bridge running and does `adb \
             devices` list the phone? `mobileuse devices` shows what the bridges serve",
            e.device, e.source
        ))
    })?;
    let contract = CoordinateContract::new(shared.model.family(), info.screen)
        .map_err(|e| TaskError::Fatal(e.to_string()))?;
    let ctx = Ctx {
        shared,
        device,
        contract,
        clock: info.clock.map(|c| (c, std::time::Instant::now())),
        cancel,
    };
    if state.knowledge.is_none() {
        knowledge::retrieve(shared, state).await?;
    }
    Ok(ctx)
}

/// Takes the phone for this task (one driver per phone): a phone another task or an
/// exploration drives ends this task at once, saying which. A bridge without leases (an
/// older one) lets the task go on.
async fn take_phone(device: &Device, task: &str) -> Result<(), TaskError> {
    match device.lease(task).await {
        Ok(_) => Ok(()),
        Err(e) if matches!(e.source, QueryError::Service(_)) => {
            Err(TaskError::Fatal(e.source.to_string()))
        }
        Err(e) => {
            warn!("going on without a lease on the phone: {e}");
            Ok(())
        }
    }
}

/// Asks the model for the next step and journals it. `None`: the reply had no usable action
/// and the model is asked again next round, with the parse error as feedback.
async fn plan_step(
    ctx: &Ctx<'_>,
    state: &mut TaskState,
    unparseable_rounds: &mut u32,
) -> Result<Option<Planned>, TaskError> {
    let screen = device::current_screen(ctx, state).await?;
    // A model call can take long: a cancel stops waiting for it (nothing is journaled yet).
    let planned = tokio::select! {
        planned = plan::plan(ctx, state, screen) => planned,
        reason = cancelled_reason(&ctx.cancel) => return Err(TaskError::Cancelled(reason)),
    };
    match planned {
        Ok(planned) => {
            *unparseable_rounds = 0;
            let entry = Entry::Planned(planned.clone());
            let started = std::time::Instant::now();
            ctx.shared
                .journal
                .append(&state.request.task_id, &entry)
                .await?;
            state.planning.journal_ms = device::millis(started.elapsed());
            Ok(Some(planned))
        }
        Err(ModelError::Unparseable {
            attempts,
            last_error,
            calls,
            ..
        }) => {
            let usage: Vec<_> = calls.iter().map(ModelCall::usage).collect();
            for call in calls {
                record_call(ctx.shared, state, Role::Operator, call).await;
            }
            *unparseable_rounds += 1;
            state.counters.operator_calls += attempts;
            state.counters.parse_retries += attempts;
            state.add_usage(&usage);
            warn!(attempts, "no usable action from the model: {last_error}");
            if *unparseable_rounds >= ctx.shared.config.max_unparseable_rounds {
                return Err(TaskError::Fatal(format!(
                    "the model gave no usable action in {unparseable_rounds} rounds (last \
                     error: {last_error}); check that the model and its family \
                     (--model-family) match the server"
                )));
            }
            state.feedback = Some(last_error.message_for_model(ctx.contract.family));
            Ok(None)
        }
        Err(e) => Err(TaskError::Fatal(format!("model call failed: {e}"))),
    }
}

async fn publish_event(shared: &Shared, state: &TaskState, event: TaskEventKind) {
    let key = shared.bus.keys().task_event(&state.request.task_id);
    let event = TaskEvent {
        task_id: state.request.task_id.clone(),
        event,
    };
    publish(shared, &key, event).await;
}

/// Publishes a model call made for the task's current step, numbered in the task's order.
async fn record_call(shared: &Shared, state: &mut TaskState, role: Role, call: ModelCall) {
    let seq = state.counters.model_calls;
    state.counters.model_calls += 1;
    let record = ModelCallRecord {
        task_id: state.request.task_id.clone(),
        seq,
        step: state.step,
        role,
        call,
    };
    let key = shared.bus.keys().model_call(&record.task_id, seq);
    publish(shared, &key, record).await;
}

/// Publishes a record or event and keeps it in the task's log; the task goes on when nobody
/// can hear it.
async fn publish<T: Message + Clone + Into<RunItem>>(shared: &Shared, key: &str, body: T) {
    shared.logs.push(body.clone().into());
    if let Err(e) = shared.bus.publish(key, body).await {
        warn!(%key, "could not publish: {e}");
    }
}
