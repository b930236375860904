//! The typed device client: what any process asks of a phone through its device bridge.
//!
//! [`Device`] names one phone on one bus and wraps the bridge's queryables
//! (`device/{serial}/info`, `capture`, `frame/{id}` and `act`) with deadlines and one error
//! type, so the operator, the explorer, the reflectors and the CLI ask the same way.

use std::time::Duration;

use crate::bus::{Bus, QueryError};
use crate::ids::{ActionId, DeviceSerial, FrameId};
use crate::messages::{
    Action, ActionOutcome, ActionRequest, CaptureRequest, DeviceInfo, Frame, FrameMeta,
    FrameRequest, Heartbeat, LeaseReply, LeaseRequest, SettleOptions,
};

/// How long `info`, `capture` and `frame` wait for the bridge unless told otherwise.
pub const DEVICE_QUERY_TIMEOUT: Duration = Duration::from_secs(10);

/// How long an action may take on top of its settle budget (adb round trips, a slow app).
const ACT_SLACK: Duration = Duration::from_secs(30);

/// Every phone every bridge serves, one entry per serial, sorted; answers are collected for
/// `timeout`.
pub async fn list_devices(
    bus: &Bus,
    note: &str,
    timeout: Duration,
) -> Result<Vec<DeviceInfo>, QueryError> {
    let request = Heartbeat {
        seq: 0,
        note: note.to_owned(),
    };
    let key = bus.keys().all_device_info();
    let replies = bus
        .query_all::<Heartbeat, DeviceInfo>(&key, request, timeout)
        .await?;
    let mut devices: Vec<DeviceInfo> = replies.into_iter().map(|env| env.body).collect();
    devices.sort_by(|a, b| a.serial.cmp(&b.serial));
    devices.dedup_by(|a, b| a.serial == b.serial);
    Ok(devices)
}

/// One phone, reached through whichever bridge serves it.
#[derive(Debug, Clone)]
pub struct Device {
    bus: Bus,
    serial: DeviceSerial,
    timeout: Option<Duration>,
}

/// What was asked of the device when it failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceOp {
    Lease,
    Info,
    Capture,
    Frame,
    Act,
}

impl DeviceOp {
    fn describe(self) -> &'static str {
        match self {
            DeviceOp::Lease => "take",
            DeviceOp::Info => "reach",
            DeviceOp::Capture => "capture the screen of",
            DeviceOp::Frame => "fetch a frame of",
            DeviceOp::Act => "act on",
        }
    }
}

/// A request to a device that got no usable answer.
#[derive(Debug, thiserror::Error)]
#[error("cannot {} {device}: {source}", op.describe())]
pub struct DeviceError {
    pub device: DeviceSerial,
    pub op: DeviceOp,
    #[source]
    pub source: QueryError,
}

impl DeviceError {
    /// Whether the bridge may be absent or busy (another try, or another bridge, may work),
    /// as opposed to a refusal or a reply that does not decode.
    pub fn is_transport(&self) -> bool {
        self.source.is_transport()
    }
}

impl Device {
    /// The phone `serial` on `bus`.
    pub fn new(bus: &Bus, serial: DeviceSerial) -> Device {
        Device {
            bus: bus.clone(),
            serial,
            timeout: None,
        }
    }

    /// Waits at most `timeout` for every answer (actions included) instead of the defaults.
    pub fn with_timeout(mut self, timeout: Duration) -> Device {
        self.timeout = Some(timeout);
        self
    }

    pub fn serial(&self) -> &DeviceSerial {
        &self.serial
    }

