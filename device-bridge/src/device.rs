//! One phone: probing what it is, capturing and settling frames, executing actions.
//!
//! A [`Device`] lives while the adb server lists the phone online; [`crate::serve`] puts it
//! on the bus. Actions on one device run one at a time (a second waits for the first), and
//! each has a deadline, so a phone that drops off mid-action gives a `Failed` outcome.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use mobileuse_protocol::{
    Action, ActionOutcome, ActionRequest, ActionStatus, AppInfo, DeviceInfo, DeviceSerial,
    DeviceState, FrameId, FrameMeta, ImageFormat, InstanceId, Point, Sender, SettleOptions, Size,
};
use tracing::{debug, info, warn, Instrument};

use crate::adb::{AdbClient, AdbError, ShellOutput, ShellProtocol};
use crate::capture::{self, CachedFrame, CaptureError, CaptureMethod, FrameCache, Pixels};
use crate::config::BridgeConfig;
use crate::once::OnceTable;
use crate::{apps, keycodes, text};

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

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

/// Frame ids are `{prefix}-{n}`, with a prefix per bridge start so ids stay unique.
fn frame_prefix() -> String {
    let ms = now_ms();
    format!("f{ms:x}")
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
}

fn first_line(text: &str) -> String {
    text.lines().next().unwrap_or("").trim().to_owned()
}

/// `Physical size: 1080x2400` (and an `Override size:` line that wins when present).
pub fn parse_wm_size(text: &str) -> Option<Size> {
    let pick = text
        .lines()
        .find(|l| l.starts_with("Override size:"))
        .or_else(|| text.lines().find(|l| l.starts_with("Physical size:")))?;
    let (w, h) = pick.split(':').nth(1)?.trim().split_once('x')?;
    Some(Size {
        width: w.trim().parse().ok()?,
        height: h.trim().parse().ok()?,
    })
}

/// `Physical density: 420` (and `Override density:`).
pub fn parse_wm_density(text: &str) -> Option<u32> {
    let pick = text
        .lines()
        .find(|l| l.starts_with("Override density:"))
        .or_else(|| text.lines().find(|l| l.starts_with("Physical density:")))?;
    pick.split(':').nth(1)?.trim().parse().ok()
}

/// The last `pkg/activity` token of `cmd package resolve-activity --brief` or each of
/// `query-activities --brief`.
pub fn parse_components(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.contains(' ') && !l.contains('='))
        .filter_map(|l| l.split_once('/'))
        .filter(|(p, a)| !p.is_empty() && !a.is_empty() && p.contains('.'))
        .map(|(p, a)| (p.to_owned(), a.to_owned()))
        .collect()
}

/// The number of characters in the focused field of a `uiautomator dump`.
pub fn focused_text_len(xml: &str) -> Option<usize> {
    let node = xml
        .split("<node ")
        .find(|n| n.contains("focused=\"true\""))?;
    let start = node
        .find(" text=\"")
        .map(|i| i + 7)
        .or_else(|| node.strip_prefix("text=\"").map(|_| 6))?;
    let end = node[start..].find('"')? + start;
    let raw = &node[start..end];
    let unescaped = raw
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&#10;", "\n")
        .replace("&amp;", "&");
    Some(unescaped.chars().count())
}

