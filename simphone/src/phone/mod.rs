//! The phone itself. [`state`] is the observable state (the JSON of `simctl state`) and
//! [`packages`] the installed apps; [`layout`] lays the screen out from the state, one file
//! per app in [`apps`] and per system window in [`system`], with the shared node builders
//! of [`widgets`]. [`Phone`] (this file) holds the state, the files and the frame cache;
//! [`input`] turns touches, keys and text into state changes, [`navigation`] the back
//! stack, launches and intents ([`intent`] resolves what `am start` names).

pub mod action;
pub mod animation;
pub mod apps;
pub mod distraction;
pub mod input;
pub mod intent;
pub mod keycode;
pub mod layout;
pub mod navigation;
pub mod packages;
pub mod state;
pub mod storage;
pub mod system;
pub mod ui_state;
pub mod widgets;

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use bytes::Bytes;
use thiserror::Error;

pub use action::{
    Action, CalendarAction, ClockAction, ContactsAction, DistractionAction, FilesAction, KeyCap,
    MessagesAction, NotesAction, RecipesAction, SettingsAction, TasksAction,
};
pub use apps::calculator::{calc_key, eval};
pub use layout::Layout;
pub use packages::{
    find_app, App, APPS, LAUNCHER_APP, LAUNCHER_PACKAGE, SYSTEM_PACKAGES, THIRD_PARTY_PACKAGES,
};
pub use state::{
    Alarm, Contact, Dialog, Field, Note, PhoneState, Screen, ScrollKey, Settings, ADB_IME,
    LATIN_IME,
};
pub use widgets::{Geo, Node};

use crate::fault::Faults;
use crate::render::{Frame, RenderError, Renderer};
use crate::ui::Color;
pub use animation::Animations;
pub use distraction::Distractions;

/// Fixed facts about the simulated device.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhoneConfig {
    /// Screen width in px.
    pub width: u32,
    /// Screen height in px.
    pub height: u32,
    /// Screen density (dpi).
    pub density: u32,
    /// `ro.product.model`.
    pub model: String,
    /// `ro.product.name`.
    pub product: String,
    /// `ro.product.device`.
    pub device: String,
    /// `ro.product.manufacturer`.
    pub manufacturer: String,
    /// `ro.build.version.sdk`.
    pub sdk: u32,
    /// `ro.build.version.release`.
    pub release: String,
    /// `ro.serialno`.
    pub serial_number: String,
    /// Whether the ADB keyboard (`com.android.adbkeyboard`) is installed, as on a phone set
    /// up for non-ASCII text; `false` is a phone where it is missing.
    pub adb_keyboard: bool,
    /// The animations at start (off by default; `simctl animations` switches them).
    pub animations: Animations,
}

impl Default for PhoneConfig {
    fn default() -> Self {
        Self {
            width: 1080,
            height: 2400,
            density: 420,
            model: "SimPhone 8".to_owned(),
            product: "simphone".to_owned(),
            device: "simphone".to_owned(),
            manufacturer: "MobileUse".to_owned(),
            sdk: 34,
            release: "14".to_owned(),
            serial_number: "SIMPHONE0001".to_owned(),
            adb_keyboard: true,
            animations: Animations::default(),
        }
    }
}

/// Why a phone operation failed.
#[derive(Debug, Error)]
pub enum PhoneError {
    /// No such package.
    #[error("package {0} is not installed")]
    UnknownPackage(String),
    /// No such activity in a known package.
    #[error("Activity class {{{0}}} does not exist.")]
    UnknownActivity(String),
    /// No app handles the intent.
    #[error("No Activity found to handle Intent {{ {0} }}")]
    NoHandler(String),
    /// A state document that does not parse.
    #[error("invalid state JSON: {0}")]
    BadState(String),
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] RenderError),
}

#[derive(Debug, Clone)]
struct FrameCache {
    frame: Arc<Frame>,
    /// Whether the focused field's caret is drawn in it.
    caret: bool,
    raw: Option<Bytes>,
    png: Option<Bytes>,
}