    fn error(&self, op: DeviceOp) -> impl FnOnce(QueryError) -> DeviceError + '_ {
        move |source| DeviceError {
            device: self.serial.clone(),
            op,
            source,
        }
    }

    fn deadline(&self) -> Duration {
        self.timeout.unwrap_or(DEVICE_QUERY_TIMEOUT)
    }

    /// Takes the phone for `holder` (a task or exploration run id): while it holds it, the
    /// bridge refuses every other holder's lease and actions. A phone another holder has is
    /// a `Service` error whose message says who ("busy: ...").
    pub async fn lease(&self, holder: &str) -> Result<LeaseReply, DeviceError> {
        self.lease_request(holder, false).await
    }

    /// Gives the phone back (what a finished task or exploration does).
    pub async fn release(&self, holder: &str) -> Result<LeaseReply, DeviceError> {
        self.lease_request(holder, true).await
    }

    async fn lease_request(&self, holder: &str, release: bool) -> Result<LeaseReply, DeviceError> {
        let request = LeaseRequest {
            holder: holder.to_owned(),
            release,
        };
        let key = self.bus.keys().lease(&self.serial);
        self.bus
            .query::<LeaseRequest, LeaseReply>(&key, request, self.deadline())
            .await
            .map(|env| env.body)
            .map_err(self.error(DeviceOp::Lease))
    }

    /// The phone's model, screen, apps and state; `note` says who asks (it shows in the
    /// bridge's log).
    pub async fn info(&self, note: &str) -> Result<DeviceInfo, DeviceError> {
        let request = Heartbeat {
            seq: 0,
            note: note.to_owned(),
        };
        let key = self.bus.keys().device_info(&self.serial);
        self.bus
            .query::<Heartbeat, DeviceInfo>(&key, request, self.deadline())
            .await
            .map(|env| env.body)
            .map_err(self.error(DeviceOp::Info))
    }

    /// A fresh screenshot, after waiting for the screen to settle when `settle` is given.
    pub async fn capture(&self, settle: Option<SettleOptions>) -> Result<FrameMeta, DeviceError> {
        let key = self.bus.keys().capture(&self.serial);
        self.bus
            .query::<CaptureRequest, FrameMeta>(&key, CaptureRequest { settle }, self.deadline())
            .await
            .map(|env| env.body)
            .map_err(self.error(DeviceOp::Capture))
    }

    /// A frame the bridge holds, in the form asked (see [`FrameRequest`]).
    pub async fn frame(
        &self,
        frame_id: &FrameId,
        request: FrameRequest,
    ) -> Result<Frame, DeviceError> {
        let key = self.bus.keys().frame(&self.serial, frame_id);
        self.bus
            .query::<FrameRequest, Frame>(&key, request, self.deadline())
            .await
            .map(|env| env.body)
            .map_err(self.error(DeviceOp::Frame))
    }

    /// A frame the bridge holds, as a full-size PNG.
    pub async fn png(&self, frame_id: &FrameId) -> Result<Vec<u8>, DeviceError> {
        self.frame(frame_id, FrameRequest::png())
            .await
            .map(|frame| frame.bytes)
    }

    /// Executes one action (at most once per `action_id`), then captures the settled screen.
    /// Waits the settle budget plus a margin unless a timeout was set.
    pub async fn act(
        &self,
        action_id: ActionId,
        action: Action,
        settle: SettleOptions,
    ) -> Result<ActionOutcome, DeviceError> {
        self.act_then_encode(action_id, action, settle, None).await
    }

    /// [`Device::act`], and the bridge starts encoding the after-frame in `then_encode`, the
    /// form the caller will ask it in next.
    pub async fn act_then_encode(
        &self,
        action_id: ActionId,
        action: Action,
        settle: SettleOptions,
        then_encode: Option<FrameRequest>,
    ) -> Result<ActionOutcome, DeviceError> {
        let deadline = self
            .timeout
            .unwrap_or_else(|| Duration::from_millis(u64::from(settle.max_ms)) + ACT_SLACK);
        let key = self.bus.keys().act(&self.serial);
        let request = ActionRequest {
            action_id,
            action,
            settle,
            then_encode,
        };
        self.bus
            .query::<ActionRequest, ActionOutcome>(&key, request, deadline)
            .await
            .map(|env| env.body)
            .map_err(self.error(DeviceOp::Act))
    }
}
