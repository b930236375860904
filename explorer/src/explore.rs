//! One exploration run: open the app, then until the step or time budget runs out (or the
//! explorer says it has seen enough): the exploring model proposes an action (temperature
//! above 0), the safety check refuses what exploration never does ([`crate::safety`]), the
//! bridge executes the rest, the summarizer turns the before/after pair into knowledge
//! items (or nothing) that go into the store, and every few steps the critic looks at the
//! last frames and advises where to go next.
//!
//! The device is reached only through the bridge's queryables (`device/{serial}/info`,
//! `capture`, `frame/{id}`, `act`), like the operator does.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mobileuse_model::{
    ask_action, history_line, labelled_field, ChatMessage, CoordinateContract, ImageData,
    ModelClient, ModelError, PromptRole,
};
use mobileuse_protocol::{
    Action, ActionId, ActionOutcome, ActionRequest, ActionStatus, Bus, CaptureRequest, DeviceInfo,
    ErrorCode, ExploreReport, ExploreRequest, Frame, FrameMeta, FrameRequest, Heartbeat,
    ImageFormat, KnowledgeItem, ServiceError, SettleOptions,
};
use tracing::{debug, info, info_span, warn, Instrument};

use crate::safety;
use crate::store::{Added, KnowledgeStore};

const DEVICE_QUERY_TIMEOUT: Duration = Duration::from_secs(10);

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

fn unavailable(message: String) -> ServiceError {
    ServiceError::new(ErrorCode::Unavailable, message)
}

fn or_none(s: &str) -> &str {
    if s.trim().is_empty() {
        "(none)"
    } else {
        s
    }
}

async fn capture(bus: &Bus, request: &ExploreRequest) -> Result<FrameMeta, ServiceError> {
    bus.query::<CaptureRequest, FrameMeta>(
        &bus.keys().capture(&request.device),
        CaptureRequest {
            settle: Some(SettleOptions::default()),
        },
        DEVICE_QUERY_TIMEOUT,
    )
    .await
    .map(|env| env.body)
    .map_err(|e| {
        unavailable(format!(
            "cannot capture the screen of {}: {e}",
            request.device
        ))
    })
}

async fn fetch(bus: &Bus, meta: &FrameMeta) -> Result<ImageData, ServiceError> {
    bus.query::<FrameRequest, Frame>(
        &bus.keys().frame(&meta.device, &meta.frame_id),
        FrameRequest {
            format: ImageFormat::Png,
            max_side: None,
        },
        DEVICE_QUERY_TIMEOUT,
    )
    .await
    .map(|env| ImageData::png(env.body.bytes))
    .map_err(|e| unavailable(format!("cannot fetch frame {}: {e}", meta.frame_id)))
}

async fn act(
    bus: &Bus,
    request: &ExploreRequest,
    action_id: ActionId,
    action: Action,
) -> Result<ActionOutcome, String> {
    let settle = SettleOptions::default();
    let timeout = Duration::from_millis(u64::from(settle.max_ms)) + Duration::from_secs(30);
    bus.query::<ActionRequest, ActionOutcome>(
        &bus.keys().act(&request.device),
        ActionRequest {
            action_id,
            action,
            settle,
        },
        timeout,
    )
    .await
    .map(|env| env.body)
    .map_err(|e| e.to_string())
}

