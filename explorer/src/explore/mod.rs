//! One exploration run: open the app, then until the step or time budget runs out (or the
//! explorer says it has seen enough): the exploring model proposes an action (temperature
//! above 0, [`propose`]), the safety check refuses what exploration never does and the
//! bridge executes the rest ([`execute`]), the summarizer turns the before/after pair into
//! knowledge items (or nothing) that go into the store, and every few steps the critic looks
//! at the last frames and advises where to go next ([`learn`]).
//!
//! The device is reached only through the typed device client, like the operator does.

mod execute;
mod learn;
mod propose;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub(super) use mobileuse_model::or_none;
use mobileuse_model::{CoordinateContract, ImageData, ModelClient};
use mobileuse_protocol::{
    Bus, Device, ErrorCode, ExploreReport, ExploreRequest, FrameMeta, KnowledgeItem, QueryError,
    ServiceError,
};
use tracing::{info, info_span, warn, Instrument};

use crate::store::KnowledgeStore;
use execute::Executed;
use propose::Proposal;

pub use learn::knowledge_lines;

/// The models an exploration calls.
pub struct Models {
    /// The exploring agent (temperature above 0).
    pub explorer: ModelClient,
    /// Summarizer and critic (the configured temperature of the role's model).
    pub reviewer: ModelClient,
}

/// How exploration runs, beyond the request's budget.
#[derive(Debug, Clone)]
pub struct ExploreSettings {
    /// Ask the critic after every this many steps (0: never).
    pub critic_every: u32,
    /// How many recent frames the critic sees.
    pub critic_frames: usize,
    /// Re-asks after an unparseable reply, within one step.
    pub max_reasks: u32,
}

/// One step as the history and the critic see it.
#[derive(Debug, Clone)]
struct Step {
    line: String,
    frame_after: Option<FrameMeta>,
}

/// What is kept when the time budget cuts a run short.
#[derive(Debug, Default)]
struct Outcome {
    learned: Vec<KnowledgeItem>,
    steps: u32,
}

/// One run in progress: what it works with and what it has seen.
struct Exploration<'a> {
    models: &'a Models,
    store: &'a Arc<Mutex<KnowledgeStore>>,
    settings: &'a ExploreSettings,
    request: &'a ExploreRequest,
    device: Device,
    contract: CoordinateContract,
    history: Vec<Step>,
    /// What the next proposal hears about the last one (refused, failed, the critic's advice).
    feedback: String,
    /// Proposals in a row without a usable action.
    unparseable: u32,
}

fn unavailable(message: String) -> ServiceError {
    ServiceError::new(ErrorCode::Unavailable, message)
}

/// Runs one exploration; the report lists what it stored (merged duplicates included).
pub async fn explore(
    bus: &Bus,
    models: &Models,
    store: &Arc<Mutex<KnowledgeStore>>,
    settings: &ExploreSettings,
    request: ExploreRequest,
) -> Result<ExploreReport, ServiceError> {
    let span = info_span!("explore", run_id = %request.run_id, device = %request.device, app = %request.app);
    async move {
        let started = Instant::now();
        let budget = Duration::from_millis(request.max_duration_ms);
        let mut outcome = Outcome::default();
        let run = run(bus, models, store, settings, &request, &mut outcome);
        let ended = tokio::time::timeout(budget, run).await;
        let device = Device::new(bus, request.device.clone());
        if let Err(e) = device.release(request.run_id.as_str()).await {
            warn!("could not give the phone back (it frees itself when the explorer stops): {e}");
        }
        let stopped_because = match ended {
            Ok(Ok(reason)) => reason,
            Ok(Err(e)) if outcome.learned.is_empty() && outcome.steps == 0 => return Err(e),
            Ok(Err(e)) => format!("stopped by an error: {}", e.message),
            Err(_) => format!("the time budget of {} ms ran out", request.max_duration_ms),
        };
        info!(
            steps = outcome.steps,
            learned = outcome.learned.len(),
            elapsed_ms = started.elapsed().as_millis() as u64,
            "exploration finished: {stopped_because}"
        );
        Ok(ExploreReport {
            run_id: request.run_id.clone(),
            steps: outcome.steps,
            learned: outcome.learned,
            stopped_because,
        })
    }
    .instrument(span)
    .await
}

