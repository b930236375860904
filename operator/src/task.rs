//! One task from instruction to result: the step loop of DESIGN.md section 4.
//!
//! Each step: the current frame (the after-frame of the last step), a model call with the
//! instruction, notes, history, last feedback and last progress, the action parsed and
//! journaled, executed on the bridge (or by the operator for `take_note`, `answer`,
//! `terminate`), the step record published, the reflectors and the progressor asked when they
//! are on and alive, and the step journaled as done.

use std::sync::Arc;
use std::time::Duration;

use mobileuse_model::{
    ask_action, history_line, operator_messages, CoordinateContract, ImageData, ModelClient,
    ModelError, OperatorInputs,
};
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionReflection, ActionReflectionRequest, ActionRequest,
    ActionStatus, ActionVerdict, Bus, CaptureRequest, DeviceInfo, Frame, FrameMeta, FrameRef,
    FrameRequest, GlobalReflectionRequest, GlobalVerdict, Heartbeat, ImageFormat, InstanceId,
    ModelUsage, PoolError, ProgressRecord, ProgressRequest, ReflectionLevel, ReflectionOutcome,
    ReflectionRecord, SettleOptions, StepExecution, StepRecord, StepSummary, TaskCounters,
    TaskEvent, TaskEventKind, TaskOutcome, TaskRequest, TaskResult, TerminateStatus,
    TrajectoryReflectionRequest, WorkerPool,
};
use tracing::{info, info_span, warn, Instrument};

use crate::journal::{Entry, Journal, JournalError};
use crate::triggers;
use crate::OperatorConfig;

/// What every task of one operator shares.
pub struct Shared {
    pub bus: Bus,
    pub model: Arc<ModelClient>,
    pub journal: Journal,
    pub config: OperatorConfig,
    pub pools: Pools,
}

/// The callers' side of every service the operator asks.
pub struct Pools {
    pub action: WorkerPool,
    pub trajectory: WorkerPool,
    pub global: WorkerPool,
    pub progressor: WorkerPool,
}

/// A step the model chose, journaled before it is executed.
#[derive(Debug, Clone)]
struct Planned {
    step: u32,
    thought: String,
    description: String,
    action: Action,
    action_id: ActionId,
    confidence: Option<f64>,
    usage: ModelUsage,
    frame_before: FrameMeta,
}

/// Everything a task knows, rebuilt from the journal on resume.
#[derive(Debug)]
pub struct TaskState {
    request: TaskRequest,
    /// The number of the next step.
    step: u32,
    records: Vec<StepRecord>,
    summaries: Vec<StepSummary>,
    /// The content hash of each step's after-frame, for the unchanged-screen trigger.
    screens: Vec<Option<u64>>,
    notes: Vec<String>,
    answer: Option<String>,
    feedback: Option<String>,
    progress: Option<String>,
    frame: Option<FrameMeta>,
    terminates: u32,
    counters: TaskCounters,
    pending: Option<Planned>,
    resumed_from: Option<u32>,
    /// K_I, retrieved once at task start (journaled); `None` until then.
    knowledge: Option<Vec<mobileuse_protocol::KnowledgeItem>>,
    /// The operator instance that accepted the task, from the journal (`None` in journals
    /// written before it was recorded).
    accepted_by: Option<InstanceId>,
}

impl TaskState {
    pub fn new(request: TaskRequest) -> TaskState {
        TaskState {
            request,
            step: 0,
            records: Vec::new(),
            summaries: Vec::new(),
            screens: Vec::new(),
            notes: Vec::new(),
            answer: None,
            feedback: None,
            progress: None,
            frame: None,
            terminates: 0,
            counters: TaskCounters::default(),
            pending: None,
            resumed_from: None,
            knowledge: None,
            accepted_by: None,
        }
    }

