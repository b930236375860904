//! One phone: probing what it is, capturing and settling frames, executing actions.
//!
//! A [`Device`] lives while the adb server lists the phone online; [`crate::serve`] puts it
//! on the bus. Actions on one device run one at a time (a second waits for the first), and
//! each has a deadline, so a phone that drops off mid-action gives a `Failed` outcome.
//!
//! What lives where: `probe` (what the phone is: model, screen, density, launchable apps),
//! `frames` (screenshots, the settled frame, the content hash), `settle` (when two
//! consecutive captures agree: the pause schedule, the changed box, caret and spinner), `act` (checking an action,
//! its deadline and outcome, exactly once per action id), `perform` (each action as shell
//! commands, the ADB keyboard for non-ASCII text), `ui_dump` (reading `uiautomator dump`).

mod act;
mod frames;
mod perform;
mod probe;
pub mod settle;
mod ui_dump;

use std::sync::atomic::{AtomicU64, AtomicUsize};
use std::sync::{Arc, Mutex, PoisonError};

use mobileuse_protocol::{focused_package, DeviceClock, DeviceInfo, DeviceSerial, Size};
use tracing::debug;

use crate::adb::{AdbClient, AdbError, ShellOutput, ShellProtocol};
use crate::capture::{CaptureError, CaptureMethod, FrameCache};
use crate::config::BridgeConfig;
use crate::once::OnceTable;

pub use frames::content_hash;
pub use probe::{parse_components, parse_wm_density, parse_wm_size};
pub use ui_dump::focused_text_len;

/// What can go wrong on a device.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Adb(#[from] AdbError),
    #[error("`{command}` failed on the device (exit {exit_code:?}): {message}")]
    Command {
        command: String,
        exit_code: Option<u8>,
        message: String,
    },
    #[error(transparent)]
    Capture(#[from] CaptureError),
    #[error("cannot read {what} from the device: {detail}")]
    Probe { what: &'static str, detail: String },
    /// Refused before touching the device.
    #[error("{0}")]
    Rejected(String),
    #[error("the text has characters `input text` cannot type ({sample:?}) and the ADB keyboard is not installed; {help}")]
    MissingAdbKeyboard { sample: String, help: &'static str },
    #[error(transparent)]
    ActionIdTaken(#[from] crate::once::IdTaken),
}

/// One online phone.
#[derive(Debug)]
pub struct Device {
    pub serial: DeviceSerial,
    adb: AdbClient,
    shell_protocol: ShellProtocol,
    config: Arc<BridgeConfig>,
    capture_method: CaptureMethod,
    info: Mutex<DeviceInfo>,
    pub frames: FrameCache,
    once: Arc<OnceTable>,
    act_lock: tokio::sync::Mutex<()>,
    frame_seq: AtomicU64,
    frame_prefix: String,
    /// The last capture's size in bytes: the next one is read into a buffer that big.
    capture_len: AtomicUsize,
}

fn first_line(text: &str) -> String {
    text.lines().next().unwrap_or("").trim().to_owned()
}

impl Device {
    pub fn info(&self) -> DeviceInfo {
        self.info
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The info with the phone's clock and focused app read now, in one shell command, for
    /// an info query: the operator tells the model the phone's date and time, the explorer
    /// checks it is still in its app. A phone that does not answer in time gives the info
    /// without them.
    pub async fn info_now(&self) -> DeviceInfo {
        let mut info = self.info();
        match self
            .shell_ok("date +%s%z; dumpsys window | grep mCurrentFocus")
            .await
        {
            Ok(text) => {
                info.clock = text.lines().next().and_then(DeviceClock::parse);
                info.foreground = focused_package(&text);
            }
            Err(e) => debug!(device = %self.serial, "cannot read the phone's clock and focus: {e}"),
        }
        info
    }

    fn screen(&self) -> Size {
        self.info
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .screen
    }

    /// Runs a shell command with the command deadline.
    pub async fn shell(&self, command: &str) -> Result<ShellOutput, BridgeError> {
        debug!(device = %self.serial, command, "shell");
        Ok(self
            .adb
            .shell(
                self.serial.as_str(),
                self.shell_protocol,
                command,
                self.config.command_timeout(),
            )
            .await?)
    }

    /// Runs a shell command that must succeed; returns its stdout.
    pub async fn shell_ok(&self, command: &str) -> Result<String, BridgeError> {
        let output = self.shell(command).await?;
        let stdout = output.stdout_text();
        let stderr = output.stderr_text();
        // Android tools often exit 0 and print `Error: ...`.
        let error_line = stdout
            .lines()
            .chain(stderr.lines())
            .find(|l| l.starts_with("Error") || l.contains("Exception"));
        if !output.succeeded() || error_line.is_some() {
            let message = error_line
                .map(str::to_owned)
                .or_else(|| stderr.lines().next().map(str::to_owned))
                .unwrap_or_default();
            return Err(BridgeError::Command {
                command: command.to_owned(),
                exit_code: output.exit_code,
                message,
            });
        }
        Ok(stdout)
    }
}
