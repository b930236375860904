//! One reflection request to one [`ReflectionRecord`]: the frames fetched from the bridge by
//! id (raw pixels for the action reflector's Perception, on a blocking thread; the model's
//! encoding for the others), the role's prompt, one model call, the typed outcome with the
//! call's usage and the time before the call left.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_model::{model_call, ChatMessage, ImageData, ImageEncoding, ModelClient, PromptRole};
use mobileuse_perception::{
    annotated_pair, changed_regions, default_status_bar_px, no_visible_change, DiffParams,
    FrameView, PixelLayout,
};
use mobileuse_protocol::{
    ActionReflection, ActionReflectionRequest, Bus, Device, ErrorCode, Frame, FrameRef,
    FrameRequest, GlobalReflection, GlobalReflectionRequest, ImageFormat, ModelCall, Rect,
    ReflectionLevel, ReflectionOutcome, ReflectionRecord, ServiceError, TaskId,
    TrajectoryReflection, TrajectoryReflectionRequest,
};
use tracing::{debug, info_span, Instrument};

use crate::{text, unconfigured, verdict};

/// What every request of one reflector process shares.
pub struct Reflector {
    pub bus: Bus,
    pub model: Option<Arc<ModelClient>>,
    pub frame_timeout: Duration,
    /// The config table name (`action-reflector`, ...), for advice.
    pub table: &'static str,
}

/// What Perception found between two frames, and both frames annotated, in the model's
/// encoding.
struct Perceived {
    boxes: Vec<Rect>,
    whole_screen: bool,
    /// More changed regions than Perception boxes: none drawn, nothing said.
    too_many: bool,
    unchanged: bool,
    before: ImageData,
    after: ImageData,
}

impl Perceived {
    fn describe(&self) -> String {
        if self.unchanged {
            return "No visible change: the two screenshots are identical below the status bar."
                .to_owned();
        }
        if self.whole_screen {
            return "The whole screen changed (a new page or app), so no regions are boxed."
                .to_owned();
        }
        if self.too_many {
            // The reference says nothing about the change then: too many places to point at.
            return "Not computed for this pair.".to_owned();
        }
        if self.boxes.is_empty() {
            return "Only small changes (below the size that gets a box).".to_owned();
        }
        let boxes: Vec<String> = self
            .boxes
            .iter()
            .map(|b| format!("[{},{}][{},{}]", b.x, b.y, b.x + b.width, b.y + b.height))
            .collect();
        format!(
            "Changed regions (device pixels, left-top to right-bottom, boxed in red): {}",
            boxes.join(", ")
        )
    }
}

fn internal(message: impl Into<String>) -> ServiceError {
    ServiceError::new(ErrorCode::Internal, message)
}

/// A frame's raw pixels as the bridge sent them ([`FrameRequest::rgba`]).
fn view(frame: &Frame) -> Result<FrameView<'_>, String> {
    if frame.meta.format != ImageFormat::Rgba8 {
        return Err(format!(
            "frame {} came as {:?}, not raw pixels; is the device bridge older than this reflector?",
            frame.meta.frame_id, frame.meta.format
        ));
    }
    FrameView::new(
        &frame.bytes,
        frame.meta.width,
        frame.meta.height,
        PixelLayout::Rgba8,
    )
    .map_err(|e| format!("frame {}: {e}", frame.meta.frame_id))
}