    /// Rebuilds a task from its journal; `None` when the journal holds no start.
    pub fn replay(entries: Vec<Entry>) -> Option<TaskState> {
        let mut entries = entries.into_iter();
        let Some(Entry::Started { request, operator }) = entries.next() else {
            return None;
        };
        let mut state = TaskState::new(request);
        state.accepted_by = operator;
        for entry in entries {
            match entry {
                Entry::Started { .. } | Entry::Finished { .. } => {}
                Entry::Knowledge { items } => state.knowledge = Some(items),
                Entry::Planned {
                    step,
                    thought,
                    description,
                    action,
                    action_id,
                    confidence,
                    usage,
                    frame_before,
                } => {
                    state.pending = Some(Planned {
                        step,
                        thought,
                        description,
                        action,
                        action_id,
                        confidence,
                        usage,
                        frame_before,
                    })
                }
                Entry::Done {
                    record,
                    frame_after,
                    feedback,
                    progress,
                    counters,
                } => {
                    state.pending = None;
                    state.apply_done(record, frame_after, feedback, progress, counters);
                }
            }
        }
        state.resumed_from = Some(state.pending.as_ref().map_or(state.step, |p| p.step));
        Some(state)
    }

    fn apply_done(
        &mut self,
        record: StepRecord,
        frame_after: FrameMeta,
        feedback: Option<String>,
        progress: Option<String>,
        counters: TaskCounters,
    ) {
        match &record.action {
            Action::TakeNote { text } => self.notes.push(text.clone()),
            Action::Answer { text } => self.answer = Some(text.clone()),
            Action::Terminate { .. } => self.terminates += 1,
            _ => {}
        }
        self.step = record.step + 1;
        self.summaries.push(StepSummary {
            step: record.step,
            action: record.action.clone(),
            description: record.description.clone(),
            thought: record.thought.clone(),
            action_reflection: None,
            frame_after: Some(frame_after.frame_id.clone()),
        });
        self.records.push(record);
        self.screens.push(frame_after.content_hash);
        self.frame = Some(frame_after);
        self.feedback = feedback;
        if progress.is_some() {
            self.progress = progress;
        }
        self.counters = counters;
    }

    pub fn request(&self) -> &TaskRequest {
        &self.request
    }

    /// The operator instance that accepted the task, when the journal says.
    pub fn accepted_by(&self) -> Option<&InstanceId> {
        self.accepted_by.as_ref()
    }

    /// The action id of the step that was planned but not finished, which a resume re-sends.
    pub fn pending_action_id(&self) -> Option<&ActionId> {
        self.pending.as_ref().map(|p| &p.action_id)
    }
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
}

const DEVICE_QUERY_TIMEOUT: Duration = Duration::from_secs(10);

/// Runs a task to its end and returns its result (also journaled and published).
pub async fn run(shared: Arc<Shared>, state: TaskState) -> TaskResult {
    let span = info_span!("task", task_id = %state.request.task_id, device = %state.request.device);
    async move {
        let task_id = state.request.task_id.clone();
        let mut state = state;
        let result = match drive(&shared, &mut state).await {
            Ok((outcome, reason)) => result_of(&state, outcome, reason),
            Err(e) => {
                warn!("task stopped: {e}");
                result_of(&state, TaskOutcome::Error, e.to_string())
            }
        };
        info!(outcome = ?result.outcome, steps = result.steps, "task finished: {}", result.reason);
        if let Err(e) = shared
            .journal
            .append(
                &task_id,
                &Entry::Finished {
                    result: result.clone(),
                },
            )
            .await
        {
            tracing::error!("could not journal the result: {e}");
        }
        publish_event(
            &shared.bus,
            &state,
            TaskEventKind::Finished {
                result: result.clone(),
            },
        )
        .await;
        result
    }
    .instrument(span)
    .await
}

fn result_of(state: &TaskState, outcome: TaskOutcome, reason: String) -> TaskResult {
    TaskResult {
        outcome,
        answer: state.answer.clone(),
        steps: state.step,
        reason,
        counters: state.counters.clone(),
    }
}