/// The knowledge lines of a summarizer reply: the `- ` items after `Knowledge:`; none when
/// it says there is nothing (or lists nothing).
pub fn knowledge_lines(reply: &str) -> Vec<String> {
    let is_nothing = |l: &str| {
        matches!(
            l.to_ascii_lowercase().trim_end_matches('.'),
            "none" | "nothing" | "(none)" | "nothing new" | "n/a" | ""
        )
    };
    let mut lines = reply.lines();
    let mut inline = None;
    for line in lines.by_ref() {
        let cleaned = line.trim().trim_start_matches(['*', '#', ' ']);
        if cleaned.len() >= 9 && cleaned[..9].eq_ignore_ascii_case("knowledge") {
            let rest = cleaned[9..].trim_start_matches('*').trim_start();
            if let Some(value) = rest.strip_prefix(':') {
                inline = Some(value.trim_start_matches('*').trim().to_owned());
                break;
            }
        }
    }
    let Some(inline) = inline else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let inline = inline.trim_start_matches(['-', '*', ' ']).trim();
    if !is_nothing(inline) {
        out.push(inline.to_owned());
    }
    for line in lines {
        let trimmed = line.trim();
        let Some(item) = trimmed
            .strip_prefix('-')
            .or_else(|| trimmed.strip_prefix('*'))
            .or_else(|| trimmed.strip_prefix('\u{2022}'))
        else {
            if trimmed.is_empty() {
                continue;
            }
            break;
        };
        let item = item.trim();
        if !is_nothing(item) {
            out.push(item.to_owned());
        }
    }
    out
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
        let mut learned: Vec<KnowledgeItem> = Vec::new();
        let mut steps = 0u32;
        let stopped_because = match tokio::time::timeout(
            budget,
            explore_steps(
                bus,
                models,
                store,
                settings,
                &request,
                &mut learned,
                &mut steps,
            ),
        )
        .await
        {
            Ok(Ok(reason)) => reason,
            Ok(Err(e)) if learned.is_empty() && steps == 0 => return Err(e),
            Ok(Err(e)) => format!("stopped by an error: {}", e.message),
            Err(_) => format!("the time budget of {} ms ran out", request.max_duration_ms),
        };
        info!(
            steps,
            learned = learned.len(),
            elapsed_ms = started.elapsed().as_millis() as u64,
            "exploration finished: {stopped_because}"
        );
        Ok(ExploreReport {
            run_id: request.run_id.clone(),
            steps,
            learned,
            stopped_because,
        })
    }
    .instrument(span)
    .await
}

async fn stored_knowledge(store: &Arc<Mutex<KnowledgeStore>>, app: &str) -> String {
    let store = store.clone();
    let app = app.to_owned();
    let items = tokio::task::spawn_blocking(move || {
        store
            .lock()
            .map_err(|_| "store lock poisoned".to_owned())
            .and_then(|s| s.list(Some(&app)).map_err(|e| e.to_string()))
    })
    .await
    .map_err(|e| e.to_string())
    .and_then(|r| r);
    match items {
        Ok(items) => items
            .iter()
            .rev()
            .take(30)
            .map(|i| format!("- {}", i.text))
            .collect::<Vec<_>>()
            .join("\n"),
        Err(e) => {
            warn!("cannot read the store: {e}");
            String::new()
        }
    }
}