/// The simulated phone. Not thread-safe by itself; [`crate::SimPhone`] keeps it behind a mutex.
#[derive(Debug)]
pub struct Phone {
    config: PhoneConfig,
    state: PhoneState,
    files: BTreeMap<String, Vec<u8>>,
    renderer: Arc<Renderer>,
    faults: Arc<Faults>,
    cache: Option<FrameCache>,
    /// The frame last handed out, which a freeze keeps showing.
    last_served: Option<FrameCache>,
    frozen: Option<FrameCache>,
    /// Transitions, the spinner and the caret blink (see [`animation`]).
    motion: animation::Motion,
    /// The frame last served when it is an animated one.
    animated: Option<FrameCache>,
}

impl Phone {
    /// A phone in its default state.
    pub fn new(config: PhoneConfig, faults: Arc<Faults>) -> Result<Self, PhoneError> {
        Ok(Self {
            motion: animation::Motion::new(config.animations),
            animated: None,
            config,
            state: PhoneState::default(),
            files: BTreeMap::new(),
            renderer: Arc::new(Renderer::new()?),
            faults,
            cache: None,
            last_served: None,
            frozen: None,
        })
    }

    /// Device facts.
    pub fn config(&self) -> &PhoneConfig {
        &self.config
    }

    /// Screen geometry.
    pub fn geo(&self) -> Geo {
        Geo::new(self.config.width, self.config.height)
    }

    /// The observable state, with derived fields filled in.
    pub fn state(&self) -> PhoneState {
        let mut st = self.state.clone();
        let (package, component) = self.focus_component();
        st.foreground = package;
        st.activity = component;
        st.keyboard_visible = st.ui.focus.is_some();
        st.animations = self.motion.settings;
        st
    }

    /// The animation settings.
    pub fn animations(&self) -> Animations {
        self.motion.settings
    }

    /// Switches animations (they survive `reset`, like faults).
    pub fn set_animations(&mut self, animations: Animations) {
        self.invalidate();
        self.motion.settings = animations;
    }

    /// Back to the default state (files too); faults are left alone.
    pub fn reset(&mut self) {
        self.invalidate();
        self.state = PhoneState::default();
        self.files.clear();
    }

    /// Replaces the state from a JSON document (missing fields take defaults). When the
    /// document has `foreground` but no `ui`, that app is brought to the front.
    pub fn load_state_json(&mut self, json: &str) -> Result<(), PhoneError> {
        let value: serde_json::Value =
            serde_json::from_str(json).map_err(|e| PhoneError::BadState(e.to_string()))?;
        let has_ui = value.get("ui").is_some();
        let st: PhoneState =
            serde_json::from_value(value).map_err(|e| PhoneError::BadState(e.to_string()))?;
        self.replace_state(st, has_ui)
    }

    /// Replaces the state with `st` (as [`Phone::state`] returned it, changed); the derived
    /// fields are ignored.
    pub fn set_state(&mut self, st: PhoneState) {
        // With `ui` given, nothing is launched, so this cannot fail.
        let _ = self.replace_state(st, true);
    }

    fn replace_state(&mut self, mut st: PhoneState, has_ui: bool) -> Result<(), PhoneError> {
        if st.ui.stack.is_empty() {
            st.ui.stack.push(Screen::Launcher);
        }
        let foreground = std::mem::take(&mut st.foreground);
        self.invalidate();
        self.state = st;
        if !has_ui && !foreground.is_empty() && foreground != LAUNCHER_PACKAGE {
            self.launch(&foreground)?;
        }
        Ok(())
    }

    /// Sets the status-bar clock (`HH:MM`).
    pub fn set_clock(&mut self, hour: u8, minute: u8) {
        self.invalidate();
        self.state.clock = format!("{:02}:{:02}", hour.min(23), minute.min(59));
    }

    /// Sets the calendar day.
    pub fn set_date(&mut self, date: time::Date) {
        self.invalidate();
        self.state.date = format!(
            "{:04}-{:02}-{:02}",
            date.year(),
            u8::from(date.month()),
            date.day()
        );
    }

    fn invalidate(&mut self) {
        self.motion.state_changing();
        self.cache = None;
    }

    fn top(&self) -> Screen {
        self.state.ui.top()
    }

    /// Lays out the current screen.
    pub fn layout(&self) -> Layout {
        layout::layout(&self.state, &self.geo(), &self.config.model)
    }