async fn publish_event(bus: &Bus, state: &TaskState, event: TaskEventKind) {
    let key = bus.keys().task_event(&state.request.task_id);
    let event = TaskEvent {
        task_id: state.request.task_id.clone(),
        event,
    };
    if let Err(e) = bus.publish(&key, event).await {
        warn!("could not publish task event: {e}");
    }
}

async fn drive(shared: &Shared, state: &mut TaskState) -> Result<(TaskOutcome, String), TaskError> {
    let bus = &shared.bus;
    let device = state.request.device.clone();
    match state.resumed_from {
        Some(from_step) => {
            info!(from_step, "resuming task");
            publish_event(bus, state, TaskEventKind::Resumed { from_step }).await;
        }
        None => {
            info!(instruction = %state.request.instruction, "task accepted");
            publish_event(
                bus,
                state,
                TaskEventKind::Accepted {
                    instruction: state.request.instruction.clone(),
                    device: device.clone(),
                    operator: bus.sender().instance.clone(),
                },
            )
            .await;
        }
    }

    let info: DeviceInfo = bus
        .query::<Heartbeat, DeviceInfo>(
            &bus.keys().device_info(&device),
            Heartbeat {
                seq: 0,
                note: "operator".into(),
            },
            DEVICE_QUERY_TIMEOUT,
        )
        .await
        .map_err(|e| {
            TaskError::Fatal(format!(
                "device {device} is not available ({e}); is a device bridge running and does \
                 `adb devices` list the phone? `mobileuse devices` shows what the bridges serve"
            ))
        })?
        .body;
    let contract = CoordinateContract::new(shared.model.config().family, info.screen)
        .map_err(|e| TaskError::Fatal(e.to_string()))?;

    if state.knowledge.is_none() {
        retrieve_knowledge(shared, state).await?;
    }
    if state.frame.is_none() {
        state.frame = Some(capture(bus, state).await?);
    }

    let mut unparseable_rounds = 0u32;
    loop {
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
                if state.step >= state.request.options.max_steps {
                    return Ok((
                        TaskOutcome::StepBudgetExhausted,
                        format!(
                            "the step budget of {} ran out",
                            state.request.options.max_steps
                        ),
                    ));
                }
                publish_event(bus, state, TaskEventKind::StepStarted { step: state.step }).await;
                match plan(shared, state, &contract).await {
                    Ok(planned) => {
                        unparseable_rounds = 0;
                        shared
                            .journal
                            .append(&state.request.task_id, &planned_entry(&planned))
                            .await?;
                        planned
                    }
                    Err(ModelError::Unparseable {
                        attempts,
                        last_error,
                        usage,
                        ..
                    }) => {
                        unparseable_rounds += 1;
                        state.counters.operator_calls += attempts;
                        state.counters.parse_retries += attempts;
                        add_usage(&mut state.counters, &usage);
                        warn!(attempts, "no usable action from the model: {last_error}");
                        if unparseable_rounds >= shared.config.max_unparseable_rounds {
                            return Err(TaskError::Fatal(format!(
                                "the model gave no usable action in {unparseable_rounds} rounds \
                                 (last error: {last_error}); check that the model and its family \
                                 (--model-family) match the server"
                            )));
                        }
                        state.feedback = Some(last_error.message_for_model());
                        continue;
                    }
                    Err(e) => return Err(TaskError::Fatal(format!("model call failed: {e}"))),
                }
            }
        };

        let step_span = info_span!("step", step = planned.step);
        let next = execute_step(shared, state, planned)
            .instrument(step_span)
            .await?;
        if let Next::Finish(outcome, reason) = next {
            return Ok((outcome, reason));
        }
    }
}

fn planned_entry(p: &Planned) -> Entry {
    Entry::Planned {
        step: p.step,
        thought: p.thought.clone(),
        description: p.description.clone(),
        action: p.action.clone(),
        action_id: p.action_id.clone(),
        confidence: p.confidence,
        usage: p.usage.clone(),
        frame_before: p.frame_before.clone(),
    }
}

