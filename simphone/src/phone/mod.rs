//! The phone itself: state ([`state`]), layouts ([`screens`]), and [`Phone`], which turns
//! touches, key events, text and intents into state changes and renders frames (cached until
//! the state changes).

pub mod screens;
pub mod state;

use std::collections::BTreeMap;
use std::sync::Arc;

use thiserror::Error;

pub use state::{
    Alarm, App, Contact, Dialog, Field, Note, PhoneState, Screen, ScrollKey, Settings, ADB_IME,
    APPS, LATIN_IME, LAUNCHER_PACKAGE, SYSTEM_PACKAGES, THIRD_PARTY_PACKAGES,
};

use crate::fault::Faults;
use crate::render::{Frame, RenderError, Renderer};
use crate::ui::{Color, Rect};
use screens::{Geo, Layout};

/// What a touch on a node does.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Action {
    /// Navigation bar: back.
    NavBack,
    /// Navigation bar: home.
    NavHome,
    /// Navigation bar: recent apps.
    NavRecents,
    /// Launcher icon.
    Launch(String),
    /// Launcher page dot.
    LauncherPage(usize),
    /// Settings: Wi-Fi switch.
    ToggleWifi,
    /// Settings: Bluetooth switch.
    ToggleBluetooth,
    /// Settings: airplane mode switch (asks first when turning on).
    ToggleAirplane,
    /// Settings: the airplane dialog's confirm button.
    AirplaneConfirm,
    /// Settings: brightness slider (value from the touch position).
    Brightness,
    /// Focus a text field.
    Focus(Field),
    /// On-screen keyboard key.
    Key(KeyCap),
    /// Contacts: open one.
    ContactOpen(usize),
    /// Contacts: new contact form.
    ContactNew,
    /// Contacts: save the form.
    ContactSave,
    /// Notes: open one in the editor.
    NoteOpen(usize),
    /// Notes: new note.
    NoteNew,
    /// Notes: save the editor.
    NoteSave,
    /// Notes: long-press menu.
    NoteMenu(usize),
    /// Notes menu: edit.
    NoteEdit(usize),
    /// Notes menu: delete.
    NoteDelete(usize),
    /// Discard-changes dialog: discard.
    DiscardNote,
    /// Any dialog: cancel.
    DismissDialog,
    /// Clock: add alarm.
    AlarmNew,
    /// Clock: alarm switch.
    AlarmToggle(usize),
    /// Clock: long-press on an alarm.
    AlarmMenu(usize),
    /// Clock: confirm deletion.
    AlarmDelete(usize),
    /// Time picker: hour step.
    AlarmHour(i8),
    /// Time picker: minute step.
    AlarmMinute(i8),
    /// Time picker: OK.
    AlarmSave,
    /// Calculator key.
    Calc(char),
    /// Recents: open an app.
    RecentsOpen(String),
    /// Recents: clear all.
    RecentsClear,
}

/// A key of the on-screen keyboard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyCap {
    /// Types a character.
    Char(char),
    /// One-shot upper case.
    Shift,
    /// Delete the last character.
    Backspace,
    /// Enter.
    Enter,
    /// Space.
    Space,
    /// Switch between letters and symbols.
    Symbols,
}

/// Android key codes the phone reacts to.
pub mod keycode {
    /// KEYCODE_HOME
    pub const HOME: u32 = 3;
    /// KEYCODE_BACK
    pub const BACK: u32 = 4;
    /// KEYCODE_TAB
    pub const TAB: u32 = 61;
    /// KEYCODE_SPACE
    pub const SPACE: u32 = 62;
    /// KEYCODE_ENTER
    pub const ENTER: u32 = 66;
    /// KEYCODE_DEL (backspace)
    pub const DEL: u32 = 67;
    /// KEYCODE_MENU
    pub const MENU: u32 = 82;
    /// KEYCODE_APP_SWITCH
    pub const APP_SWITCH: u32 = 187;

    /// Resolves `KEYCODE_BACK`, `BACK` or `4`; unknown names give 0 (KEYCODE_UNKNOWN).
    pub fn parse(name: &str) -> u32 {
        if let Ok(n) = name.parse::<u32>() {
            return n;
        }
        let upper = name.to_ascii_uppercase();
        let bare = upper.strip_prefix("KEYCODE_").unwrap_or(&upper);
        if bare.len() == 1 {
            let c = bare.as_bytes()[0];
            if c.is_ascii_uppercase() {
                return 29 + u32::from(c - b'A');
            }
            if c.is_ascii_digit() {
                return 7 + u32::from(c - b'0');
            }
        }
        match bare {
            "HOME" => HOME,
            "BACK" => BACK,
            "TAB" => TAB,
            "SPACE" => SPACE,
            "ENTER" => ENTER,
            "DEL" => DEL,
            "MENU" => MENU,
            "APP_SWITCH" => APP_SWITCH,
            "DPAD_UP" => 19,
            "DPAD_DOWN" => 20,
            "DPAD_LEFT" => 21,
            "DPAD_RIGHT" => 22,
            "DPAD_CENTER" => 23,
            "VOLUME_UP" => 24,
            "VOLUME_DOWN" => 25,
            "POWER" => 26,
            "CAMERA" => 27,
            "COMMA" => 55,
            "PERIOD" => 56,
            "ESCAPE" => 111,
            "FORWARD_DEL" => 112,
            "MOVE_HOME" => 122,
            "MOVE_END" => 123,
            "SEARCH" => 84,
            "WAKEUP" => 224,
            "SLEEP" => 223,
            _ => 0,
        }
    }
}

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
    raw: Option<Arc<Vec<u8>>>,
    png: Option<Arc<Vec<u8>>>,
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
}