    /// The current frame (cached; frozen while the freeze fault is on).
    pub fn frame(&mut self) -> Result<Arc<Frame>, PhoneError> {
        Ok(Arc::clone(&self.cached()?.frame))
    }

    /// Bytes of `screencap` (raw, with header).
    pub fn screencap_raw(&mut self) -> Result<Bytes, PhoneError> {
        let cache = self.cached()?;
        if cache.raw.is_none() {
            cache.raw = Some(cache.frame.to_raw_screencap().into());
        }
        cache
            .raw
            .clone()
            .ok_or(PhoneError::Render(RenderError::Size(0, 0)))
    }

    /// Bytes of `screencap -p` (PNG).
    pub fn screencap_png(&mut self) -> Result<Bytes, PhoneError> {
        let cache = self.cached()?;
        if cache.png.is_none() {
            cache.png = Some(cache.frame.to_png()?.into());
        }
        cache
            .png
            .clone()
            .ok_or(PhoneError::Render(RenderError::Size(0, 0)))
    }

    fn cached(&mut self) -> Result<&mut FrameCache, PhoneError> {
        if self.faults.frozen() {
            if self.frozen.is_none() {
                let shown = match self.last_served.take() {
                    Some(shown) => shown,
                    None => self.live_cache(Instant::now())?.clone(),
                };
                self.frozen = Some(shown);
            }
            return self
                .frozen
                .as_mut()
                .ok_or(PhoneError::Render(RenderError::Size(0, 0)));
        }
        self.frozen = None;
        if distraction::frame_served(&mut self.state) {
            self.invalidate();
        }
        let now = Instant::now();
        let base = Arc::clone(&self.live_cache(now)?.frame);
        let spinner = matches!(self.top(), Screen::Loading { .. })
            .then(|| distraction::spinner_rect(&self.geo()));
        let geo = self.geo();
        if let Some(frame) = self.motion.compose(&base, &geo, spinner, now) {
            let animated = FrameCache {
                frame: Arc::new(frame),
                caret: true,
                raw: None,
                png: None,
            };
            self.last_served = Some(animated.clone());
            return Ok(self.animated.insert(animated));
        }
        self.animated = None;
        let live = self.live_cache(now)?.clone();
        self.last_served = Some(live);
        self.live_cache(now)
    }

    /// The still frame of the current state (rendered when the state changed, or when the
    /// blinking caret turned on or off).
    fn live_cache(&mut self, now: Instant) -> Result<&mut FrameCache, PhoneError> {
        let caret = self.state.ui.focus.is_none() || self.motion.caret_visible(now);
        if self.cache.as_ref().is_some_and(|c| c.caret != caret) {
            self.cache = None;
        }
        if self.cache.is_none() {
            let layout = self.layout();
            let mut roots = vec![&layout.app];
            roots.extend(layout.system.iter());
            let frame = self.renderer.render_with_caret(
                &roots,
                self.config.width,
                self.config.height,
                Color::BACKGROUND,
                caret,
            )?;
            let shown = self.last_served.as_ref().map(|c| Arc::clone(&c.frame));
            self.motion
                .rendered(animation::screen_key(&self.state), shown, now);
            self.cache = Some(FrameCache {
                frame: Arc::new(frame),
                caret,
                raw: None,
                png: None,
            });
        }
        self.cache
            .as_mut()
            .ok_or(PhoneError::Render(RenderError::Size(0, 0)))
    }

    /// `uiautomator dump` of the focused app window.
    pub fn ui_dump(&self) -> String {
        let (package, _) = self.focus_component();
        self.layout().app.dump_xml(&package, 0)
    }

    /// A file on the simulated storage.
    pub fn read_file(&self, path: &str) -> Option<&[u8]> {
        self.files.get(path).map(Vec::as_slice)
    }

    /// Writes a file on the simulated storage.
    pub fn write_file(&mut self, path: &str, bytes: Vec<u8>) {
        self.files.insert(path.to_owned(), bytes);
    }

    /// Removes a file; whether it existed.
    pub fn remove_file(&mut self, path: &str) -> bool {
        self.files.remove(path).is_some()
    }

    /// Paths of stored files.
    pub fn file_names(&self) -> Vec<String> {
        self.files.keys().cloned().collect()
    }
}

#[cfg(test)]
pub(crate) mod tests;