fn add_usage(counters: &mut TaskCounters, usage: &[ModelUsage]) {
    for u in usage {
        counters.prompt_tokens += u64::from(u.prompt_tokens);
        counters.completion_tokens += u64::from(u.completion_tokens);
    }
}

/// Asks the model for the next action.
async fn plan(
    shared: &Shared,
    state: &mut TaskState,
    contract: &CoordinateContract,
) -> Result<Planned, ModelError> {
    let frame_before = state.frame.clone().expect("a frame before every step");
    let frame = fetch_frame(&shared.bus, &frame_before)
        .await
        .map_err(|e| ModelError::Config(format!("cannot fetch the screenshot: {e}")))?;
    let history = state
        .records
        .iter()
        .map(|r| history_line(r.step, &r.description, &r.action, contract))
        .collect::<Vec<_>>()
        .join("\n");
    let inputs = OperatorInputs {
        instruction: state.request.instruction.clone(),
        knowledge: knowledge_text(state),
        notes: state.notes.join("\n"),
        history,
        feedback: state.feedback.clone().unwrap_or_default(),
        progress: state.progress.clone().unwrap_or_default(),
    };
    let messages = operator_messages(&inputs, contract, ImageData::png(frame.bytes))?;
    let reply = ask_action(&shared.model, messages, contract, shared.config.max_reasks).await?;
    let usage = reply.total_usage();
    state.counters.operator_calls += reply.attempts;
    state.counters.parse_retries += reply.attempts - 1;
    add_usage(&mut state.counters, &reply.usage);
    Ok(Planned {
        step: state.step,
        thought: reply.parsed.thought.clone(),
        description: reply.parsed.description.clone(),
        action: reply.action,
        // Unguessable, and journaled with the plan before it is sent: a resumed operator
        // re-sends this same id, which nobody else could have used first.
        action_id: ActionId::fresh(&state.request.task_id, &format!("s{}", state.step)),
        confidence: reply.confidence,
        usage,
        frame_before,
    })
}

async fn capture(bus: &Bus, state: &TaskState) -> Result<FrameMeta, TaskError> {
    let device = &state.request.device;
    bus.query::<CaptureRequest, FrameMeta>(
        &bus.keys().capture(device),
        CaptureRequest {
            settle: Some(SettleOptions::default()),
        },
        DEVICE_QUERY_TIMEOUT,
    )
    .await
    .map(|env| env.body)
    .map_err(|e| TaskError::Fatal(format!("cannot capture the screen of {device}: {e}")))
}

async fn fetch_frame(bus: &Bus, meta: &FrameMeta) -> Result<Frame, mobileuse_protocol::QueryError> {
    bus.query::<FrameRequest, Frame>(
        &bus.keys().frame(&meta.device, &meta.frame_id),
        FrameRequest {
            format: ImageFormat::Png,
            max_side: None,
        },
        DEVICE_QUERY_TIMEOUT,
    )
    .await
    .map(|env| env.body)
}

