//! The console's routes:
//!
//! | route | what |
//! |---|---|
//! | `GET /` (`/console.js`, `/console.css`) | the page |
//! | `GET /api/devices` | the phones the bridges serve (`device/*/info`) |
//! | `GET /api/devices/{serial}/screen` | a fresh screenshot, PNG (`capture`, `frame/*`) |
//! | `GET /api/devices/{serial}/frames/{frame_id}` | a frame the bridge holds, PNG |
//! | `GET /api/tasks` | the tasks this console started, newest first |
//! | `POST /api/tasks` | start a task (JSON: instruction, device, theta, switches, max_steps) |
//! | `GET /api/tasks/{task_id}/events` | the task's steps, reflections, progress, outcomes, model calls and result (SSE) |
//! | `POST /api/tasks/{task_id}/follow` | follow a task started elsewhere (its summary); then `events` as for the console's own, its recorded steps first |
//! | `POST /api/tasks/{task_id}/cancel` | ask its operator to cancel it (every operator, for a task started elsewhere) |
//! | `GET /api/runs` | the recorder's run records, newest first |
//! | `GET /runs/{task_id}/report` | a run's HTML report (`mobileuse report`) |
//! | `GET /api/knowledge?q=..&app=..&limit=..` | knowledge retrieval (`knowledge/query`) |
//!
//! Errors are JSON `{"error": "..."}` (text for the report) saying what to do.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::{Path, Query, State};
use axum::http::{header, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use mobileuse_protocol::limits::{MAX_HISTORY_STEPS, MAX_INSTRUCTION_CHARS};
use mobileuse_protocol::{
    Device, DeviceSerial, FrameId, FrameRequest, TaskId, TaskOptions, TaskRequest,
};
use mobileuse_recorder::record::Record;
use serde::Deserialize;
use serde_json::{json, Value};

use super::live::{LiveTask, Page};
use super::{access, page, Console};
use crate::run::{Once, Submitted};
use crate::runs::outcome_name;

type Shared = State<Arc<Console>>;

/// An error the page shows as it is.
pub(super) struct ApiError(StatusCode, String);

impl ApiError {
    fn bad(message: impl Into<String>) -> ApiError {
        ApiError(StatusCode::BAD_REQUEST, message.into())
    }
    fn not_found(message: impl Into<String>) -> ApiError {
        ApiError(StatusCode::NOT_FOUND, message.into())
    }
    fn bus(error: &anyhow::Error) -> ApiError {
        ApiError(StatusCode::BAD_GATEWAY, crate::error_text(error))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(json!({ "error": self.1 }))).into_response()
    }
}

type ApiResult<T> = Result<T, ApiError>;

pub(super) fn router(console: Arc<Console>) -> Router {
    Router::new()
        .route("/", get(page::index))
        .route("/console.js", get(page::script))
        .route("/console.css", get(page::style))
        .route("/api/devices", get(devices))
        .route("/api/devices/{serial}/screen", get(screen))
        .route("/api/devices/{serial}/frames/{frame_id}", get(frame))
        .route("/api/tasks", get(tasks).post(start))
        .route("/api/tasks/{task_id}/events", get(events))
        .route("/api/tasks/{task_id}/cancel", post(cancel))
        .route("/api/tasks/{task_id}/follow", post(follow_task))
        .route("/api/runs", get(runs))
        .route("/runs/{task_id}/report", get(report))
        .route("/api/knowledge", get(knowledge))
        .layer(axum::middleware::from_fn_with_state(
            console.clone(),
            access::require_token,
        ))
        .with_state(console)
}

/// How long the console collects the bridges' answers about their phones.
const DEVICES_WAIT: Duration = Duration::from_millis(1500);
/// Deadline of a screenshot or frame from a bridge.
const FRAME_WAIT: Duration = Duration::from_secs(15);
/// The longer side of the screenshots the page shows.
const SCREEN_SIDE: u32 = 800;