impl Device {
    /// Reads what the phone is (model, screen, packages, fastest capture method).
    pub async fn probe(
        adb: AdbClient,
        serial: DeviceSerial,
        config: Arc<BridgeConfig>,
        once: Arc<OnceTable>,
        bridge: InstanceId,
    ) -> Result<Device, BridgeError> {
        let timeout = config.command_timeout();
        let features = adb.features(serial.as_str(), timeout).await?;
        let shell_protocol = if features.iter().any(|f| f == "shell_v2") {
            ShellProtocol::V2
        } else {
            ShellProtocol::V1
        };
        let mut device = Device {
            serial: serial.clone(),
            adb,
            shell_protocol,
            frames: FrameCache::new(config.frame_cache_frames),
            config,
            capture_method: CaptureMethod::Raw,
            info: Mutex::new(DeviceInfo {
                serial: serial.clone(),
                state: DeviceState::Online,
                model: String::new(),
                android_version: String::new(),
                sdk: 0,
                screen: Size {
                    width: 0,
                    height: 0,
                },
                density: 0,
                capture_method: String::new(),
                apps: Vec::new(),
                bridge,
            }),
            once,
            act_lock: tokio::sync::Mutex::new(()),
            frame_seq: AtomicU64::new(0),
            frame_prefix: frame_prefix(),
        };
        let (model, release, sdk, size, density) = tokio::join!(
            device.shell_ok("getprop ro.product.model"),
            device.shell_ok("getprop ro.build.version.release"),
            device.shell_ok("getprop ro.build.version.sdk"),
            device.shell_ok("wm size"),
            device.shell_ok("wm density"),
        );
        let screen = parse_wm_size(&size?).ok_or(BridgeError::Probe {
            what: "the screen size",
            detail: "`wm size` printed no `Physical size: WxH`".into(),
        })?;
        let density = parse_wm_density(&density?).unwrap_or(0);
        let apps = device.installed_apps().await?;
        device.capture_method = match device.capture_raw().await {
            Ok(_) => CaptureMethod::Raw,
            Err(e) => {
                warn!(device = %serial, "raw screencap does not work ({e}); falling back to the slower `screencap -p`");
                CaptureMethod::Png
            }
        };
        {
            let mut info = device.info.lock().unwrap_or_else(PoisonError::into_inner);
            info.model = first_line(&model?);
            info.android_version = first_line(&release?);
            info.sdk = first_line(&sdk?).parse().unwrap_or(0);
            info.screen = screen;
            info.density = density;
            info.capture_method = device.capture_method.as_str().to_owned();
            info.apps = apps;
        }
        Ok(device)
    }