/// Executes a planned step, asks the reflectors and the progressor, and journals it done.
async fn execute_step(
    shared: &Shared,
    state: &mut TaskState,
    planned: Planned,
) -> Result<Next, TaskError> {
    let bus = &shared.bus;
    let options = state.request.options.clone();
    // 1. Act.
    let mut feedback = None;
    let mut next = Next::Continue;
    let (execution, frame_after) = if planned.action.runs_on_device() {
        let outcome = act(bus, state, &planned).await;
        match outcome {
            Ok(ActionOutcome {
                status: ActionStatus::Executed,
                frame_after: Some(after),
                duplicate,
                ..
            }) => {
                if duplicate {
                    info!(
                        step = planned.step,
                        "the bridge had executed this action already; using its first outcome"
                    );
                }
                (StepExecution::Executed, after)
            }
            Ok(ActionOutcome {
                status,
                frame_after,
                ..
            }) => {
                let error = match status {
                    ActionStatus::Rejected { error } | ActionStatus::Failed { error } => error,
                    ActionStatus::Executed => "executed but no frame came back".to_owned(),
                };
                warn!(step = planned.step, "action failed: {error}");
                feedback = Some(format!(
                    "Your last action ({}) failed: {error}",
                    planned.action.name()
                ));
                let after = match frame_after {
                    Some(after) => after,
                    None => capture(bus, state).await?,
                };
                (StepExecution::Failed { error }, after)
            }
            Err(e) => {
                warn!(step = planned.step, "action not executed: {e}");
                feedback = Some(format!(
                    "Your last action ({}) could not be executed: {e}",
                    planned.action.name()
                ));
                let after = capture(bus, state).await?;
                (
                    StepExecution::Failed {
                        error: e.to_string(),
                    },
                    after,
                )
            }
        }
    } else {
        (StepExecution::Internal, planned.frame_before.clone())
    };

    let mut record = StepRecord {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        thought: planned.thought.clone(),
        description: planned.description.clone(),
        action: planned.action.clone(),
        action_id: planned.action_id.clone(),
        confidence: planned.confidence,
        frame_before: planned.frame_before.frame_id.clone(),
        frame_after: Some(frame_after.frame_id.clone()),
        execution,
        knowledge_used: knowledge_ids(state),
        usage: planned.usage.clone(),
    };
    publish(
        bus,
        &bus.keys().step(&record.task_id, record.step),
        record.clone(),
    )
    .await;

    // 2. Terminate goes through the Global Reflector first.
    if let Action::Terminate { status } = &planned.action {
        let first = state.terminates == 0;
        let verdict = if *status == TerminateStatus::Success && first && options.global_reflector {
            global_reflection(shared, state, &planned).await
        } else {
            let reason = if *status == TerminateStatus::Failure {
                "the operator gave up (terminate: failure)"
            } else if !first {
                "second terminate: the task ends"
            } else {
                "global reflector switched off for this task"
            };
            skip(bus, state, planned.step, ReflectionLevel::Global, reason).await;
            None
        };
        next = match (status, verdict) {
            (TerminateStatus::Failure, _) => {
                Next::Finish(TaskOutcome::Failure, "the operator reported failure".into())
            }
            (TerminateStatus::Success, Some((GlobalVerdict::NotDone, reason))) => {
                feedback = Some(format!(
                    "You said the task is done, but a check of the whole run found it is not: {reason}. Continue the task."
                ));
                Next::Continue
            }
            (TerminateStatus::Success, Some((_, reason))) => {
                Next::Finish(TaskOutcome::Success, format!("global reflector: {reason}"))
            }
            (TerminateStatus::Success, None) => {
                Next::Finish(TaskOutcome::Success, "the operator reported success".into())
            }
        };
    }

    // 3. Action reflection on demand.
    let mut reflections = Vec::new();
    let action_reflection = if planned.action.runs_on_device() {
        action_reflection(shared, state, &planned, &frame_after, &mut reflections).await
    } else {
        None
    };
    if let Some(reflection) = &action_reflection {
        if reflection.verdict != ActionVerdict::Success {
            let error = reflection
                .error
                .clone()
                .unwrap_or_else(|| format!("{:?}", reflection.verdict));
            let problem = format!("A check of your last action found a problem: {error}");
            feedback = Some(match feedback {
                Some(f) => format!("{f}\n{problem}"),
                None => problem,
            });
        }
    }
    let summary = StepSummary {
        step: planned.step,
        action: planned.action.clone(),
        description: planned.description.clone(),
        thought: planned.thought.clone(),
        action_reflection: action_reflection.clone(),
        frame_after: Some(frame_after.frame_id.clone()),
    };

    // 4. Trajectory reflection when a trigger fires.
    if matches!(next, Next::Continue) {
        let mut summaries = state.summaries.clone();
        summaries.push(summary.clone());
        let mut screens = state.screens.clone();
        screens.push(frame_after.content_hash);
        if let Some(advice) = trajectory_reflection(
            shared,
            state,
            planned.step,
            (&summaries, &screens),
            &mut reflections,
        )
        .await
        {
            feedback = Some(match feedback {
                Some(f) => format!("{f}\n{advice}"),
                None => advice,
            });
        }
    }

    // 5. Progress.
    let progress = progress(shared, state, &summary, reflections).await;

    // 6. Done.
    let counters = state.counters.clone();
    shared
        .journal
        .append(
            &state.request.task_id,
            &Entry::Done {
                record: record.clone(),
                frame_after: frame_after.clone(),
                feedback: feedback.clone(),
                progress: progress.clone(),
                counters: counters.clone(),
            },
        )
        .await?;
    record.frame_after = Some(frame_after.frame_id.clone());
    state.apply_done(record, frame_after, feedback, progress, counters);
    if let Some(last) = state.summaries.last_mut() {
        last.action_reflection = action_reflection;
    }
    publish_event(
        bus,
        state,
        TaskEventKind::StepFinished { step: planned.step },
    )
    .await;
    Ok(next)
}

