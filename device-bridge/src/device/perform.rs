//! Each device action as shell commands: `input tap`/`swipe`/`keyevent`/`text`, `am start`
//! for `open`, a UI dump to clear a field, and the ADB keyboard (switched to and back) for
//! text `input text` cannot type.

use std::time::{Duration, Instant};

use mobileuse_protocol::Action;
use tracing::{debug, warn};

use super::ui_dump::focused_text_len;
use super::{first_line, BridgeError, Device};
use crate::{apps, keycodes, text};

impl Device {
    async fn keyevent(&self, codes: &[u32]) -> Result<(), BridgeError> {
        let list: Vec<String> = codes.iter().map(u32::to_string).collect();
        self.shell_ok(&format!("input keyevent {}", list.join(" ")))
            .await
            .map(|_| ())
    }

    pub(super) async fn perform(&self, action: &Action) -> Result<(), BridgeError> {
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
        let previous = self.input_method().await?;
        let enabled = self.shell_ok("ime list -s").await?;
        let was_enabled = enabled.lines().any(|l| l.trim() == text::ADB_KEYBOARD_IME);
        if !was_enabled {
            self.shell_ok(&format!("ime enable {}", text::ADB_KEYBOARD_IME))
                .await?;
        }
        if previous != text::ADB_KEYBOARD_IME {
            self.switch_to_adb_keyboard().await?;
        }
        let mut result = Ok(());
        for command in commands {
            result = self.shell_ok(command).await.map(|_| ());
            if result.is_err() {
                break;
            }
        }
        self.restore_input_method(&previous, was_enabled).await;
        result
    }

    /// The current input method.
    async fn input_method(&self) -> Result<String, BridgeError> {
        Ok(first_line(
            &self
                .shell_ok("settings get secure default_input_method")
                .await?,
        ))
    }

    /// Sets the ADB keyboard and waits (up to 2 s) until it is the input method: its
    /// receiver exists once it is bound.
    async fn switch_to_adb_keyboard(&self) -> Result<(), BridgeError> {
        self.shell_ok(&format!("ime set {}", text::ADB_KEYBOARD_IME))
            .await?;
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(2) {
            if self.input_method().await? == text::ADB_KEYBOARD_IME {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        Ok(())
    }

    /// Gives back the `previous` input method, and disables the ADB keyboard again unless it
    /// `was_enabled` before; a failure is logged, not returned.
    async fn restore_input_method(&self, previous: &str, was_enabled: bool) {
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
    }
}
