//! The device bridge's messages: actions and their outcomes, captures, frames, device info.

use serde::{Deserialize, Serialize};

use super::{Action, Size};
use crate::ids::{ActionId, DeviceSerial, FrameId, InstanceId};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    Png,
    Jpeg,
    Webp,
    /// RGBA, 8 bits a channel, row-major, no header.
    Rgba8,
}

/// How the bridge waits for the screen after an action.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SettleOptions {
    /// Give up waiting for two equal consecutive frames after this long (the cap).
    pub max_ms: u32,
    /// The longest pause between two compared captures: the bridge captures right after
    /// the action, then pauses 30 ms, growing the pause toward this while the screen keeps
    /// changing.
    pub interval_ms: u32,
}

impl Default for SettleOptions {
    fn default() -> Self {
        Self {
            max_ms: 3000,
            interval_ms: 150,
        }
    }
}

/// Sent to `device/{serial}/act`: execute one action, then capture the settled screen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRequest {
    pub action_id: ActionId,
    pub action: Action,
    pub settle: SettleOptions,
    /// The form the caller will ask the after-frame in (the operator: its model's image):
    /// the bridge starts encoding it the moment the frame is taken, so it is ready, or
    /// nearly, when asked. Absent from callers that predate it; ignored by older bridges.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub then_encode: Option<FrameRequest>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum ActionStatus {
    Executed,
    /// Refused before touching the device (e.g. a coordinate outside the screen).
    Rejected {
        error: String,
    },
    /// The device failed or dropped off while acting.
    Failed {
        error: String,
    },
}

/// The bridge's reply to an [`ActionRequest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionOutcome {
    pub action_id: ActionId,
    pub status: ActionStatus,
    /// The settled screen after the action.
    pub frame_after: Option<FrameMeta>,
    /// True when this action id had been executed before and this is the first outcome again.
    pub duplicate: bool,
    pub execute_ms: u32,
    /// From the action's return until the screen was stable (or the cap passed).
    pub settle_ms: u32,
    /// How the screen settled; `None` when no frame was taken, and from bridges that
    /// predate it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle: Option<SettleReport>,
}

/// How the bridge waited for the screen after an action (its time is
/// [`ActionOutcome::settle_ms`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SettleReport {
    /// Two consecutive captures agreed on the region that matters before the cap; `false`:
    /// the screen kept changing and the frame is the last capture at the cap.
    pub stable: bool,
    /// Of `settle_ms`, the bridge's own pauses between captures; the rest is capturing
    /// (the phone's screencap, the transfer, decoding and comparing).
    pub wait_ms: u32,
    /// Captures taken, the first right after the action returned.
    pub captures: u32,
}

/// Sent to `device/{serial}/capture`: take a fresh screenshot now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaptureRequest {
    pub settle: Option<SettleOptions>,
}

/// What a captured screenshot is, without its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameMeta {
    pub frame_id: FrameId,
    pub device: DeviceSerial,
    pub format: ImageFormat,
    pub width: u32,
    pub height: u32,
    pub captured_at_ms: u64,
    /// How it was captured, e.g. `screencap-raw` or `screencap-png`.
    pub capture_method: String,
    /// A hash of the pixels below the status bar (whose clock changes on its own), filled by
    /// the bridge: equal hashes mean the same screen, although frame ids differ per capture.
    /// `None` from bridges that predate it.
    #[serde(default)]
    pub content_hash: Option<u64>,
}

/// Sent to `device/{serial}/frame/{frame_id}`: the form the caller wants the frame in. The
/// bridge makes each form once per frame and keeps it, so readers that want the same form
/// (the operator and the recorder, two reflectors) share one encoding.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FrameRequest {
    pub format: ImageFormat,
    /// Downscale so that the longer side is at most this many pixels (never upscale).
    pub max_side: Option<u32>,
    /// JPEG quality, 1..=100 (`None`: [`FrameRequest::DEFAULT_JPEG_QUALITY`]); ignored by
    /// the other formats. Absent from bridges and callers that predate it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quality: Option<u8>,
    /// Exactly this size (e.g. the model family's own input size), before `max_side`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<Size>,
}

impl FrameRequest {
    /// The JPEG quality when a request names none: what a model is sent by default.
    pub const DEFAULT_JPEG_QUALITY: u8 = 80;

    /// The lossless PNG at the frame's own size.
    pub fn png() -> Self {
        Self::of(ImageFormat::Png)
    }

    /// The raw RGBA pixels at the frame's own size (for Perception: no decode, no loss).
    pub fn rgba() -> Self {
        Self::of(ImageFormat::Rgba8)
    }

    /// A JPEG at `quality` at the frame's own size.
    pub fn jpeg(quality: u8) -> Self {
        FrameRequest {
            quality: Some(quality),
            ..Self::of(ImageFormat::Jpeg)
        }
    }

