//! One reflection request to one [`ReflectionRecord`]: the frames fetched from the bridge by
//! id (raw pixels for the action reflector's Perception, on a blocking thread; the model's
//! encoding for the others), the role's prompt, one model call, the typed outcome with the
//! call's usage and the time before the call left.

use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_model::image::fetch_frame;
use mobileuse_model::{model_call, ChatMessage, ImageData, ImageEncoding, ModelClient, PromptRole};
use mobileuse_perception::encode::{self, Decoded};
use mobileuse_perception::{
    changed_regions, default_status_bar_px, draw_boxes, no_visible_change, DiffParams, FrameView,
    PixelLayout,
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
    /// Both frames with the boxes drawn, in the model's encoding; `None` when there are no
    /// boxes: the frames are then sent as they are, in the form the bridge already made.
    boxed: Option<(ImageData, ImageData)>,
    /// Perception and drawing, then encoding both frames (for the debug log).
    perceive_ms: u128,
    encode_ms: u128,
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

/// A frame's pixels: the bridge's raw RGBA as they came, a PNG or JPEG decoded.
fn pixels(frame: Frame) -> Result<Decoded, String> {
    let id = frame.meta.frame_id;
    match frame.meta.format {
        ImageFormat::Rgba8 => Ok(Decoded {
            width: frame.meta.width,
            height: frame.meta.height,
            rgba: frame.bytes,
        }),
        _ => encode::decode(&frame.bytes).map_err(|e| format!("frame {id}: {e}")),
    }
}

fn view(pixels: &Decoded) -> Result<FrameView<'_>, String> {
    FrameView::new(
        &pixels.rgba,
        pixels.width,
        pixels.height,
        PixelLayout::Rgba8,
    )
    .map_err(|e| e.to_string())
}

/// `a` and `b` side by side: `a` on a scoped thread of its own, `b` on this one.
fn both<A, B>(
    a: impl FnOnce() -> Result<A, String> + Send,
    b: impl FnOnce() -> Result<B, String>,
) -> Result<(A, B), String>
where
    A: Send,
{
    std::thread::scope(|scope| {
        let a = scope.spawn(a);
        let b = b();
        let a = a
            .join()
            .unwrap_or_else(|_| Err("a worker thread stopped".to_owned()));
        Ok((a?, b?))
    })
}

/// Perception on two frames (decoded side by side when they came encoded), then, when it
/// found boxes, the boxes drawn in place on both and both encoded in `encoding`, side by side
/// (CPU-bound: call on a blocking thread).
fn perceive(before: Frame, after: Frame, encoding: ImageEncoding) -> Result<Perceived, String> {
    let started = Instant::now();
    let (before, after) = both(|| pixels(before), || pixels(after))?;
    let (b, a) = (view(&before)?, view(&after)?);
    let changes = changed_regions(&b, &a, &DiffParams::default());
    let unchanged = no_visible_change(&b, &a, default_status_bar_px(b.height()));
    let perceive_ms = started.elapsed().as_millis();
    let boxed = |pixels: Decoded| {
        let mut image = image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba)
            .ok_or_else(|| "a frame's pixels do not fill its size".to_owned())?;
        draw_boxes(&mut image, &changes.boxes);
        encoding
            .encode_rgba(image.as_raw(), image.width(), image.height())
            .map_err(|e| e.to_string())
    };
    let boxed = if changes.boxes.is_empty() {
        None
    } else {
        Some(both(|| boxed(before), || boxed(after))?)
    };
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
        boxed,
        perceive_ms,
        encode_ms: started.elapsed().as_millis() - perceive_ms,
    })
}

impl Reflector {
    fn model(&self) -> Result<&ModelClient, ServiceError> {
        self.model
            .as_deref()
            .ok_or_else(|| unconfigured(self.table))
    }

    /// The bridge that holds `frame`, asked with this reflector's frame timeout.
    fn bridge(&self, frame: &FrameRef) -> Device {
        Device::new(&self.bus, frame.device.clone()).with_timeout(self.frame_timeout)
    }

    /// One frame from the bridge that holds it, in the form asked.
    async fn frame(&self, frame: &FrameRef, request: FrameRequest) -> Result<Frame, ServiceError> {
        fetch_frame(&self.bridge(frame), &frame.frame_id, request)
            .await
            .map_err(|e| ServiceError::new(ErrorCode::Unavailable, e))
    }