async fn publish<T: mobileuse_protocol::Message>(bus: &Bus, key: &str, body: T) {
    if let Err(e) = bus.publish(key, body).await {
        warn!(%key, "could not publish: {e}");
    }
}

async fn act(
    bus: &Bus,
    state: &TaskState,
    planned: &Planned,
) -> Result<ActionOutcome, mobileuse_protocol::QueryError> {
    let settle = SettleOptions::default();
    let timeout = Duration::from_millis(u64::from(settle.max_ms)) + Duration::from_secs(30);
    bus.query::<ActionRequest, ActionOutcome>(
        &bus.keys().act(&state.request.device),
        ActionRequest {
            action_id: planned.action_id.clone(),
            action: planned.action.clone(),
            settle,
        },
        timeout,
    )
    .await
    .map(|env| env.body)
}

async fn skip(bus: &Bus, state: &TaskState, step: u32, level: ReflectionLevel, reason: &str) {
    let record = ReflectionRecord {
        task_id: state.request.task_id.clone(),
        step,
        level,
        outcome: ReflectionOutcome::Skipped {
            reason: reason.to_owned(),
        },
        usage: None,
    };
    publish(
        bus,
        &bus.keys().reflection(&state.request.task_id, step, level),
        record,
    )
    .await;
}

/// Asks a reflector through its pool; a missing or failing role is logged and skipped.
async fn reflect<Req: mobileuse_protocol::Message + Clone>(
    shared: &Shared,
    state: &mut TaskState,
    pool: &WorkerPool,
    step: u32,
    level: ReflectionLevel,
    request: Req,
) -> Option<ReflectionRecord> {
    let timeout = Duration::from_millis(shared.config.reflector_timeout_ms);
    match pool
        .request::<Req, ReflectionRecord>(request, timeout)
        .await
    {
        Ok(served) => {
            let record = served.reply.body;
            if let Some(usage) = &record.usage {
                add_usage(&mut state.counters, std::slice::from_ref(usage));
            }
            publish(
                &shared.bus,
                &shared
                    .bus
                    .keys()
                    .reflection(&state.request.task_id, step, level),
                record.clone(),
            )
            .await;
            Some(record)
        }
        Err(e) => {
            let reason = match &e {
                PoolError::NoInstance { role } => format!("no {role} is alive"),
                other => format!("{other}"),
            };
            warn!(level = level.as_str(), "reflection skipped: {reason}");
            skip(&shared.bus, state, step, level, &reason).await;
            None
        }
    }
}