    fn of(format: ImageFormat) -> Self {
        FrameRequest {
            format,
            max_side: None,
            quality: None,
            size: None,
        }
    }

    /// The same, downscaled so that its longer side is at most `max_side`.
    pub fn max_side(self, max_side: Option<u32>) -> Self {
        FrameRequest { max_side, ..self }
    }

    /// The same, resized to exactly `size`.
    pub fn sized(self, size: Option<Size>) -> Self {
        FrameRequest { size, ..self }
    }

    /// The JPEG quality this request means.
    pub fn jpeg_quality(&self) -> u8 {
        self.quality
            .unwrap_or(Self::DEFAULT_JPEG_QUALITY)
            .clamp(1, 100)
    }
}

/// A screenshot with its pixels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Frame {
    pub meta: FrameMeta,
    #[serde(with = "serde_bytes")]
    pub bytes: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct AppInfo {
    pub package: String,
    pub label: Option<String>,
    pub launch_activity: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceState {
    Online,
    Offline,
    Unauthorized,
}

/// Published (and queryable) on `device/{serial}/info`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DeviceInfo {
    pub serial: DeviceSerial,
    pub state: DeviceState,
    pub model: String,
    pub android_version: String,
    pub sdk: u32,
    pub screen: Size,
    pub density: u32,
    pub capture_method: String,
    pub apps: Vec<AppInfo>,
    /// The bridge instance serving this device.
    pub bridge: InstanceId,
    /// The phone's clock when the bridge answered a `device/{serial}/info` query (not in the
    /// published info); `None` when the phone did not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock: Option<DeviceClock>,
    /// The package of the focused window when the bridge answered an info query (not in the
    /// published info); `None` when the phone did not say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foreground: Option<String>,
}

/// The package of the focused window in `dumpsys window` output
/// (`mCurrentFocus=Window{1a2b u0 com.android.settings/com.android.settings.Settings}`);
/// `None` for `mCurrentFocus=null` or a window of no package.
pub fn focused_package(dumpsys: &str) -> Option<String> {
    let line = dumpsys.lines().find(|l| l.contains("mCurrentFocus="))?;
    let focus = line.split("mCurrentFocus=").nth(1)?;
    let component = focus.split_whitespace().find(|w| w.contains('/'))?;
    let package = component.split('/').next()?.trim_start_matches('{');
    (!package.is_empty()).then(|| package.to_owned())
}

/// A phone's clock: the time it thinks it is and its time zone's offset, so that "today" and
/// "tomorrow" in a task mean what they mean on the phone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DeviceClock {
    /// Seconds since the Unix epoch, by the phone's clock.
    pub unix_s: i64,
    /// The phone's offset from UTC, in seconds (east positive).
    pub utc_offset_s: i32,
}

impl DeviceClock {
    /// Reads `date +%s%z` output ("1797324300+0000", "1797324300-0530").
    pub fn parse(text: &str) -> Option<DeviceClock> {
        let text = text.trim();
        let split = text.rfind(['+', '-']).filter(|&i| i > 0)?;
        let (secs, zone) = text.split_at(split);
        let unix_s = secs.trim().parse().ok()?;
        let sign = if zone.starts_with('-') { -1 } else { 1 };
        let digits = zone.get(1..)?;
        if digits.len() != 4 || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let hours: i32 = digits.get(..2)?.parse().ok()?;
        let minutes: i32 = digits.get(2..)?.parse().ok()?;
        Some(DeviceClock {
            unix_s,
            utc_offset_s: sign * (hours * 3600 + minutes * 60),
        })
    }
}

/// Sent to `device/{serial}/lease`: take the phone for `holder` (a task or exploration run
/// id), or give it back. One holder drives a phone at a time; the bridge refuses the others'
/// actions until the holder releases it or its process is gone.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LeaseRequest {
    pub holder: String,
    /// `true` gives the phone back (a no-op when `holder` does not hold it).
    #[serde(default)]
    pub release: bool,
}

/// The bridge's answer to a [`LeaseRequest`]: who holds the phone now (`None` after a
/// release). A phone another holder has is refused with a `ServiceError` that names it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LeaseReply {
    pub holder: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_focused_package_is_read_from_dumpsys_window() {
        let line =
            "  mCurrentFocus=Window{1a2b3c u0 com.android.settings/com.android.settings.Settings}";
        assert_eq!(
            focused_package(line).as_deref(),
            Some("com.android.settings")
        );
        assert_eq!(focused_package("  mCurrentFocus=null"), None);
        assert_eq!(
            focused_package("mCurrentFocus=Window{9f u0 PopupWindow:5e1}"),
            None
        );
        assert_eq!(focused_package(""), None);
        let clock = DeviceClock::parse("1797324300+0100").unwrap();
        assert_eq!(clock.utc_offset_s, 3600);
    }
}