async fn devices(State(console): Shared) -> ApiResult<Json<Value>> {
    let devices = crate::devices::list(&console.bus, DEVICES_WAIT)
        .await
        .map_err(|e| ApiError::bus(&e))?;
    let devices: Vec<Value> = devices
        .iter()
        .map(|d| {
            json!({
                "serial": d.serial,
                "model": d.model,
                "state": d.state,
                "screen": d.screen,
                "android": d.android_version,
                "bridge": d.bridge,
            })
        })
        .collect();
    Ok(Json(Value::Array(devices)))
}

fn serial(text: &str) -> ApiResult<DeviceSerial> {
    DeviceSerial::new(text).map_err(|e| ApiError::bad(format!("device {text:?}: {e}")))
}

fn png(bytes: Vec<u8>) -> Response {
    (
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        bytes,
    )
        .into_response()
}

/// A fresh screenshot, as `mobileuse screenshot` takes it.
async fn screen(State(console): Shared, Path(text): Path<String>) -> ApiResult<Response> {
    let device = Device::new(&console.bus, serial(&text)?).with_timeout(FRAME_WAIT);
    let meta = device
        .capture(None)
        .await
        .map_err(|e| ApiError::bus(&anyhow::Error::new(e)))?;
    let frame = device
        .frame(
            &meta.frame_id,
            FrameRequest::png().max_side(Some(SCREEN_SIDE)),
        )
        .await
        .map_err(|e| ApiError::bus(&anyhow::Error::new(e)))?;
    Ok(png(frame.bytes))
}

/// A frame a step named, from the bridge that holds it.
async fn frame(
    State(console): Shared,
    Path((text, frame_id)): Path<(String, String)>,
) -> ApiResult<Response> {
    let device = Device::new(&console.bus, serial(&text)?).with_timeout(FRAME_WAIT);
    let frame_id = FrameId::new(frame_id).map_err(|e| ApiError::bad(format!("frame id: {e}")))?;
    let frame = device
        .frame(&frame_id, FrameRequest::png().max_side(Some(SCREEN_SIDE)))
        .await
        .map_err(|e| ApiError::not_found(crate::error_text(&anyhow::Error::new(e))))?;
    Ok(png(frame.bytes))
}

async fn tasks(State(console): Shared) -> Json<Value> {
    Json(Value::Array(console.tasks.summaries()))
}

/// The form: what `mobileuse run` takes as flags. Numbers may come as text (a form field),
/// so a bad one gets the same advice as on the command line.
#[derive(Debug, Deserialize)]
pub(super) struct StartForm {
    instruction: String,
    device: String,
    theta: Option<Value>,
    max_steps: Option<Value>,
    action_reflector: Option<bool>,
    trajectory_reflector: Option<bool>,
    global_reflector: Option<bool>,
    progressor: Option<bool>,
    knowledge: Option<bool>,
}