async fn action_reflection(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
    frame_after: &FrameMeta,
    reflections: &mut Vec<ReflectionRecord>,
) -> Option<ActionReflection> {
    let options = &state.request.options;
    let theta = options.theta;
    let reason = if !options.action_reflector {
        Some("action reflector switched off for this task".to_owned())
    } else {
        match planned.confidence {
            Some(c) if c > theta => Some(format!("confident action: {c:.5} > theta {theta}")),
            _ => None,
        }
    };
    if let Some(reason) = reason {
        state.counters.action_reflections_skipped += 1;
        skip(
            &shared.bus,
            state,
            planned.step,
            ReflectionLevel::Action,
            &reason,
        )
        .await;
        return None;
    }
    let request = ActionReflectionRequest {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        instruction: state.request.instruction.clone(),
        action: planned.action.clone(),
        description: planned.description.clone(),
        thought: planned.thought.clone(),
        before: FrameRef {
            device: planned.frame_before.device.clone(),
            frame_id: planned.frame_before.frame_id.clone(),
        },
        after: FrameRef {
            device: frame_after.device.clone(),
            frame_id: frame_after.frame_id.clone(),
        },
    };
    let Some(record) = reflect(
        shared,
        state,
        &shared.pools.action,
        planned.step,
        ReflectionLevel::Action,
        request,
    )
    .await
    else {
        state.counters.action_reflections_skipped += 1;
        return None;
    };
    state.counters.action_reflections += 1;
    reflections.push(record.clone());
    match record.outcome {
        ReflectionOutcome::Action(reflection) => Some(reflection),
        _ => None,
    }
}

async fn trajectory_reflection(
    shared: &Shared,
    state: &mut TaskState,
    step: u32,
    (summaries, screens): (&[StepSummary], &[Option<u64>]),
    reflections: &mut Vec<ReflectionRecord>,
) -> Option<String> {
    let trigger = if state.request.options.trajectory_reflector {
        triggers::detect(summaries, screens)
    } else {
        None
    };
    let Some(trigger) = trigger else {
        state.counters.trajectory_reflections_skipped += 1;
        let reason = if state.request.options.trajectory_reflector {
            "no trigger fired"
        } else {
            "trajectory reflector switched off for this task"
        };
        skip(
            &shared.bus,
            state,
            step,
            ReflectionLevel::Trajectory,
            reason,
        )
        .await;
        return None;
    };
    let recent: Vec<StepSummary> = summaries.iter().rev().take(5).rev().cloned().collect();
    let frames = recent
        .iter()
        .filter_map(|s| s.frame_after.clone())
        .map(|frame_id| FrameRef {
            device: state.request.device.clone(),
            frame_id,
        })
        .collect();
    let request = TrajectoryReflectionRequest {
        task_id: state.request.task_id.clone(),
        step,
        instruction: state.request.instruction.clone(),
        trigger,
        recent,
        progress: state.progress.clone(),
        frames,
    };
    let record = reflect(
        shared,
        state,
        &shared.pools.trajectory,
        step,
        ReflectionLevel::Trajectory,
        request,
    )
    .await?;
    state.counters.trajectory_reflections += 1;
    reflections.push(record.clone());
    match record.outcome {
        ReflectionOutcome::Trajectory(t)
            if t.verdict == mobileuse_protocol::TrajectoryVerdict::OffTrack =>
        {
            Some(format!(
                "A review of your recent steps says you are off track: {}",
                t.advice
            ))
        }
        _ => None,
    }
}

async fn global_reflection(
    shared: &Shared,
    state: &mut TaskState,
    planned: &Planned,
) -> Option<(GlobalVerdict, String)> {
    let frames = state
        .summaries
        .iter()
        .rev()
        .filter_map(|s| s.frame_after.clone())
        .take(3)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .map(|frame_id| FrameRef {
            device: state.request.device.clone(),
            frame_id,
        })
        .collect();
    let request = GlobalReflectionRequest {
        task_id: state.request.task_id.clone(),
        step: planned.step,
        instruction: state.request.instruction.clone(),
        history: state.summaries.clone(),
        progress: state.progress.clone(),
        frames,
    };
    let record = reflect(
        shared,
        state,
        &shared.pools.global,
        planned.step,
        ReflectionLevel::Global,
        request,
    )
    .await?;
    state.counters.global_reflections += 1;
    match record.outcome {
        ReflectionOutcome::Global(g) => Some((g.verdict, g.reason)),
        _ => None,
    }
}

