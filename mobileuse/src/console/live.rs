//! The tasks started from the console, followed with `mobileuse run`'s own code
//! ([`crate::run::follow`]) and kept as a list of items the page receives as server-sent
//! events: every item so far when it connects, then each new one as it comes.

use std::collections::HashMap;
use std::convert::Infallible;
use std::sync::{Arc, Mutex};

use axum::response::sse::{Event, KeepAlive, Sse};
use futures::Stream;
use mobileuse_protocol::{
    DeviceSerial, InstanceId, ModelCallRecord, ProgressRecord, ReflectionRecord, StepOutcomeRecord,
    StepRecord, TaskEvent, TaskId,
};
use mobileuse_runtime::shutdown::Shutdown;
use serde::Serialize;
use serde_json::{json, Value};
use tokio::sync::broadcast;

use crate::run::{Followed, Watcher};

/// Every task this console started, by id.
#[derive(Default)]
pub(crate) struct Tasks(Mutex<HashMap<TaskId, Arc<LiveTask>>>);

impl Tasks {
    pub fn insert(&self, task: Arc<LiveTask>) {
        self.lock().insert(task.task_id.clone(), task);
    }

    pub fn get(&self, task_id: &TaskId) -> Option<Arc<LiveTask>> {
        self.lock().get(task_id).cloned()
    }

    /// Newest first.
    pub fn summaries(&self) -> Vec<Value> {
        let mut tasks: Vec<Arc<LiveTask>> = self.lock().values().cloned().collect();
        tasks.sort_by_key(|t| std::cmp::Reverse(t.started));
        tasks.iter().map(|t| t.summary()).collect()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<TaskId, Arc<LiveTask>>> {
        self.0
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// One followed task: what was heard so far, and a channel for what comes next.
pub(crate) struct LiveTask {
    pub task_id: TaskId,
    pub operator: InstanceId,
    pub device: DeviceSerial,
    pub instruction: String,
    started: std::time::SystemTime,
    state: Mutex<LiveState>,
    sender: broadcast::Sender<Value>,
}

#[derive(Default)]
struct LiveState {
    items: Vec<Value>,
    /// `running`, or the outcome once the operator confirmed it (`error` when following failed).
    ended: Option<String>,
}

impl LiveTask {
    pub fn new(
        task_id: TaskId,
        operator: InstanceId,
        device: DeviceSerial,
        instruction: String,
    ) -> Arc<LiveTask> {
        Arc::new(LiveTask {
            task_id,
            operator,
            device,
            instruction,
            started: std::time::SystemTime::now(),
            state: Mutex::default(),
            sender: broadcast::channel(1024).0,
        })
    }

    fn state(&self) -> std::sync::MutexGuard<'_, LiveState> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    pub fn summary(&self) -> Value {
        json!({
            "task_id": self.task_id,
            "operator": self.operator,
            "device": self.device,
            "instruction": self.instruction,
            "state": self.state().ended.clone().unwrap_or_else(|| "running".into()),
        })
    }

    /// Keeps an item and sends it to every page following the task.
    fn push(&self, kind: &str, body: Value) {
        let item = json!({ "kind": kind, "body": body });
        let mut state = self.state();
        if state.ended.is_some() {
            return;
        }
        if let Some(outcome) = match kind {
            "result" => Some(body["outcome"].as_str().unwrap_or("unknown").to_owned()),
            "error" => Some("error".to_owned()),
            _ => None,
        } {
            state.ended = Some(outcome);
        }
        state.items.push(item.clone());
        // Sent under the lock, so a page that subscribes in between misses nothing and
        // gets nothing twice. No receiver is no error.
        let _ = self.sender.send(item);
    }

    /// The task's items as server-sent events: those so far, then the new ones, until the
    /// result (or the console stopping).
    pub fn events(
        self: &Arc<Self>,
        shutdown: Shutdown,
    ) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
        let (past, ended, receiver) = {
            let state = self.state();
            (
                state.items.clone(),
                state.ended.is_some(),
                self.sender.subscribe(),
            )
        };
        let past = futures::stream::iter(past);
        let future = futures::stream::unfold(
            (receiver, shutdown, ended),
            |(mut receiver, shutdown, ended)| async move {
                if ended {
                    return None;
                }
                loop {
                    let item = tokio::select! {
                        item = receiver.recv() => item,
                        () = shutdown.wait() => return None,
                    };
                    match item {
                        Ok(item) => {
                            let last = matches!(item["kind"].as_str(), Some("result" | "error"));
                            return Some((item, (receiver, shutdown, last)));
                        }
                        // A page too slow for 1024 items misses some; it can reload.
                        Err(broadcast::error::RecvError::Lagged(_)) => continue,
                        Err(broadcast::error::RecvError::Closed) => return None,
                    }
                }
            },
        );
        let stream = futures::StreamExt::map(futures::StreamExt::chain(past, future), |item| {
            let kind = item["kind"].as_str().unwrap_or("item").to_owned();
            Ok(Event::default().event(kind).data(item["body"].to_string()))
        });
        Sse::new(stream).keep_alive(KeepAlive::default())
    }

    /// How following ended.
    pub fn ended(&self, followed: anyhow::Result<Followed>) {
        match followed {
            Ok(Followed::Finished(result)) => self.push("result", to_json(&result)),
            Ok(Followed::Interrupted) => self.push(
                "error",
                json!({ "message": "the console stopped following the task; it goes on in the operator" }),
            ),
            Err(e) => self.push("error", json!({ "message": crate::error_text(&e) })),
        }
    }
}

fn to_json<T: Serialize>(body: &T) -> Value {
    serde_json::to_value(body).unwrap_or(Value::Null)
}

/// The console's [`Watcher`]: each record becomes an item of the task (wrapped in
/// [`crate::run::Once`], so a record the run record and the live feed both bring counts once).
pub(crate) struct Page(pub Arc<LiveTask>);

impl Watcher for Page {
    fn step(&mut self, step: &StepRecord) {
        let mut body = to_json(step);
        body["action_text"] = Value::String(crate::run::describe(&step.action));
        self.0.push("step", body);
    }

    fn reflection(&mut self, reflection: &ReflectionRecord) {
        let mut body = to_json(reflection);
        body["text"] = Value::String(crate::run::reflection_text(reflection));
        self.0.push("reflection", body);
    }

    fn progress(&mut self, progress: &ProgressRecord) {
        self.0.push("progress", to_json(progress));
    }

    fn event(&mut self, event: &TaskEvent) {
        self.0.push("event", to_json(&event.event));
    }

    fn outcome(&mut self, outcome: &StepOutcomeRecord) {
        self.0.push(
            "outcome",
            json!({ "step": outcome.step, "timings": outcome.timings, "duplicate": outcome.duplicate }),
        );
    }

    /// A model call's numbers; its prompt and reply stay in the record and its report.
    fn call(&mut self, call: &ModelCallRecord) {
        self.0.push(
            "call",
            json!({
                "seq": call.seq,
                "step": call.step,
                "role": call.role,
                "model": call.call.model,
                "prompt_tokens": call.call.prompt_tokens,
                "completion_tokens": call.call.completion_tokens,
                "latency_ms": call.call.latency_ms,
            }),
        );
    }
}