/// Perception on two raw frames, and both annotated in `encoding` (CPU-bound: call on a
/// blocking thread). The two encodings run side by side.
fn perceive(before: &Frame, after: &Frame, encoding: ImageEncoding) -> Result<Perceived, String> {
    let (b, a) = (view(before)?, view(after)?);
    let changes = changed_regions(&b, &a, &DiffParams::default());
    let unchanged = no_visible_change(&b, &a, default_status_bar_px(b.height()));
    let (before_boxed, after_boxed) = annotated_pair(&b, &a, &changes.boxes);
    let encode = |img: &image::RgbaImage| {
        encoding
            .encode_rgba(img.as_raw(), img.width(), img.height())
            .map_err(|e| e.to_string())
    };
    let (before, after) = std::thread::scope(|scope| {
        let before = scope.spawn(|| encode(&before_boxed));
        let after = encode(&after_boxed);
        let before = before
            .join()
            .unwrap_or_else(|_| Err("the encoder stopped".to_owned()));
        (before, after)
    });
    Ok(Perceived {
        boxes: changes
            .boxes
            .iter()
            .map(|r| Rect {
                x: r.x,
                y: r.y,
                width: r.width,
                height: r.height,
            })
            .collect(),
        whole_screen: changes.whole_screen,
        too_many: changes.too_many,
        unchanged,
        before: before?,
        after: after?,
    })
}

impl Reflector {
    fn model(&self) -> Result<&ModelClient, ServiceError> {
        self.model
            .as_deref()
            .ok_or_else(|| unconfigured(self.table))
    }

    /// One frame from the bridge that holds it, in the form asked.
    async fn frame(&self, frame: &FrameRef, request: FrameRequest) -> Result<Frame, ServiceError> {
        Device::new(&self.bus, frame.device.clone())
            .with_timeout(self.frame_timeout)
            .frame(&frame.frame_id, request)
            .await
            .map_err(|e| {
                ServiceError::new(
                    ErrorCode::Unavailable,
                    format!(
                        "cannot fetch frame {} from its device bridge: {e}",
                        frame.frame_id
                    ),
                )
            })
    }

    /// The frames as the model is sent them (asked in its encoding: the bridge encodes each
    /// once).
    async fn images(&self, frames: &[FrameRef]) -> Result<Vec<ImageData>, ServiceError> {
        let encoding = self.model()?.config().image;
        let fetched = futures::future::try_join_all(
            frames
                .iter()
                .map(|f| self.frame(f, encoding.frame_request())),
        )
        .await?;
        fetched
            .into_iter()
            .map(|frame| {
                encoding
                    .image_of(frame)
                    .map_err(|e| internal(e.to_string()))
            })
            .collect()
    }

    /// One model call with the prompt and the images; the reply text, the call as a run
    /// record keeps it, and the time from `arrived` until the call left.
    async fn ask(
        &self,
        prompt: String,
        images: Vec<ImageData>,
        arrived: Instant,
    ) -> Result<(String, ModelCall, u32), ServiceError> {
        let model = self.model()?;
        let message = ChatMessage::user_with_images(prompt, images);
        let prepare_ms = u32::try_from(arrived.elapsed().as_millis()).unwrap_or(u32::MAX);
        let started = Instant::now();
        let messages = std::slice::from_ref(&message);
        let reply = model
            .chat(messages)
            .await
            .map_err(|e| internal(format!("the {} model call failed: {e}", self.table)))?;
        let call = model_call(messages, &reply, started.elapsed());
        Ok((reply.text, call, prepare_ms))
    }

    fn record(
        &self,
        task_id: TaskId,
        step: u32,
        level: ReflectionLevel,
        outcome: ReflectionOutcome,
        (call, prepare_ms): (ModelCall, u32),
    ) -> ReflectionRecord {
        let usage = call.usage();
        debug!(
            instance = %self.bus.sender().instance,
            gen_ai.request.model = %usage.model,
            gen_ai.usage.input_tokens = usage.prompt_tokens,
            gen_ai.usage.output_tokens = usage.completion_tokens,
            outcome = ?outcome,
            "reflection made"
        );
        ReflectionRecord {
            task_id,
            step,
            level,
            outcome,
            usage: Some(usage),
            call: Some(call),
            prepare_ms,
        }
    }