    pub fn info(&self) -> DeviceInfo {
        self.info
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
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

    async fn installed_apps(&self) -> Result<Vec<AppInfo>, BridgeError> {
        let listing = self.shell_ok("pm list packages").await?;
        let mut packages: Vec<String> = listing
            .lines()
            .filter_map(|l| l.trim().strip_prefix("package:"))
            .map(str::to_owned)
            .collect();
        packages.sort();
        packages.dedup();
        // One call on phones that have it; else one resolve-activity per package.
        let mut launchers: Vec<(String, String)> = match self
            .shell_ok("cmd package query-activities --brief -a android.intent.action.MAIN -c android.intent.category.LAUNCHER")
            .await
        {
            Ok(text) => parse_components(&text),
            Err(_) => Vec::new(),
        };
        if launchers.is_empty() {
            let semaphore = Arc::new(tokio::sync::Semaphore::new(8));
            let lookups = packages.iter().map(|package| {
                let semaphore = semaphore.clone();
                async move {
                    let _permit = semaphore.acquire().await.ok()?;
                    let text = self
                        .shell_ok(&format!(
                            "cmd package resolve-activity --brief -c android.intent.category.LAUNCHER {package}"
                        ))
                        .await
                        .ok()?;
                    parse_components(&text).into_iter().find(|(p, _)| p == package)
                }
            });
            launchers = futures::future::join_all(lookups)
                .await
                .into_iter()
                .flatten()
                .collect();
        }
        Ok(packages
            .into_iter()
            .map(|package| {
                let launch_activity = launchers
                    .iter()
                    .find(|(p, _)| *p == package)
                    .map(|(_, a)| a.clone());
                let label = launch_activity.as_ref().map(|_| apps::label_for(&package));
                AppInfo {
                    package,
                    label,
                    launch_activity,
                }
            })
            .collect())
    }

    async fn capture_raw(&self) -> Result<Pixels, BridgeError> {
        let bytes = self
            .adb
            .exec(
                self.serial.as_str(),
                "screencap",
                self.config.command_timeout(),
            )
            .await?;
        Ok(
            tokio::task::spawn_blocking(move || capture::parse_raw(bytes))
                .await
                .map_err(|e| CaptureError::Encode(e.to_string()))??,
        )
    }

    async fn capture_png(&self) -> Result<Pixels, BridgeError> {
        let bytes = self
            .adb
            .exec(
                self.serial.as_str(),
                "screencap -p",
                self.config.command_timeout(),
            )
            .await?;
        Ok(
            tokio::task::spawn_blocking(move || capture::parse_png(&bytes))
                .await
                .map_err(|e| CaptureError::Encode(e.to_string()))??,
        )
    }

    /// One screenshot with the device's capture method.
    pub async fn capture_pixels(&self) -> Result<Pixels, BridgeError> {
        match self.capture_method {
            CaptureMethod::Raw => self.capture_raw().await,
            CaptureMethod::Png => self.capture_png().await,
        }
    }

    pub fn capture_method(&self) -> CaptureMethod {
        self.capture_method
    }

    /// Puts `pixels` in the cache as a new frame (its PNG is made in the background).
    fn new_frame(&self, pixels: Arc<Pixels>) -> Arc<CachedFrame> {
        let n = self.frame_seq.fetch_add(1, Ordering::Relaxed) + 1;
        let frame_id = FrameId::new(format!("{}-{n}", self.frame_prefix))
            .unwrap_or_else(|_| FrameId::random());
        let meta = FrameMeta {
            frame_id,
            device: self.serial.clone(),
            format: ImageFormat::Png,
            width: pixels.width,
            height: pixels.height,
            captured_at_ms: now_ms(),
            capture_method: self.capture_method.as_str().to_owned(),
            content_hash: Some(content_hash(&pixels)),
        };
        let frame = CachedFrame::new(meta, pixels);
        self.frames.insert(frame.clone());
        let background = frame.clone();
        tokio::spawn(async move {
            if let Err(e) = background.compact().await {
                warn!("cannot encode frame {}: {e}", background.meta.frame_id);
            }
        });
        frame
    }

    /// Captures until two consecutive frames are equal or `settle.max_ms` passes; the last
    /// capture becomes a frame. Returns it with the time spent.
    pub async fn settled_frame(
        &self,
        settle: &SettleOptions,
    ) -> Result<(Arc<CachedFrame>, u32), BridgeError> {
        let started = Instant::now();
        let max = Duration::from_millis(u64::from(settle.max_ms.min(self.config.settle_limit_ms)));
        let interval = Duration::from_millis(u64::from(settle.interval_ms));
        let mut last = self.capture_pixels().await?;
        let mut stable = max.is_zero();
        while !stable && started.elapsed() < max {
            tokio::time::sleep(interval.min(max.saturating_sub(started.elapsed()))).await;
            let next = self.capture_pixels().await?;
            stable = next == last;
            last = next;
        }
        if !stable {
            debug!(device = %self.serial, "screen still changing after {} ms; using the last frame", max.as_millis());
        }
        let frame = self.new_frame(Arc::new(last));
        Ok((frame, started.elapsed().as_millis() as u32))
    }

    /// A fresh frame, settled if asked.
    pub async fn capture(&self, settle: Option<&SettleOptions>) -> Result<FrameMeta, BridgeError> {
        let frame = match settle {
            Some(s) => self.settled_frame(s).await?.0,
            None => self.new_frame(Arc::new(self.capture_pixels().await?)),
        };
        Ok(frame.meta.clone())
    }

    /// Executes `request` at most once per action id, for the sender that used the id first
    /// (see [`OnceTable`]); the same id from another sender is refused.
    pub async fn act(
        &self,
        sender: &Sender,
        request: ActionRequest,
    ) -> Result<ActionOutcome, BridgeError> {
        let id = request.action_id.clone();
        let span = tracing::info_span!("act", action_id = %id, action = request.action.name());
        self.once
            .run(&id, sender, || self.execute(request).instrument(span))
            .await
            .map_err(BridgeError::ActionIdTaken)
    }

    fn check_point(&self, p: Point, what: &str) -> Result<(), BridgeError> {
        let screen = self.screen();
        let inside =
            p.x >= 0 && p.y >= 0 && (p.x as u32) < screen.width && (p.y as u32) < screen.height;
        if inside {
            Ok(())
        } else {
            Err(BridgeError::Rejected(format!(
                "{what} ({}, {}) is outside the {}x{} screen; coordinates are device pixels, 0 <= x < {} and 0 <= y < {}",
                p.x, p.y, screen.width, screen.height, screen.width, screen.height
            )))
        }
    }

    /// Checks an action before anything touches the device.
    fn validate(&self, action: &Action) -> Result<(), BridgeError> {
        const MAX_WAIT_MS: u32 = 60_000;
        match action {
            Action::Click { coordinate } => self.check_point(*coordinate, "click point"),
            Action::LongPress { coordinate, time_ms } => {
                self.check_point(*coordinate, "long-press point")?;
                if *time_ms == 0 || *time_ms > MAX_WAIT_MS {
                    return Err(BridgeError::Rejected(format!(
                        "long_press time_ms {time_ms} must be between 1 and {MAX_WAIT_MS}"
                    )));
                }
                Ok(())
            }
            Action::Swipe { coordinate, coordinate2 } => {
                self.check_point(*coordinate, "swipe start")?;
                self.check_point(*coordinate2, "swipe end")
            }
            Action::Type { text } if text.is_empty() => Err(BridgeError::Rejected("type needs a non-empty text".into())),
            Action::Type { text } if text.chars().any(|c| c.is_control() && c != '\n' && c != '\t') => Err(BridgeError::Rejected(
                "type text holds control characters other than newline and tab; remove them".into(),
            )),
            Action::Key { text } => keycodes::parse_key(text).map(|_| ()).map_err(|e| BridgeError::Rejected(e.to_string())),
            Action::Wait { time_ms } if *time_ms > MAX_WAIT_MS => Err(BridgeError::Rejected(format!(
                "wait time_ms {time_ms} is over the limit of {MAX_WAIT_MS}; wait in several steps"
            ))),
            Action::Open { text } => {
                let info = self.info();
                apps::resolve(&info.apps, text).map(|_| ()).map_err(|e| BridgeError::Rejected(e.to_string()))
            }
            Action::TakeNote { .. } | Action::Answer { .. } | Action::Terminate { .. } => Err(BridgeError::Rejected(format!(
                "`{}` is handled by the operator, not the device bridge; do not send it to device/*/act",
                action.name()
            ))),
            _ => Ok(()),
        }
    }

    async fn execute(&self, request: ActionRequest) -> ActionOutcome {
        let outcome = |status, frame_after, execute_ms, settle_ms| ActionOutcome {
            action_id: request.action_id.clone(),
            status,
            frame_after,
            duplicate: false,
            execute_ms,
            settle_ms,
        };
        if let Err(e) = self.validate(&request.action) {
            info!("rejected: {e}");
            return outcome(
                ActionStatus::Rejected {
                    error: e.to_string(),
                },
                None,
                0,
                0,
            );
        }
        let _one_at_a_time = self.act_lock.lock().await;
        let wait_ms = match request.action {
            Action::Wait { time_ms } => time_ms,
            Action::LongPress { time_ms, .. } => time_ms,
            _ => 0,
        };
        let settle_ms = request.settle.max_ms.min(self.config.settle_limit_ms);
        // Every further adb request of a long text gets a command timeout of its own.
        let extra_requests = match &request.action {
            Action::Type { text } => text::request_count(text).saturating_sub(1),
            _ => 0,
        };
        let extra_ms = u32::try_from(extra_requests)
            .unwrap_or(u32::MAX)
            .saturating_mul(self.config.adb_command_timeout_ms);
        let deadline_ms =
            (self.config.action_timeout_ms + settle_ms + wait_ms).saturating_add(extra_ms);
        let started = Instant::now();
        let work = async {
            self.perform(&request.action).await?;
            let execute_ms = started.elapsed().as_millis() as u32;
            let (frame, settle_ms) = self.settled_frame(&request.settle).await?;
            Ok::<_, BridgeError>((execute_ms, frame, settle_ms))
        };
        match tokio::time::timeout(Duration::from_millis(u64::from(deadline_ms)), work).await {
            Ok(Ok((execute_ms, frame, settle_ms))) => {
                info!(execute_ms, settle_ms, frame_id = %frame.meta.frame_id, "executed");
                outcome(
                    ActionStatus::Executed,
                    Some(frame.meta.clone()),
                    execute_ms,
                    settle_ms,
                )
            }
            Ok(Err(BridgeError::Rejected(error))) => {
                outcome(ActionStatus::Rejected { error }, None, 0, 0)
            }
            Ok(Err(e)) => {
                warn!("failed: {e}");
                outcome(
                    ActionStatus::Failed {
                        error: e.to_string(),
                    },
                    None,
                    started.elapsed().as_millis() as u32,
                    0,
                )
            }
            Err(_) => {
                warn!("no result within {deadline_ms} ms");
                outcome(
                    ActionStatus::Failed {
                        error: format!(
                            "the device did not finish the action within {deadline_ms} ms; it may have dropped off (check `adb devices`)"
                        ),
                    },
                    None,
                    started.elapsed().as_millis() as u32,
                    0,
                )
            }
        }
    }

    async fn keyevent(&self, codes: &[u32]) -> Result<(), BridgeError> {
        let list: Vec<String> = codes.iter().map(u32::to_string).collect();
        self.shell_ok(&format!("input keyevent {}", list.join(" ")))
            .await
            .map(|_| ())
    }

    async fn perform(&self, action: &Action) -> Result<(), BridgeError> {
        match action {
            Action::Click { coordinate: p } => {
                self.shell_ok(&format!("input tap {} {}", p.x, p.y)).await?;
            }
            Action::LongPress {
                coordinate: p,
                time_ms,
            } => {
                self.shell_ok(&format!(
                    "input swipe {} {} {} {} {time_ms}",
                    p.x, p.y, p.x, p.y
                ))
                .await?;
            }
            Action::Swipe {
                coordinate: a,
                coordinate2: b,
            } => {
                let ms = self.config.swipe_duration_ms;
                self.shell_ok(&format!("input swipe {} {} {} {} {ms}", a.x, a.y, b.x, b.y))
                    .await?;
            }
            Action::Type { text } => {
                // A long text takes several adb requests, one after the other.
                if text::is_plain_ascii(text) {
                    for line in text::input_text_lines(text) {
                        self.shell_ok(&line).await?;
                    }
                } else {
                    self.with_adb_keyboard(text, &text::adb_keyboard_broadcasts(text))
                        .await?;
                }
            }
            Action::ClearText => self.clear_text().await?,
            Action::Key { text } => {
                let code =
                    keycodes::parse_key(text).map_err(|e| BridgeError::Rejected(e.to_string()))?;
                self.keyevent(&[code]).await?;
            }
            Action::SystemButton { button } => {
                self.keyevent(&[keycodes::system_button_code(*button)])
                    .await?
            }
            Action::Open { text } => self.open(text).await?,
            Action::Wait { time_ms } => {
                tokio::time::sleep(Duration::from_millis(u64::from(*time_ms))).await
            }
            Action::TakeNote { .. } | Action::Answer { .. } | Action::Terminate { .. } => {
                return Err(BridgeError::Rejected(format!(
                    "`{}` is handled by the operator",
                    action.name()
                )));
            }
        }
        Ok(())
    }

    async fn open(&self, name: &str) -> Result<(), BridgeError> {
        let info = self.info();
        let app =
            apps::resolve(&info.apps, name).map_err(|e| BridgeError::Rejected(e.to_string()))?;
        debug!(package = %app.package, "opening {name:?}");
        match &app.launch_activity {
            Some(activity) => {
                self.shell_ok(&format!("am start -n {}/{}", app.package, activity))
                    .await?;
            }
            None => {
                self.shell_ok(&format!(
                    "monkey -p {} -c android.intent.category.LAUNCHER 1",
                    app.package
                ))
                .await?;
            }
        }
        Ok(())
    }

    /// Deletes the focused field's text: to its end, then as many DEL as it has characters
    /// (read from a UI dump; generously many when the dump fails).
    async fn clear_text(&self) -> Result<(), BridgeError> {
        const UNKNOWN_LENGTH_DELETES: usize = 200;
        let len = match self.shell_ok("uiautomator dump /dev/tty").await {
            Ok(xml) => focused_text_len(&xml),
            Err(e) => {
                debug!(
                    "uiautomator dump failed ({e}); deleting {UNKNOWN_LENGTH_DELETES} characters"
                );
                None
            }
        };
        let deletes = len.map_or(UNKNOWN_LENGTH_DELETES, |n| n + 4);
        let mut codes = vec![123u32]; // KEYCODE_MOVE_END
        codes.extend(std::iter::repeat_n(67u32, deletes)); // KEYCODE_DEL
        for chunk in codes.chunks(64) {
            self.keyevent(chunk).await?;
        }
        Ok(())
    }

    /// Runs `commands` (ADB keyboard broadcasts, in order) with the ADB keyboard as the
    /// input method, then gives the user's keyboard back.
    async fn with_adb_keyboard(&self, text: &str, commands: &[String]) -> Result<(), BridgeError> {
        let installed = self.shell_ok("ime list -a -s").await?;
        if !installed
            .lines()
            .any(|l| l.trim() == text::ADB_KEYBOARD_IME)
        {
            return Err(BridgeError::MissingAdbKeyboard {
                sample: text.chars().filter(|c| !c.is_ascii()).take(8).collect(),
                help: text::ADB_KEYBOARD_HELP,
            });
        }
        let previous = first_line(
            &self
                .shell_ok("settings get secure default_input_method")
                .await?,
        );
        let enabled = self.shell_ok("ime list -s").await?;
        let was_enabled = enabled.lines().any(|l| l.trim() == text::ADB_KEYBOARD_IME);
        if !was_enabled {
            self.shell_ok(&format!("ime enable {}", text::ADB_KEYBOARD_IME))
                .await?;
        }
        if previous != text::ADB_KEYBOARD_IME {
            self.shell_ok(&format!("ime set {}", text::ADB_KEYBOARD_IME))
                .await?;
            // The keyboard's receiver exists once it is bound; wait for the switch.
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(2) {
                let now = first_line(
                    &self
                        .shell_ok("settings get secure default_input_method")
                        .await?,
                );
                if now == text::ADB_KEYBOARD_IME {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
        let mut result = Ok(());
        for command in commands {
            result = self.shell_ok(command).await.map(|_| ());
            if result.is_err() {
                break;
            }
        }
        // Restore whatever happened above.
        if previous != text::ADB_KEYBOARD_IME && !previous.is_empty() && previous != "null" {
            if let Err(e) = self.shell_ok(&format!("ime set {previous}")).await {
                warn!("cannot restore the input method {previous}: {e}");
            }
        }
        if !was_enabled {
            if let Err(e) = self
                .shell_ok(&format!("ime disable {}", text::ADB_KEYBOARD_IME))
                .await
            {
                warn!("cannot disable the ADB keyboard again: {e}");
            }
        }
        result
    }
}

/// A hash of the pixels below the status bar (the top 3% of rows, rounded up, as in
/// `mobileuse-perception`'s no-visible-change test), so that two captures of the same screen
/// hash equal although the clock ticks. FNV-1a over 8-byte words: stable across runs and
/// builds, a few milliseconds for a 1080x2400 frame.
pub fn content_hash(pixels: &Pixels) -> u64 {
    let status_bar_rows = (u64::from(pixels.height) * 3).div_ceil(100) as usize;
    let start = (status_bar_rows * pixels.width as usize * 4).min(pixels.rgba.len());
    let body = &pixels.rgba[start..];
    let mut hash: u64 =
        0xcbf2_9ce4_8422_2325 ^ u64::from(pixels.width) ^ (u64::from(pixels.height) << 32);
    let mut words = body.chunks_exact(8);
    for word in &mut words {
        let mut w = [0u8; 8];
        w.copy_from_slice(word);
        hash = (hash ^ u64::from_le_bytes(w)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    for &b in words.remainder() {
        hash = (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wm_output_parses() {
        assert_eq!(
            parse_wm_size("Physical size: 1080x2400\n"),
            Some(Size {
                width: 1080,
                height: 2400
            })
        );
        assert_eq!(
            parse_wm_size("Physical size: 1080x2400\nOverride size: 720x1600\n"),
            Some(Size {
                width: 720,
                height: 1600
            })
        );
        assert_eq!(parse_wm_size("Error"), None);
        assert_eq!(parse_wm_density("Physical density: 420\n"), Some(420));
    }

    #[test]
    fn components_parse() {
        let text = "priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\ncom.android.settings/.Settings\n";
        assert_eq!(
            parse_components(text),
            vec![("com.android.settings".into(), ".Settings".into())]
        );
        assert!(parse_components("No activity found\n").is_empty());
    }

    #[test]
    fn focused_field_length() {
        let xml = r#"<hierarchy><node index="0" text="Notes" focused="false" /><node index="1" text="Untitled &amp; co" resource-id="x" focused="true" /></hierarchy>"#;
        assert_eq!(focused_text_len(xml), Some(13));
        assert_eq!(focused_text_len("<hierarchy/>"), None);
    }

    #[test]
    fn the_content_hash_ignores_the_status_bar_only() {
        let (width, height) = (10u32, 100u32);
        let blank = Pixels {
            width,
            height,
            rgba: vec![0; (width * height * 4) as usize],
        };
        let mut clock = blank.clone();
        clock.rgba[4] = 255; // row 0: the status bar
        let mut body = blank.clone();
        body.rgba[(50 * width * 4) as usize] = 255;
        assert_eq!(content_hash(&blank), content_hash(&clock));
        assert_ne!(content_hash(&blank), content_hash(&body));
    }
}