/// The phone, taken for this run (one driver per phone), and the model's coordinate contract
/// for its screen.
async fn reach(
    bus: &Bus,
    models: &Models,
    request: &ExploreRequest,
) -> Result<(Device, CoordinateContract), ServiceError> {
    let device = Device::new(bus, request.device.clone());
    // A phone a task drives is not explored under it.
    if let Err(e) = device.lease(request.run_id.as_str()).await {
        if matches!(e.source, QueryError::Service(_)) {
            return Err(unavailable(e.source.to_string()));
        }
        warn!("exploring without a lease on the phone: {e}");
    }
    let info = device.info("explorer").await.map_err(|e| {
        unavailable(format!(
            "device {} is not available ({}); is a device bridge running? `mobileuse devices` \
             shows what the bridges serve",
            e.device, e.source
        ))
    })?;
    let contract = CoordinateContract::new(models.explorer.family(), info.screen)
        .map_err(|e| unavailable(e.to_string()))?;
    Ok((device, contract))
}

/// Reaches the phone, opens the app, then explores step by step; returns why it stopped.
async fn run(
    bus: &Bus,
    models: &Models,
    store: &Arc<Mutex<KnowledgeStore>>,
    settings: &ExploreSettings,
    request: &ExploreRequest,
    outcome: &mut Outcome,
) -> Result<String, ServiceError> {
    let (device, contract) = reach(bus, models, request).await?;
    let mut run = Exploration {
        models,
        store,
        settings,
        request,
        device,
        contract,
        history: Vec::new(),
        feedback: String::new(),
        unparseable: 0,
    };
    let mut frame = run.open_app().await?;
    loop {
        if outcome.steps >= request.max_steps {
            return Ok(format!("the step budget of {} ran out", request.max_steps));
        }
        let step = outcome.steps;
        let knowledge = learn::stored_knowledge(store, &request.app).await;
        let before = run.fetch(&frame).await?;
        let proposal = run.propose(&knowledge, before.clone()).await?;
        outcome.steps += 1;
        let reply = match proposal {
            Proposal::Act(reply) => reply,
            Proposal::AskAgain => continue,
            Proposal::Stop(reason) => return Ok(reason),
        };
        match run.execute(step, &reply).await? {
            Executed::NotOnDevice => {}
            Executed::Failed { frame: now } => frame = now,
            Executed::Done { line, frame: after } if unchanged(&frame, &after) => {
                // Nothing to learn from: say so, so the next proposal tries something else.
                run.feedback = format!(
                    "Your last action ({line}) left the screen as it was. Try another element, \
                     or if it was a swipe, the other direction."
                );
                frame = after;
            }
            Executed::Done { line, frame: after } => {
                if let Some(back) = run.stay_in_app().await? {
                    // Left the app: nothing learned about it from this step.
                    frame = back;
                    continue;
                }
                run.learn(
                    step,
                    (&line, &reply.parsed.thought),
                    &knowledge,
                    before,
                    &after,
                    outcome,
                )
                .await?;
                frame = after;
                run.advise(step, outcome.steps, &knowledge).await;
            }
        }
    }
}

/// Whether an action left the screen as it was (the bridge's content hash of both frames).
fn unchanged(before: &FrameMeta, after: &FrameMeta) -> bool {
    matches!((before.content_hash, after.content_hash), (Some(b), Some(a)) if a == b)
}

impl Exploration<'_> {
    /// A frame the bridge holds, as the models see it: asked in the exploring model's
    /// encoding (the reviewer's client re-encodes it if its own differs).
    async fn fetch(&self, frame: &FrameMeta) -> Result<ImageData, ServiceError> {
        let encoding = self.models.explorer.config().image;
        encoding
            .fetch(&self.device, &frame.frame_id, self.contract.image_size())
            .await
            .map_err(unavailable)
    }
}