#[allow(clippy::too_many_arguments)]
async fn explore_steps(
    bus: &Bus,
    models: &Models,
    store: &Arc<Mutex<KnowledgeStore>>,
    settings: &ExploreSettings,
    request: &ExploreRequest,
    learned: &mut Vec<KnowledgeItem>,
    steps: &mut u32,
) -> Result<String, ServiceError> {
    let device = &request.device;
    let info: DeviceInfo = bus
        .query::<Heartbeat, DeviceInfo>(
            &bus.keys().device_info(device),
            Heartbeat {
                seq: 0,
                note: "explorer".into(),
            },
            DEVICE_QUERY_TIMEOUT,
        )
        .await
        .map_err(|e| {
            unavailable(format!(
                "device {device} is not available ({e}); is a device bridge running? \
                 `mobileuse devices` shows what the bridges serve"
            ))
        })?
        .body;
    let contract = CoordinateContract::new(models.explorer.config().family, info.screen)
        .map_err(|e| unavailable(e.to_string()))?;

    // Start in the app.
    let open = Action::Open {
        text: request.app.clone(),
    };
    let mut frame = match act(bus, request, action_id(request, "open"), open).await {
        Ok(ActionOutcome {
            status: ActionStatus::Executed,
            frame_after: Some(after),
            ..
        }) => after,
        Ok(ActionOutcome { status, .. }) => {
            return Err(unavailable(format!(
                "cannot open {} on {device}: {status:?}",
                request.app
            )))
        }
        Err(e) => return Err(unavailable(format!("cannot open {}: {e}", request.app))),
    };

    let mut history: Vec<Step> = Vec::new();
    let mut feedback = String::new();
    let mut unparseable = 0u32;
    loop {
        if *steps >= request.max_steps {
            return Ok(format!("the step budget of {} ran out", request.max_steps));
        }
        let step = *steps;
        let knowledge = stored_knowledge(store, &request.app).await;
        let before = fetch(bus, &frame).await?;
        let text = PromptRole::Explorer
            .render(&[
                ("app", request.app.as_str()),
                ("knowledge", or_none(&knowledge)),
                ("feedback", or_none(&feedback)),
                ("coordinate_rule", contract.coordinate_rule().as_str()),
                ("resolution", contract.resolution().as_str()),
                (
                    "history",
                    or_none(
                        &history
                            .iter()
                            .map(|s| s.line.as_str())
                            .collect::<Vec<_>>()
                            .join("\n"),
                    ),
                ),
            ])
            .map_err(|e| ServiceError::new(ErrorCode::Internal, e.to_string()))?;
        let messages = vec![ChatMessage::user_with_images(text, [before.clone()])];
        let reply =
            match ask_action(&models.explorer, messages, &contract, settings.max_reasks).await {
                Ok(reply) => {
                    unparseable = 0;
                    reply
                }
                Err(ModelError::Unparseable { last_error, .. }) => {
                    unparseable += 1;
                    *steps += 1;
                    if unparseable >= 3 {
                        return Ok(format!(
                            "the explorer model gave no usable action in 3 rounds ({last_error})"
                        ));
                    }
                    feedback = last_error.message_for_model();
                    continue;
                }
                Err(e) => {
                    return Err(ServiceError::new(
                        ErrorCode::Internal,
                        format!("explorer model call failed: {e}"),
                    ))
                }
            };
        *steps += 1;
        let description = reply.parsed.description.clone();
        let action = reply.action.clone();
        feedback.clear();
        debug!(step, action = action.name(), %description, "explorer proposes");

        if let Action::Terminate { .. } = action {
            return Ok("the explorer had seen enough".to_owned());
        }
        if let Err(refusal) =
            safety::check(&action, &description, &reply.parsed.thought, &request.app)
        {
            warn!(step, action = action.name(), "refused: {refusal}");
            history.push(Step {
                line: format!(
                    "{} (REFUSED, not executed: {refusal})",
                    history_line(step, &description, &action, &contract)
                ),
                frame_after: None,
            });
            feedback = format!(
                "Your last proposed action was refused and not executed: {refusal}. Explore \
                 something else inside {}.",
                request.app
            );
            continue;
        }
        let line = history_line(step, &description, &action, &contract);
        if !action.runs_on_device() {
            history.push(Step {
                line,
                frame_after: None,
            });
            continue;
        }
        let after = match act(
            bus,
            request,
            action_id(request, &format!("s{step}")),
            action.clone(),
        )
        .await
        {
            Ok(ActionOutcome {
                status: ActionStatus::Executed,
                frame_after: Some(after),
                ..
            }) => after,
            Ok(ActionOutcome { status, .. }) => {
                feedback = format!("Your last action ({}) failed: {status:?}", action.name());
                history.push(Step {
                    line: format!("{line} (failed)"),
                    frame_after: None,
                });
                frame = capture(bus, request).await?;
                continue;
            }
            Err(e) => {
                feedback = format!(
                    "Your last action ({}) could not be executed: {e}",
                    action.name()
                );
                history.push(Step {
                    line: format!("{line} (not executed)"),
                    frame_after: None,
                });
                frame = capture(bus, request).await?;
                continue;
            }
        };
        history.push(Step {
            line: line.clone(),
            frame_after: Some(after.clone()),
        });

        // Summarize this step into knowledge.
        let after_image = fetch(bus, &after).await?;
        let trajectory = format!(
            "{line}\nThought: {}\nThe first screenshot is before the action, the second after it.",
            reply.parsed.thought.trim()
        );
        match summarize(
            models,
            request,
            &knowledge,
            &trajectory,
            before,
            after_image,
        )
        .await
        {
            Ok(lines) => {
                for text in lines {
                    let stored =
                        add_item(store, &request.app, &text, request.run_id.as_str()).await;
                    match stored {
                        Ok(added) => {
                            let item = added.item().clone();
                            if !learned.iter().any(|l| l.knowledge_id == item.knowledge_id) {
                                learned.push(item);
                            }
                        }
                        Err(e) => warn!("cannot store knowledge: {e}"),
                    }
                }
            }
            Err(e) => warn!(step, "summarizer failed; the step teaches nothing: {e}"),
        }
        frame = after;

        // The critic, every few steps.
        if settings.critic_every > 0 && steps.is_multiple_of(settings.critic_every) {
            match critic(bus, models, request, &knowledge, &history, settings).await {
                Ok(Some(advice)) => feedback = format!("Reviewer's advice: {advice}"),
                Ok(None) => {}
                Err(e) => warn!(step, "critic failed: {e}"),
            }
        }
    }
}