    /// Before/after frames with the changed regions boxed, the action and what it meant.
    pub async fn action(
        &self,
        request: ActionReflectionRequest,
    ) -> Result<ReflectionRecord, ServiceError> {
        let span = info_span!("action_reflection", task_id = %request.task_id, step = request.step);
        let arrived = Instant::now();
        async move {
            let encoding = self.model()?.config().image;
            let (before, after) = futures::future::try_join(
                self.frame(&request.before, FrameRequest::rgba()),
                self.frame(&request.after, FrameRequest::rgba()),
            )
            .await?;
            let perceived =
                tokio::task::spawn_blocking(move || perceive(&before, &after, encoding))
                    .await
                    .map_err(|e| internal(format!("perception stopped: {e}")))?
                    .map_err(internal)?;
            let prompt = PromptRole::ActionReflector
                .render(&[
                    ("instruction", &request.instruction),
                    ("thought", request.thought.trim()),
                    ("description", request.description.trim()),
                    ("action", &text::action(&request.action)),
                    ("perception", &perceived.describe()),
                ])
                .map_err(|e| internal(e.to_string()))?;
            let images = vec![perceived.before.clone(), perceived.after.clone()];
            let (reply, call, prepare_ms) = self.ask(prompt, images, arrived).await?;
            let (verdict, error) = verdict::action(&reply);
            let error = error.or_else(|| match verdict {
                mobileuse_protocol::ActionVerdict::Success => None,
                other => Some(format!("the action check says {}", text::verdict(other))),
            });
            Ok(self.record(
                request.task_id,
                request.step,
                ReflectionLevel::Action,
                ReflectionOutcome::Action(ActionReflection {
                    verdict,
                    error,
                    changed: perceived.boxes,
                }),
                (call, prepare_ms),
            ))
        }
        .instrument(span)
        .await
    }

    /// The last steps with their checks, the last progress and the after-frames.
    pub async fn trajectory(
        &self,
        request: TrajectoryReflectionRequest,
    ) -> Result<ReflectionRecord, ServiceError> {
        let span =
            info_span!("trajectory_reflection", task_id = %request.task_id, step = request.step);
        let arrived = Instant::now();
        async move {
            let frames = self.images(&request.frames).await?;
            let prompt = PromptRole::TrajectoryReflector
                .render(&[
                    ("trigger", &text::trigger(&request.trigger)),
                    ("instruction", &request.instruction),
                    ("progress", &text::progress(&request.progress)),
                    ("recent_steps", &text::steps(&request.recent)),
                ])
                .map_err(|e| internal(e.to_string()))?;
            let (reply, call, prepare_ms) = self.ask(prompt, frames, arrived).await?;
            let (verdict, advice) = verdict::trajectory(&reply);
            Ok(self.record(
                request.task_id,
                request.step,
                ReflectionLevel::Trajectory,
                ReflectionOutcome::Trajectory(TrajectoryReflection {
                    verdict,
                    advice,
                    trigger: request.trigger,
                }),
                (call, prepare_ms),
            ))
        }
        .instrument(span)
        .await
    }

    /// The whole history, the progress and the last after-frames.
    pub async fn global(
        &self,
        request: GlobalReflectionRequest,
    ) -> Result<ReflectionRecord, ServiceError> {
        let span = info_span!("global_reflection", task_id = %request.task_id, step = request.step);
        let arrived = Instant::now();
        async move {
            let frames = self.images(&request.frames).await?;
            let claim = format!(
                "At step {} the agent sent `terminate` with status success: it says the task is done.",
                request.step
            );
            let prompt = PromptRole::GlobalReflector
                .render(&[
                    ("instruction", &request.instruction),
                    ("claim", &claim),
                    ("progress", &text::progress(&request.progress)),
                    ("history", &text::steps(&request.history)),
                ])
                .map_err(|e| internal(e.to_string()))?;
            let (reply, call, prepare_ms) = self.ask(prompt, frames, arrived).await?;
            let (verdict, reason) = verdict::global(&reply);
            Ok(self.record(
                request.task_id,
                request.step,
                ReflectionLevel::Global,
                ReflectionOutcome::Global(GlobalReflection { verdict, reason }),
                (call, prepare_ms),
            ))
        }
        .instrument(span)
        .await
    }
}