impl Phone {
    /// A phone in its default state.
    pub fn new(config: PhoneConfig, faults: Arc<Faults>) -> Result<Self, PhoneError> {
        Ok(Self {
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
        st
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
        let mut st: PhoneState =
            serde_json::from_value(value).map_err(|e| PhoneError::BadState(e.to_string()))?;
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

    fn invalidate(&mut self) {
        self.cache = None;
    }

    fn top(&self) -> Screen {
        self.state
            .ui
            .stack
            .last()
            .cloned()
            .unwrap_or(Screen::Launcher)
    }

    /// `(package, PKG/ACTIVITY)` of the focused window.
    pub fn focus_component(&self) -> (String, String) {
        let (pkg, act): (&str, String) = match self.top() {
            Screen::Launcher => (
                LAUNCHER_PACKAGE,
                "com.android.launcher3.uioverrides.QuickstepLauncher".to_owned(),
            ),
            Screen::Recents => (
                LAUNCHER_PACKAGE,
                "com.android.quickstep.RecentsActivity".to_owned(),
            ),
            Screen::Settings => ("com.android.settings", ".Settings".to_owned()),
            Screen::Contacts => (
                "com.android.contacts",
                ".activities.PeopleActivity".to_owned(),
            ),
            Screen::ContactDetail { .. } => (
                "com.android.contacts",
                ".quickcontact.QuickContactActivity".to_owned(),
            ),
            Screen::ContactEditor => (
                "com.android.contacts",
                ".activities.ContactEditorActivity".to_owned(),
            ),
            Screen::Notes => ("com.simphone.notes", ".NotesActivity".to_owned()),
            Screen::NoteEditor { .. } => ("com.simphone.notes", ".EditorActivity".to_owned()),
            Screen::Alarms | Screen::AlarmPicker => {
                ("com.android.deskclock", ".DeskClock".to_owned())
            }
            Screen::Calculator => ("com.android.calculator2", ".Calculator".to_owned()),
            Screen::Browser => (
                "com.android.chrome",
                "com.google.android.apps.chrome.Main".to_owned(),
            ),
            Screen::Generic { package } => {
                let act = state::find_app(&package)
                    .map_or_else(|| ".MainActivity".to_owned(), |a| a.activity.to_owned());
                return (package.clone(), format!("{package}/{act}"));
            }
        };
        (pkg.to_owned(), format!("{pkg}/{act}"))
    }

    /// Lays out the current screen.
    pub fn layout(&self) -> Layout {
        screens::layout(&self.state, &self.geo(), &self.config.model)
    }

    /// The current frame (cached; frozen while the freeze fault is on).
    pub fn frame(&mut self) -> Result<Arc<Frame>, PhoneError> {
        Ok(Arc::clone(&self.cached()?.frame))
    }

    /// Bytes of `screencap` (raw, with header).
    pub fn screencap_raw(&mut self) -> Result<Arc<Vec<u8>>, PhoneError> {
        let cache = self.cached()?;
        if cache.raw.is_none() {
            cache.raw = Some(Arc::new(cache.frame.to_raw_screencap()));
        }
        cache
            .raw
            .clone()
            .ok_or(PhoneError::Render(RenderError::Size(0, 0)))
    }

    /// Bytes of `screencap -p` (PNG).
    pub fn screencap_png(&mut self) -> Result<Arc<Vec<u8>>, PhoneError> {
        let cache = self.cached()?;
        if cache.png.is_none() {
            cache.png = Some(Arc::new(cache.frame.to_png()?));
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
                    None => self.live_cache()?.clone(),
                };
                self.frozen = Some(shown);
            }
            return self
                .frozen
                .as_mut()
                .ok_or(PhoneError::Render(RenderError::Size(0, 0)));
        }
        self.frozen = None;
        let live = self.live_cache()?.clone();
        self.last_served = Some(live);
        self.live_cache()
    }

    fn live_cache(&mut self) -> Result<&mut FrameCache, PhoneError> {
        if self.cache.is_none() {
            let layout = self.layout();
            let mut roots = vec![&layout.app];
            roots.extend(layout.system.iter());
            let frame = self.renderer.render(
                &roots,
                self.config.width,
                self.config.height,
                Color::BACKGROUND,
            )?;
            self.cache = Some(FrameCache {
                frame: Arc::new(frame),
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

    // ---- input ----

    /// A tap at screen coordinates.
    pub fn tap(&mut self, x: i32, y: i32) {
        self.touch(x, y, false);
    }

    /// A long press at screen coordinates.
    pub fn long_press(&mut self, x: i32, y: i32) {
        self.touch(x, y, true);
    }

    fn touch(&mut self, x: i32, y: i32, long: bool) {
        self.invalidate();
        let layout = self.layout();
        let hit = layout
            .system
            .iter()
            .rev()
            .find_map(|n| n.hit(x, y, long))
            .or_else(|| layout.app.hit(x, y, long))
            .map(|(node, action)| (node.bounds, action));
        if let Some((bounds, Some(action))) = hit {
            self.apply(action, bounds, x);
        }
    }

    /// `input swipe`: a drag, or a tap / long press when it does not move.
    pub fn swipe(&mut self, x1: i32, y1: i32, x2: i32, y2: i32, duration_ms: u64) {
        let geo = self.geo();
        let (dx, dy) = (x2 - x1, y2 - y1);
        let moved = f64::from(dx).hypot(f64::from(dy));
        if moved < f64::from(geo.d(24.0)) {
            if duration_ms >= 500 {
                self.long_press(x1, y1);
            } else {
                self.tap(x1, y1);
            }
            return;
        }
        self.invalidate();
        let layout = self.layout();
        if layout.system.iter().any(|n| n.hit(x1, y1, false).is_some()) {
            return;
        }
        if self.top() == Screen::Launcher && dx.abs() > dy.abs() {
            let pages = APPS.len().div_ceil(screens::ICONS_PER_PAGE);
            let page = &mut self.state.ui.launcher_page;
            if dx < 0 && *page + 1 < pages {
                *page += 1;
            } else if dx > 0 && *page > 0 {
                *page -= 1;
            }
            return;
        }
        if let Some(node) = layout.app.node_at(x1, y1) {
            if node.on_tap == Some(Action::Brightness) {
                let b = node.bounds;
                self.set_brightness_at(b, x2);
                return;
            }
        }
        if dy.abs() >= dx.abs() {
            if let Some(key) = layout.app.scroll_at(x1, y1) {
                let limit = layout.scroll_limits.get(&key).copied().unwrap_or(0);
                let delta = ((y1 - y2) as f32 / geo.s) as i32;
                let offset = self.state.ui.scroll.entry(key).or_insert(0);
                *offset = (*offset + delta).clamp(0, limit);
            }
        }
    }

    fn set_brightness_at(&mut self, bounds: Rect, x: i32) {
        let w = bounds.width().max(1);
        let v = ((x - bounds.x1) * 100 / w).clamp(0, 100);
        self.state.settings.brightness = u8::try_from(v).unwrap_or(100);
    }

    /// `input keyevent CODE`.
    pub fn key(&mut self, code: u32) {
        self.invalidate();
        match code {
            keycode::BACK | 111 => self.back(),
            keycode::HOME => self.home(),
            keycode::APP_SWITCH => self.recents(),
            keycode::ENTER | 23 => self.enter(),
            keycode::DEL => self.delete_char(),
            keycode::SPACE => self.text(" "),
            keycode::TAB => self.next_field(),
            7..=16 => self.text(&char::from(b'0' + (code - 7) as u8).to_string()),
            29..=54 => self.text(&char::from(b'a' + (code - 29) as u8).to_string()),
            55 => self.text(","),
            56 => self.text("."),
            _ => {}
        }
    }

    /// `input text` (already un-escaped) or an ADB keyboard message: appended to the focused
    /// field; dropped when no field has focus, as on a real phone.
    pub fn text(&mut self, text: &str) {
        self.invalidate();
        let Some(field) = self.state.ui.focus else {
            return;
        };
        self.field_mut(field).push_str(text);
        if field == Field::ContactSearch {
            self.state.ui.scroll.remove(&ScrollKey::Contacts);
        }
    }

    /// Empties the focused field (`ADB_CLEAR_TEXT`).
    pub fn clear_text(&mut self) {
        self.invalidate();
        if let Some(field) = self.state.ui.focus {
            self.field_mut(field).clear();
        }
    }

    fn field_mut(&mut self, field: Field) -> &mut String {
        let ui = &mut self.state.ui;
        match field {
            Field::NoteTitle => &mut ui.note_title,
            Field::NoteBody => &mut ui.note_body,
            Field::ContactName => &mut ui.contact_name,
            Field::ContactPhone => &mut ui.contact_phone,
            Field::ContactSearch => &mut ui.contact_query,
            Field::BrowserUrl => &mut ui.browser_input,
        }
    }

    fn delete_char(&mut self) {
        if let Some(field) = self.state.ui.focus {
            self.field_mut(field).pop();
        }
    }

    fn next_field(&mut self) {
        self.state.ui.focus = match self.state.ui.focus {
            Some(Field::NoteTitle) => Some(Field::NoteBody),
            Some(Field::ContactName) => Some(Field::ContactPhone),
            other => other,
        };
    }

    fn enter(&mut self) {
        match self.state.ui.focus {
            Some(Field::NoteBody) => self.text("\n"),
            Some(Field::NoteTitle | Field::ContactName) => self.next_field(),
            Some(Field::BrowserUrl) => {
                self.state.browser.url = self.state.ui.browser_input.trim().to_owned();
                self.state.ui.focus = None;
            }
            Some(Field::ContactSearch | Field::ContactPhone) => self.state.ui.focus = None,
            None => {}
        }
    }

    // ---- navigation ----

    fn push(&mut self, screen: Screen) {
        self.state.ui.focus = None;
        self.state.ui.dialog = None;
        self.state.ui.stack.push(screen);
    }

    fn pop(&mut self) {
        self.state.ui.focus = None;
        self.state.ui.dialog = None;
        self.state.ui.stack.pop();
        if self.state.ui.stack.is_empty() {
            self.state.ui.stack.push(Screen::Launcher);
        }
    }

    fn note_dirty(&self) -> bool {
        let ui = &self.state.ui;
        match self.top() {
            Screen::NoteEditor { index: Some(i) } => self
                .state
                .notes
                .get(i)
                .is_some_and(|n| n.title != ui.note_title || n.body != ui.note_body),
            Screen::NoteEditor { index: None } => {
                ui.note_title != "Untitled" || !ui.note_body.is_empty()
            }
            _ => false,
        }
    }

    /// The back key.
    pub fn back(&mut self) {
        self.invalidate();
        if self.state.ui.focus.take().is_some() {
            return;
        }
        if self.state.ui.dialog.take().is_some() {
            return;
        }
        match self.top() {
            Screen::Launcher => {}
            Screen::NoteEditor { .. } if self.note_dirty() => {
                self.state.ui.dialog = Some(Dialog::DiscardNote)
            }
            _ => self.pop(),
        }
    }

    /// The home key.
    pub fn home(&mut self) {
        self.invalidate();
        self.state.ui.focus = None;
        self.state.ui.dialog = None;
        self.state.ui.stack = vec![Screen::Launcher];
    }

    fn recents(&mut self) {
        if self.top() == Screen::Recents {
            self.pop();
        } else {
            self.push(Screen::Recents);
        }
    }

    fn root_screen(package: &str) -> Screen {
        match package {
            "com.android.settings" => Screen::Settings,
            "com.android.contacts" => Screen::Contacts,
            "com.simphone.notes" => Screen::Notes,
            "com.android.deskclock" => Screen::Alarms,
            "com.android.calculator2" => Screen::Calculator,
            "com.android.chrome" => Screen::Browser,
            other => Screen::Generic {
                package: other.to_owned(),
            },
        }
    }

    /// Starts an app at its launcher activity.
    pub fn launch(&mut self, package: &str) -> Result<&'static App, PhoneError> {
        self.invalidate();
        if package == LAUNCHER_PACKAGE {
            self.home();
            return Ok(&state::LAUNCHER_APP);
        }
        let app = state::find_app(package)
            .ok_or_else(|| PhoneError::UnknownPackage(package.to_owned()))?;
        self.state.ui.focus = None;
        self.state.ui.dialog = None;
        self.state.ui.stack = vec![Screen::Launcher, Self::root_screen(package)];
        self.state.ui.recents.retain(|p| p != package);
        self.state.ui.recents.insert(0, package.to_owned());
        Ok(app)
    }

    /// `am start -n PKG/ACT`: the activity must be the app's launcher activity (short or
    /// fully qualified form) or one of its known inner activities.
    pub fn start_component(&mut self, package: &str, activity: &str) -> Result<(), PhoneError> {
        if package == LAUNCHER_PACKAGE {
            self.home();
            return Ok(());
        }
        let app = state::find_app(package)
            .ok_or_else(|| PhoneError::UnknownActivity(format!("{package}/{activity}")))?;
        let full = if activity.starts_with('.') {
            format!("{package}{activity}")
        } else {
            activity.to_owned()
        };
        if full != app.full_activity() {
            return Err(PhoneError::UnknownActivity(format!("{package}/{activity}")));
        }
        self.launch(package).map(|_| ())
    }

    /// `am start -a android.intent.action.VIEW -d URI` (and a few other actions).
    pub fn view(&mut self, action: &str, uri: &str) -> Result<String, PhoneError> {
        let scheme = uri.split(':').next().unwrap_or("").to_ascii_lowercase();
        let package = match (action, scheme.as_str()) {
            (
                "android.settings.SETTINGS"
                | "android.settings.WIFI_SETTINGS"
                | "android.settings.BLUETOOTH_SETTINGS",
                _,
            ) => "com.android.settings",
            ("android.intent.action.VIEW", "http" | "https") => "com.android.chrome",
            ("android.intent.action.VIEW" | "android.intent.action.DIAL", "tel") => {
                "com.android.dialer"
            }
            ("android.intent.action.VIEW" | "android.intent.action.SENDTO", "mailto") => {
                "com.google.android.gm"
            }
            ("android.intent.action.VIEW", "geo") => "com.google.android.apps.maps",
            ("android.intent.action.VIEW" | "android.intent.action.SENDTO", "sms" | "smsto") => {
                "com.google.android.apps.messaging"
            }
            ("android.intent.action.VIEW", "content") if uri.contains("contacts") => {
                "com.android.contacts"
            }
            ("android.intent.action.VIEW", "market") => "com.android.vending",
            _ => {
                let dat = if uri.is_empty() {
                    String::new()
                } else {
                    format!(" dat={uri}")
                };
                return Err(PhoneError::NoHandler(format!("act={action}{dat}")));
            }
        };
        self.launch(package)?;
        if package == "com.android.chrome" {
            self.state.browser.url = uri.to_owned();
        }
        Ok(package.to_owned())
    }

    /// `am force-stop PKG`: closes the app (home if it was in front) and forgets its drafts.
    pub fn force_stop(&mut self, package: &str) {
        self.invalidate();
        if self.focus_component().0 == package && package != LAUNCHER_PACKAGE {
            self.home();
        }
        self.state.ui.recents.retain(|p| p != package);
    }

    // ---- actions ----

    fn apply(&mut self, action: Action, bounds: Rect, x: i32) {
        let ui = &mut self.state.ui;
        match action {
            Action::NavBack => self.back(),
            Action::NavHome => self.home(),
            Action::NavRecents => self.recents(),
            Action::Launch(pkg) | Action::RecentsOpen(pkg) => {
                let _ = self.launch(&pkg);
            }
            Action::LauncherPage(p) => ui.launcher_page = p,
            Action::ToggleWifi => self.state.settings.wifi = !self.state.settings.wifi,
            Action::ToggleBluetooth => {
                self.state.settings.bluetooth = !self.state.settings.bluetooth
            }
            Action::ToggleAirplane => {
                if self.state.settings.airplane_mode {
                    self.state.settings.airplane_mode = false;
                } else {
                    ui.dialog = Some(Dialog::AirplaneConfirm);
                }
            }
            Action::AirplaneConfirm => {
                let s = &mut self.state.settings;
                s.airplane_mode = true;
                s.wifi = false;
                s.bluetooth = false;
                ui.dialog = None;
            }
            Action::Brightness => self.set_brightness_at(bounds, x),
            Action::Focus(field) => {
                if field == Field::BrowserUrl && ui.focus != Some(Field::BrowserUrl) {
                    ui.browser_input = self.state.browser.url.clone();
                }
                ui.focus = Some(field);
            }
            Action::Key(cap) => self.keyboard_key(cap),
            Action::ContactOpen(i) => self.push(Screen::ContactDetail { index: i }),
            Action::ContactNew => {
                ui.contact_name.clear();
                ui.contact_phone.clear();
                self.push(Screen::ContactEditor);
                self.state.ui.focus = Some(Field::ContactName);
            }
            Action::ContactSave => {
                let name = ui.contact_name.trim().to_owned();
                let phone = ui.contact_phone.trim().to_owned();
                if !name.is_empty() || !phone.is_empty() {
                    self.state.contacts.push(Contact { name, phone });
                }
                self.pop();
            }
            Action::NoteOpen(i) | Action::NoteEdit(i) => {
                if let Some(note) = self.state.notes.get(i) {
                    ui.note_title = note.title.clone();
                    ui.note_body = note.body.clone();
                    self.push(Screen::NoteEditor { index: Some(i) });
                }
            }
            Action::NoteNew => {
                // Pre-filled title: typing appends to it unless the agent clears it first.
                ui.note_title = "Untitled".to_owned();
                ui.note_body.clear();
                self.push(Screen::NoteEditor { index: None });
            }
            Action::NoteSave => {
                let note = Note {
                    title: ui.note_title.clone(),
                    body: ui.note_body.clone(),
                };
                match self.top() {
                    Screen::NoteEditor { index: Some(i) } if i < self.state.notes.len() => {
                        self.state.notes[i] = note
                    }
                    _ => self.state.notes.insert(0, note),
                }
                self.pop();
            }
            Action::NoteMenu(i) => ui.dialog = Some(Dialog::NoteMenu { index: i }),
            Action::NoteDelete(i) => {
                if i < self.state.notes.len() {
                    self.state.notes.remove(i);
                }
                ui.dialog = None;
            }
            Action::DiscardNote => self.pop(),
            Action::DismissDialog => ui.dialog = None,
            Action::AlarmNew => {
                ui.alarm_hour = 8;
                ui.alarm_minute = 0;
                self.push(Screen::AlarmPicker);
            }
            Action::AlarmToggle(i) => {
                if let Some(a) = self.state.alarms.get_mut(i) {
                    a.enabled = !a.enabled;
                }
            }
            Action::AlarmMenu(i) => ui.dialog = Some(Dialog::DeleteAlarm { index: i }),
            Action::AlarmDelete(i) => {
                if i < self.state.alarms.len() {
                    self.state.alarms.remove(i);
                }
                ui.dialog = None;
            }
            Action::AlarmHour(d) => {
                ui.alarm_hour = (i16::from(ui.alarm_hour) + i16::from(d)).rem_euclid(24) as u8
            }
            Action::AlarmMinute(d) => {
                ui.alarm_minute = (i16::from(ui.alarm_minute) + i16::from(d)).rem_euclid(60) as u8
            }
            Action::AlarmSave => {
                let alarm = Alarm {
                    hour: ui.alarm_hour,
                    minute: ui.alarm_minute,
                    enabled: true,
                };
                self.state.alarms.push(alarm);
                self.pop();
            }
            Action::Calc(c) => calc_key(&mut self.state.calculator.display, c),
            Action::RecentsClear => {
                ui.recents.clear();
                self.home();
            }
        }
    }

    fn keyboard_key(&mut self, cap: KeyCap) {
        match cap {
            KeyCap::Char(c) => {
                let s: String = if self.state.ui.shift {
                    c.to_uppercase().collect()
                } else {
                    c.to_string()
                };
                self.state.ui.shift = false;
                self.text(&s);
            }
            KeyCap::Shift => self.state.ui.shift = !self.state.ui.shift,
            KeyCap::Backspace => self.delete_char(),
            KeyCap::Enter => self.enter(),
            KeyCap::Space => self.text(" "),
            KeyCap::Symbols => self.state.ui.symbols = !self.state.ui.symbols,
        }
    }
}

/// One calculator key press on `display`.
pub fn calc_key(display: &mut String, key: char) {
    let fresh = display == "0" || display == "Error";
    match key {
        'C' => *display = "0".to_owned(),
        '⌫' => {
            display.pop();
            if display.is_empty() || fresh {
                *display = "0".to_owned();
            }
        }
        '=' => {
            *display = match eval(display) {
                Some(v) if v.is_finite() => format_number(v),
                _ => "Error".to_owned(),
            }
        }
        c if c.is_ascii_digit() || c == '(' || c == '.' => {
            if fresh && c != '.' {
                display.clear();
            }
            display.push(c);
        }
        c => {
            if display == "Error" {
                *display = "0".to_owned();
            }
            display.push(c);
        }
    }
}

fn format_number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        let s = format!("{v:.10}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// Evaluates `+ − × ÷` with parentheses (also accepts ASCII `- * /`).
pub fn eval(expr: &str) -> Option<f64> {
    let chars: Vec<char> = expr.chars().filter(|c| !c.is_whitespace()).collect();
    let mut pos = 0;
    let v = parse_sum(&chars, &mut pos)?;
    (pos == chars.len()).then_some(v)
}

fn parse_sum(c: &[char], pos: &mut usize) -> Option<f64> {
    let mut v = parse_product(c, pos)?;
    while let Some(&op) = c.get(*pos) {
        match op {
            '+' => {
                *pos += 1;
                v += parse_product(c, pos)?;
            }
            '−' | '-' => {
                *pos += 1;
                v -= parse_product(c, pos)?;
            }
            _ => break,
        }
    }
    Some(v)
}

fn parse_product(c: &[char], pos: &mut usize) -> Option<f64> {
    let mut v = parse_atom(c, pos)?;
    while let Some(&op) = c.get(*pos) {
        match op {
            '×' | '*' => {
                *pos += 1;
                v *= parse_atom(c, pos)?;
            }
            '÷' | '/' => {
                *pos += 1;
                v /= parse_atom(c, pos)?;
            }
            _ => break,
        }
    }
    Some(v)
}

fn parse_atom(c: &[char], pos: &mut usize) -> Option<f64> {
    match c.get(*pos)? {
        '(' => {
            *pos += 1;
            let v = parse_sum(c, pos)?;
            (c.get(*pos) == Some(&')')).then(|| *pos += 1)?;
            Some(v)
        }
        '−' | '-' => {
            *pos += 1;
            parse_atom(c, pos).map(|v| -v)
        }
        _ => {
            let start = *pos;
            while c
                .get(*pos)
                .is_some_and(|ch| ch.is_ascii_digit() || *ch == '.')
            {
                *pos += 1;
            }
            c[start..*pos].iter().collect::<String>().parse().ok()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phone() -> Phone {
        Phone::new(PhoneConfig::default(), Arc::new(Faults::new())).expect("phone")
    }

    fn tap_id(p: &mut Phone, id: &str) {
        let (x, y) = p
            .layout()
            .app
            .find_id(id)
            .unwrap_or_else(|| panic!("no node {id}"))
            .bounds
            .center();
        p.tap(x, y);
    }

    fn tap_text(p: &mut Phone, text: &str) {
        let (x, y) = p
            .layout()
            .app
            .find_text(text)
            .unwrap_or_else(|| panic!("no text {text}"))
            .bounds
            .center();
        p.tap(x, y);
    }

    #[test]
    fn wifi_switch_and_airplane_dialog() {
        let mut p = phone();
        p.launch("com.android.settings").expect("settings");
        assert!(p.state().settings.wifi);
        tap_id(&mut p, "switch_wifi");
        assert!(!p.state().settings.wifi);
        tap_id(&mut p, "switch_airplane");
        assert_eq!(p.state().ui.dialog, Some(Dialog::AirplaneConfirm));
        assert!(!p.state().settings.airplane_mode, "needs confirmation");
        tap_text(&mut p, "Turn on");
        let st = p.state();
        assert!(st.settings.airplane_mode && !st.settings.bluetooth && st.ui.dialog.is_none());
    }

    #[test]
    fn banner_ignores_taps_and_slider_follows_touch() {
        let mut p = phone();
        p.launch("com.android.settings").expect("settings");
        let before = p.state();
        tap_id(&mut p, "suggestion_banner");
        assert_eq!(before, p.state());
        let b = p
            .layout()
            .app
            .find_id("brightness_slider")
            .expect("slider")
            .bounds;
        p.tap(b.x1 + b.width() / 4, b.center().1);
        assert_eq!(p.state().settings.brightness, 25);
        p.swipe(
            b.x1 + b.width() / 4,
            b.center().1,
            b.x2 - 1,
            b.center().1,
            300,
        );
        assert_eq!(p.state().settings.brightness, 99);
    }

    #[test]
    fn new_note_keeps_prefilled_title_and_saves() {
        let mut p = phone();
        p.launch("com.simphone.notes").expect("notes");
        p.text("ignored: nothing focused");
        tap_id(&mut p, "fab");
        tap_id(&mut p, "title_input");
        assert!(p.state().keyboard_visible);
        p.text(" list");
        tap_id(&mut p, "body_input");
        p.text("牛奶和鸡蛋");
        tap_id(&mut p, "save");
        let st = p.state();
        assert_eq!(
            st.notes[0],
            Note {
                title: "Untitled list".into(),
                body: "牛奶和鸡蛋".into()
            }
        );
        assert_eq!(st.foreground, "com.simphone.notes");
        assert_eq!(st.ui.stack.last(), Some(&Screen::Notes));
    }

    #[test]
    fn long_press_deletes_note_and_back_asks_before_discarding() {
        let mut p = phone();
        p.launch("com.simphone.notes").expect("notes");
        let count = p.state().notes.len();
        let (x, y) = p
            .layout()
            .app
            .find_text("Shopping list")
            .expect("first note")
            .bounds
            .center();
        p.swipe(x, y, x, y, 800);
        assert_eq!(p.state().ui.dialog, Some(Dialog::NoteMenu { index: 0 }));
        tap_text(&mut p, "Delete");
        assert_eq!(p.state().notes.len(), count - 1);
        assert!(p.state().notes.iter().all(|n| n.title != "Shopping list"));

        tap_id(&mut p, "fab");
        tap_id(&mut p, "body_input");
        p.text("x");
        p.key(keycode::BACK); // hides the keyboard
        assert!(!p.state().keyboard_visible);
        p.key(keycode::BACK);
        assert_eq!(p.state().ui.dialog, Some(Dialog::DiscardNote));
        tap_text(&mut p, "Discard");
        assert_eq!(p.state().notes.len(), count - 1);
        assert_eq!(p.state().ui.stack.last(), Some(&Screen::Notes));
    }

    #[test]
    fn last_note_needs_scrolling() {
        let mut p = phone();
        p.launch("com.simphone.notes").expect("notes");
        assert!(
            p.layout().app.find_text("Wedding plans").is_none(),
            "last note should be off screen"
        );
        for _ in 0..3 {
            p.swipe(540, 1800, 540, 600, 300);
        }
        assert!(
            p.layout().app.find_text("Wedding plans").is_some(),
            "last note visible after scrolling"
        );
        assert!(p.layout().app.find_text("Shopping list").is_none());
    }

    #[test]
    fn contacts_add_and_search() {
        let mut p = phone();
        p.launch("com.android.contacts").expect("contacts");
        tap_id(&mut p, "fab");
        assert_eq!(
            p.state().ui.focus,
            Some(Field::ContactName),
            "name focused on open"
        );
        p.text("Yuki Tanaka");
        tap_id(&mut p, "phone_field");
        p.text("+81 90 1234");
        tap_id(&mut p, "editor_menu_save_button");
        assert!(p
            .state()
            .contacts
            .iter()
            .any(|c| c.name == "Yuki Tanaka" && c.phone == "+81 90 1234"));
        tap_id(&mut p, "search_view");
        p.text("yuk");
        let layout = p.layout();
        assert!(layout.app.find_text("Yuki Tanaka").is_some());
        assert!(layout.app.find_text("Alice Martin").is_none());
    }

    #[test]
    fn alarm_picker_and_toggle() {
        let mut p = phone();
        p.launch("com.android.deskclock").expect("clock");
        tap_id(&mut p, "fab");
        tap_id(&mut p, "hour_down");
        tap_id(&mut p, "minute_up");
        tap_id(&mut p, "minute_down");
        tap_id(&mut p, "minute_down");
        tap_text(&mut p, "OK");
        let st = p.state();
        assert_eq!(
            st.alarms.last(),
            Some(&Alarm {
                hour: 7,
                minute: 59,
                enabled: true
            })
        );
        tap_id(&mut p, "onoff");
        assert!(p.state().alarms[0].enabled, "first alarm was off, now on");
    }

    #[test]
    fn launcher_pages_and_keyboard_typing() {
        let mut p = phone();
        assert!(
            p.layout().app.find_text("Notes").is_none(),
            "Notes is on page 2"
        );
        p.swipe(900, 1200, 100, 1200, 200);
        tap_text(&mut p, "Notes");
        assert_eq!(p.state().foreground, "com.simphone.notes");
        tap_id(&mut p, "fab");
        tap_id(&mut p, "body_input");
        let kb = p
            .layout()
            .system
            .iter()
            .find_map(|n| n.find_id("keyboard_view").cloned())
            .expect("keyboard");
        for ch in ["⇧", "h", "i"] {
            let (x, y) = kb.find_text(ch).expect("key").bounds.center();
            p.tap(x, y);
        }
        assert_eq!(p.state().ui.note_body, "Hi");
    }

    #[test]
    fn calculator_evaluates() {
        let mut d = "0".to_owned();
        for k in "12+3×4=".chars() {
            calc_key(&mut d, k);
        }
        assert_eq!(d, "24");
        assert_eq!(eval("(1+2)÷4"), Some(0.75));
        assert_eq!(eval("1+"), None);
    }

    #[test]
    fn frames_are_deterministic_and_cached() {
        let mut a = phone();
        let mut b = phone();
        a.launch("com.android.settings").expect("settings");
        b.launch("com.android.settings").expect("settings");
        let fa = a.frame().expect("frame");
        assert!(
            fa.rgba == b.frame().expect("frame").rgba,
            "same state, same pixels"
        );
        assert!(Arc::ptr_eq(&fa, &a.frame().expect("frame")), "cached");
        a.set_clock(10, 0);
        assert!(
            fa.rgba != a.frame().expect("frame").rgba,
            "clock change redraws"
        );
    }

    #[test]
    fn freeze_fault_keeps_the_frame() {
        let faults = Arc::new(Faults::new());
        let mut p = Phone::new(PhoneConfig::default(), Arc::clone(&faults)).expect("phone");
        let before = p.frame().expect("frame");
        faults.set_frozen(true);
        p.launch("com.android.settings").expect("settings");
        assert!(
            before.rgba == p.frame().expect("frame").rgba,
            "frozen frame must not change"
        );
        faults.set_frozen(false);
        assert!(
            before.rgba != p.frame().expect("frame").rgba,
            "unfrozen frame shows the new screen"
        );
    }

    #[test]
    fn state_roundtrips_and_partial_load_works() {
        let mut p = phone();
        p.launch("com.android.settings").expect("settings");
        let json = serde_json::to_string(&p.state()).expect("json");
        let mut q = phone();
        q.load_state_json(&json).expect("load");
        assert_eq!(p.state(), q.state());
        q.load_state_json(
            r#"{"notes":[{"title":"A","body":"B"}],"foreground":"com.android.contacts"}"#,
        )
        .expect("partial");
        let st = q.state();
        assert_eq!(st.notes.len(), 1);
        assert_eq!(st.foreground, "com.android.contacts");
        assert!(st.settings.wifi);
        assert!(q.load_state_json("{").is_err());
    }
}