/// A fresh, unguessable id for one exploration action (`{run}.{label}.{nonce}`), so no other
/// client can use it first. Exploration is not resumed, so nothing needs it again.
fn action_id(request: &ExploreRequest, label: &str) -> ActionId {
    ActionId::fresh(&request.run_id, label)
}

async fn add_item(
    store: &Arc<Mutex<KnowledgeStore>>,
    app: &str,
    text: &str,
    run: &str,
) -> Result<Added, String> {
    let store = store.clone();
    let (app, text, run) = (app.to_owned(), text.to_owned(), run.to_owned());
    tokio::task::spawn_blocking(move || {
        store
            .lock()
            .map_err(|_| "store lock poisoned".to_owned())?
            .add(&app, &text, Some(&run))
            .map_err(|e| e.to_string())
    })
    .await
    .map_err(|e| e.to_string())?
}

async fn summarize(
    models: &Models,
    request: &ExploreRequest,
    knowledge: &str,
    trajectory: &str,
    before: ImageData,
    after: ImageData,
) -> Result<Vec<String>, String> {
    let text = PromptRole::ExplorerSummarizer
        .render(&[
            ("app", request.app.as_str()),
            ("knowledge", or_none(knowledge)),
            ("trajectory", trajectory),
        ])
        .map_err(|e| e.to_string())?;
    let reply = models
        .reviewer
        .chat(&[ChatMessage::user_with_images(text, [before, after])])
        .await
        .map_err(|e| e.to_string())?;
    Ok(knowledge_lines(&reply.text))
}

async fn critic(
    bus: &Bus,
    models: &Models,
    request: &ExploreRequest,
    knowledge: &str,
    history: &[Step],
    settings: &ExploreSettings,
) -> Result<Option<String>, String> {
    let recent: Vec<&Step> = history
        .iter()
        .rev()
        .take(settings.critic_frames.max(1))
        .collect();
    let mut images = Vec::new();
    for step in recent.iter().rev() {
        if let Some(frame) = &step.frame_after {
            images.push(fetch(bus, frame).await.map_err(|e| e.message)?);
        }
    }
    let lines = history
        .iter()
        .rev()
        .take(6)
        .rev()
        .map(|s| s.line.as_str())
        .collect::<Vec<_>>()
        .join("\n");
    let text = PromptRole::ExplorerCritic
        .render(&[
            ("app", request.app.as_str()),
            ("knowledge", or_none(knowledge)),
            ("history", or_none(&lines)),
        ])
        .map_err(|e| e.to_string())?;
    let reply = models
        .reviewer
        .chat(&[ChatMessage::user_with_images(text, images)])
        .await
        .map_err(|e| e.to_string())?;
    Ok(labelled_field(&reply.text, "advice").filter(|a| !a.trim().is_empty()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summarizer_replies_become_lines() {
        let reply = "Knowledge:\n- New notes start with the + button.\n- Save is top right.\n";
        assert_eq!(
            knowledge_lines(reply),
            vec!["New notes start with the + button.", "Save is top right."]
        );
        assert!(knowledge_lines("Knowledge: none").is_empty());
        assert!(knowledge_lines("Knowledge:\n- nothing new").is_empty());
        assert!(knowledge_lines("I see nothing").is_empty());
        assert_eq!(
            knowledge_lines("**Knowledge:**\n- Title field: tap it first.\n- Two\nDone."),
            vec!["Title field: tap it first.", "Two"]
        );
    }
}