    /// The frames as the model is sent them (asked in its encoding: the bridge encodes each
    /// once, and has made the newest ones ahead for the operator's model).
    async fn images(&self, frames: &[FrameRef]) -> Result<Vec<ImageData>, ServiceError> {
        let encoding = self.model()?.config().image;
        futures::future::try_join_all(frames.iter().map(|f| async move {
            encoding
                .fetch(&self.bridge(f), &f.frame_id, None)
                .await
                .map_err(|e| ServiceError::new(ErrorCode::Unavailable, e))
        }))
        .await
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
            // PNG, decoded here on two threads: the bridge has made it anyway, it is a
            // fortieth of the raw pixels on the bus (which cost 60-70 ms for the pair on
            // loopback, and far more between hosts), and decoding costs less than moving them.
            let (before, after) = futures::future::try_join(
                self.frame(&request.before, FrameRequest::png()),
                self.frame(&request.after, FrameRequest::png()),
            )
            .await?;
            let fetch_ms = arrived.elapsed().as_millis();
            let mut perceived =
                tokio::task::spawn_blocking(move || perceive(before, after, encoding))
                    .await
                    .map_err(|e| internal(format!("perception stopped: {e}")))?
                    .map_err(internal)?;
            debug!(
                fetch_ms,
                perceive_ms = perceived.perceive_ms,
                encode_ms = perceived.encode_ms,
                "frames fetched, perceived and encoded"
            );
            let prompt = PromptRole::ActionReflector
                .render(&[
                    ("instruction", &request.instruction),
                    ("thought", request.thought.trim()),
                    ("description", request.description.trim()),
                    ("action", &text::action(&request.action)),
                    ("perception", &perceived.describe()),
                ])
                .map_err(|e| internal(e.to_string()))?;
            let images = match perceived.boxed.take() {
                Some((before, after)) => vec![before, after],
                None => {
                    self.images(&[request.before.clone(), request.after.clone()])
                        .await?
                }
            };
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

#[cfg(test)]
mod tests {
    use mobileuse_protocol::{DeviceSerial, FrameId, FrameMeta};

    use super::*;

    const W: u32 = 1080;
    const H: u32 = 2400;

    fn frame(id: &str, rgba: Vec<u8>) -> Frame {
        Frame {
            meta: FrameMeta {
                frame_id: FrameId::new(id).unwrap(),
                device: DeviceSerial::new("phone").unwrap(),
                format: ImageFormat::Rgba8,
                width: W,
                height: H,
                captured_at_ms: 0,
                capture_method: "screencap-raw".into(),
                content_hash: None,
            },
            bytes: rgba,
        }
    }

    fn white() -> Vec<u8> {
        vec![255; (W * H * 4) as usize]
    }

    /// `rgba` with a black rectangle at `x, y` (`w` x `h`).
    fn with_block(mut rgba: Vec<u8>, x: u32, y: u32, w: u32, h: u32) -> Vec<u8> {
        for row in y..y + h {
            let start = ((row * W + x) * 4) as usize;
            for px in rgba[start..start + (w * 4) as usize].chunks_exact_mut(4) {
                px[..3].copy_from_slice(&[0, 0, 0]);
            }
        }
        rgba
    }

    #[test]
    fn without_boxes_nothing_is_encoded_here() {
        let jpeg = ImageEncoding::Jpeg { quality: 80 };
        let same = perceive(frame("a", white()), frame("b", white()), jpeg).unwrap();
        assert!(same.unchanged && same.boxes.is_empty());
        assert!(
            same.boxed.is_none(),
            "identical frames are sent as the bridge made them"
        );
        let whole = perceive(
            frame("a", white()),
            frame("b", with_block(white(), 0, 0, W, H)),
            jpeg,
        )
        .unwrap();
        assert!(whole.whole_screen && whole.boxes.is_empty());
        assert!(whole.boxed.is_none());
    }

    #[test]
    fn boxes_are_drawn_on_both_frames_in_the_models_encoding() {
        let after = with_block(white(), 400, 1000, 300, 200);
        let seen = perceive(frame("a", white()), frame("b", after), ImageEncoding::Png).unwrap();
        assert!(!seen.boxes.is_empty() && !seen.whole_screen);
        let (before, after) = seen.boxed.expect("boxed frames");
        let b = seen.boxes[0];
        for image in [before, after] {
            let pixels = encode::decode(&image.bytes).unwrap();
            assert_eq!((pixels.width, pixels.height), (W, H));
            // The box's top edge, half way along it, is red in both frames.
            let at = (((b.y) * W + b.x + b.width / 2) * 4) as usize;
            assert_eq!(&pixels.rgba[at..at + 3], &[255, 0, 0], "box {b:?}");
        }
    }
}