impl StartForm {
    /// The task's options, checked as `mobileuse run` checks its flags.
    fn options(&self) -> ApiResult<TaskOptions> {
        let defaults = TaskOptions::default();
        let text = |value: &Value| match value {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        let theta = match &self.theta {
            None | Some(Value::Null) => defaults.theta,
            Some(value) => crate::run::finite_theta(&text(value))
                .map_err(|e| ApiError::bad(format!("theta: {e}")))?,
        };
        let max_steps = match &self.max_steps {
            None | Some(Value::Null) => defaults.max_steps,
            Some(value) => match text(value).trim().parse::<u32>() {
                Ok(n) if n >= 1 && n as usize <= MAX_HISTORY_STEPS => n,
                _ => {
                    return Err(ApiError::bad(format!(
                        "max steps {}: give a whole number from 1 to {MAX_HISTORY_STEPS}",
                        text(value)
                    )))
                }
            },
        };
        Ok(TaskOptions {
            max_steps,
            action_reflector: self.action_reflector.unwrap_or(defaults.action_reflector),
            trajectory_reflector: self
                .trajectory_reflector
                .unwrap_or(defaults.trajectory_reflector),
            global_reflector: self.global_reflector.unwrap_or(defaults.global_reflector),
            progressor: self.progressor.unwrap_or(defaults.progressor),
            knowledge: self.knowledge.unwrap_or(defaults.knowledge),
            theta,
        })
    }
}

/// Starts a task as `mobileuse run` does and follows it in the background.
async fn start(State(console): Shared, Json(form): Json<StartForm>) -> ApiResult<Json<Value>> {
    let instruction = form.instruction.trim().to_owned();
    if instruction.is_empty() {
        return Err(ApiError::bad(
            "the instruction is empty: say what to do, e.g. \"Create a note titled Groceries\"",
        ));
    }
    if instruction.chars().count() > MAX_INSTRUCTION_CHARS {
        return Err(ApiError::bad(format!(
            "the instruction is longer than {MAX_INSTRUCTION_CHARS} characters; shorten it"
        )));
    }
    let options = form.options()?;
    if form.device.trim().is_empty() {
        return Err(ApiError::bad("choose a phone"));
    }
    let device = serial(form.device.trim())?;
    let served = crate::devices::list(&console.bus, DEVICES_WAIT)
        .await
        .map_err(|e| ApiError::bus(&e))?;
    if !served.iter().any(|d| d.serial == device) {
        return Err(ApiError::bad(format!(
            "no bridge serves {device}; the phones list shows what is served, and `adb devices` \
             what adb sees"
        )));
    }
    let request = TaskRequest {
        task_id: TaskId::random(),
        instruction: instruction.clone(),
        device: device.clone(),
        options,
    };
    let submitted = crate::run::submit(&console.bus, request)
        .await
        .map_err(|e| ApiError::bus(&e))?;
    let task = LiveTask::new(
        submitted.task_id.clone(),
        submitted.operator.clone(),
        device,
        instruction,
    );
    Ok(Json(keep_following(&console, task, |_| {}, submitted)))
}

/// Keeps `task` in the console's list and follows it in the background, after `before` gave
/// its page what is known already; its summary.
fn keep_following(
    console: &Arc<Console>,
    task: Arc<LiveTask>,
    before: impl FnOnce(&mut Once<Page>),
    submitted: Submitted,
) -> Value {
    console.tasks.insert(task.clone());
    let summary = task.summary();
    let mut page = Once::new(Page(task.clone()));
    before(&mut page);
    let follower = console.clone();
    tokio::spawn(async move {
        let followed = crate::run::follow(
            &follower.bus,
            submitted,
            &mut page,
            follower.task_timeout,
            &follower.shutdown,
        )
        .await;
        task.ended(followed);
    });
    summary
}

/// Follows a task this console did not start (`mobileuse run`, another console, a script):
/// its operator found by asking every operator (subscribed to the task first), then what the
/// recorder's record holds so far (its instruction, phone and steps), then the live feed.
/// A task the console follows already gives its summary.
async fn follow_task(State(console): Shared, Path(text): Path<String>) -> ApiResult<Json<Value>> {
    let task_id = task_id(&text)?;
    if let Some(task) = console.tasks.get(&task_id) {
        return Ok(Json(task.summary()));
    }
    let (submitted, _) = crate::run::attach(&console.bus, &task_id)
        .await
        .map_err(|e| ApiError::bus(&e))?;
    let reader = console.clone();
    let record = tokio::task::spawn_blocking(move || record(&reader, &text))
        .await
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))??;
    let Some(request) = record.request.clone() else {
        return Err(ApiError::not_found(format!(
            "the record of task {task_id} does not hold its request yet; try again in a moment"
        )));
    };
    let task = LiveTask::new(
        task_id,
        submitted.operator.clone(),
        request.device,
        request.instruction,
    );
    let replay = |page: &mut Once<Page>| page.replay(record.items());
    Ok(Json(keep_following(&console, task, replay, submitted)))
}