async fn progress(
    shared: &Shared,
    state: &mut TaskState,
    current: &StepSummary,
    reflections: Vec<ReflectionRecord>,
) -> Option<String> {
    let bus = &shared.bus;
    let key = bus.keys().progress(&state.request.task_id, current.step);
    let skipped = |reason: String| ProgressRecord {
        task_id: state.request.task_id.clone(),
        step: current.step,
        progress: None,
        skipped: Some(reason),
        usage: None,
    };
    if !state.request.options.progressor {
        publish(
            bus,
            &key,
            skipped("progressor switched off for this task".into()),
        )
        .await;
        return None;
    }
    let request = ProgressRequest {
        task_id: state.request.task_id.clone(),
        step: current.step,
        instruction: state.request.instruction.clone(),
        previous: state.progress.clone(),
        history: state.summaries.clone(),
        current: current.clone(),
        reflections,
    };
    let timeout = Duration::from_millis(shared.config.reflector_timeout_ms);
    match shared
        .pools
        .progressor
        .request::<ProgressRequest, ProgressRecord>(request, timeout)
        .await
    {
        Ok(served) => {
            let record = served.reply.body;
            state.counters.progress_updates += 1;
            if let Some(usage) = &record.usage {
                add_usage(&mut state.counters, std::slice::from_ref(usage));
            }
            publish(bus, &key, record.clone()).await;
            record.progress
        }
        Err(e) => {
            warn!("progress skipped: {e}");
            publish(bus, &key, skipped(e.to_string())).await;
            None
        }
    }
}

/// How many knowledge items a task gets, and how long the knowledge service may take.
const KNOWLEDGE_LIMIT: u32 = 5;
const KNOWLEDGE_TIMEOUT: Duration = Duration::from_secs(3);

/// Retrieves K_I for the instruction from the knowledge service (when the task has knowledge
/// on) and journals it, so a resumed task uses the same items. An absent or failing service
/// means no knowledge, never a failed task.
async fn retrieve_knowledge(shared: &Shared, state: &mut TaskState) -> Result<(), TaskError> {
    let items = if state.request.options.knowledge {
        let bus = &shared.bus;
        let query = mobileuse_protocol::KnowledgeQuery {
            instruction: state.request.instruction.clone(),
            app: None,
            limit: KNOWLEDGE_LIMIT,
        };
        match bus
            .query::<_, mobileuse_protocol::KnowledgeReply>(
                &bus.keys().knowledge_query(),
                query,
                KNOWLEDGE_TIMEOUT,
            )
            .await
        {
            Ok(reply) => {
                let items: Vec<_> = reply.body.items.into_iter().map(|s| s.item).collect();
                info!(items = items.len(), "knowledge retrieved");
                items
            }
            Err(e) => {
                info!("going on without knowledge: {e}");
                Vec::new()
            }
        }
    } else {
        Vec::new()
    };
    shared
        .journal
        .append(
            &state.request.task_id,
            &Entry::Knowledge {
                items: items.clone(),
            },
        )
        .await?;
    state.knowledge = Some(items);
    Ok(())
}

/// K_I as the prompt shows it, one item a line.
fn knowledge_text(state: &TaskState) -> String {
    state
        .knowledge
        .iter()
        .flatten()
        .map(|k| format!("- [{}] {}", k.app, k.text))
        .collect::<Vec<_>>()
        .join("\n")
}

fn knowledge_ids(state: &TaskState) -> Vec<mobileuse_protocol::KnowledgeId> {
    state
        .knowledge
        .iter()
        .flatten()
        .map(|k| k.knowledge_id.clone())
        .collect()
}