fn task_id(text: &str) -> ApiResult<TaskId> {
    TaskId::new(text).map_err(|e| ApiError::bad(format!("task id {text:?}: {e}")))
}

fn started_here(console: &Console, text: &str) -> ApiResult<Arc<LiveTask>> {
    console.tasks.get(&task_id(text)?).ok_or_else(|| {
        ApiError::not_found(format!(
            "this console did not start task {text}; its record is in the run history once \
             the recorder has it"
        ))
    })
}

async fn events(State(console): Shared, Path(text): Path<String>) -> ApiResult<Response> {
    let task = started_here(&console, &text)?;
    Ok(task.events(console.shutdown.clone()).into_response())
}

/// Cancels a task: through the operator that accepted it when this console started it, else
/// (a task `mobileuse run` or another console started) by asking every operator.
async fn cancel(State(console): Shared, Path(text): Path<String>) -> ApiResult<Json<Value>> {
    let task_id = task_id(&text)?;
    let cancelling = match console.tasks.get(&task_id) {
        Some(task) => crate::run::cancel(&console.bus, &task.operator, &task.task_id).await,
        None => crate::run::cancel_anywhere(&console.bus, &task_id)
            .await
            .map(|answers| answers.iter().any(|(_, cancelling)| *cancelling)),
    }
    .map_err(|e| ApiError::bus(&e))?;
    Ok(Json(
        json!({ "task_id": task_id, "cancelling": cancelling }),
    ))
}

/// The record folder of `text` under the runs directory, and nowhere else.
fn record(console: &Console, text: &str) -> ApiResult<Record> {
    // A task id is never `.` or `..`, so the folder is under the runs directory.
    let id = task_id(text)?;
    let dir = console.runs.path().join(id.key_chunk());
    Record::load(&dir).map_err(|_| {
        ApiError::not_found(format!(
            "no run record {text} in {}; the recorder writes one per task",
            console.runs.path().display()
        ))
    })
}

async fn runs(State(console): Shared) -> ApiResult<Json<Value>> {
    let dir = console.runs.path();
    let records = tokio::task::spawn_blocking(move || Record::list(&dir))
        .await
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    let runs: Vec<Value> = records
        .iter()
        .rev()
        .map(|r| {
            json!({
                "task_id": r.name,
                "outcome": outcome_name(r.result()),
                "finished": r.result().is_some(),
                "steps": r.steps().len(),
                "instruction": r.request.as_ref().map(|q| q.instruction.clone()),
                "device": r.request.as_ref().map(|q| q.device.to_string()),
            })
        })
        .collect();
    Ok(Json(Value::Array(runs)))
}

/// A run's report, the page `mobileuse report` writes.
async fn report(State(console): Shared, Path(text): Path<String>) -> Response {
    let rendered = tokio::task::spawn_blocking(move || {
        record(&console, &text).map(|r| crate::report::render(&[&r]))
    })
    .await;
    match rendered {
        Ok(Ok(html)) => Html(html).into_response(),
        Ok(Err(ApiError(status, message))) => (status, message).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

#[derive(Debug, Deserialize)]
pub(super) struct KnowledgeSearch {
    q: String,
    app: Option<String>,
    limit: Option<u32>,
}

async fn knowledge(
    State(console): Shared,
    Query(search): Query<KnowledgeSearch>,
) -> ApiResult<Json<Value>> {
    if search.q.trim().is_empty() {
        return Err(ApiError::bad(
            "type what to search for, e.g. \"create a note\"",
        ));
    }
    let app = search.app.filter(|a| !a.trim().is_empty());
    let limit = search.limit.unwrap_or(5).clamp(1, 50);
    let items = crate::knowledge::search_bus(&console.bus, &search.q, app, limit)
        .await
        .map_err(|e| ApiError::bus(&e))?;
    Ok(Json(serde_json::to_value(items).unwrap_or(Value::Null)))
}
