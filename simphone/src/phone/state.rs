//! The phone's observable state, as `simctl state` prints it and `simctl load` / `--state`
//! read it. Every field has a default, so a partial JSON document (say only `"notes"`) loads.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::packages::LAUNCHER_PACKAGE;

/// The default (on-screen keyboard) input method.
pub const LATIN_IME: &str =
    "com.google.android.inputmethod.latin/com.android.inputmethod.latin.LatinIME";
/// The ADB keyboard input method (installed, not enabled by default).
pub const ADB_IME: &str = "com.android.adbkeyboard/.AdbIME";

/// Everything a test or an evaluator may check or set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PhoneState {
    /// Package of the foreground app (derived from `ui.stack`; ignored on load when `ui` is
    /// given, otherwise that app is brought to the front).
    pub foreground: String,
    /// `PKG/ACTIVITY` of the foreground activity (derived).
    pub activity: String,
    /// Whether the on-screen keyboard is shown (derived).
    pub keyboard_visible: bool,
    /// Status-bar clock, `HH:MM`, fixed until set.
    pub clock: String,
    /// The calendar day, `YYYY-MM-DD`, fixed until set (`simctl clock DATE HH:MM`).
    pub date: String,
    /// Settings toggles and slider.
    pub settings: Settings,
    /// Contacts, in insertion order.
    pub contacts: Vec<Contact>,
    /// Notes, newest first.
    pub notes: Vec<Note>,
    /// Alarms, in creation order.
    pub alarms: Vec<Alarm>,
    /// Calculator display.
    pub calculator: Calculator,
    /// Browser (Chrome) page.
    pub browser: Browser,
    /// Input methods.
    pub ime: Ime,
    /// Navigation, focus, drafts and scroll positions.
    pub ui: Ui,
}

/// The Settings app's values.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Wi-Fi on.
    pub wifi: bool,
    /// Bluetooth on.
    pub bluetooth: bool,
    /// Airplane mode on.
    pub airplane_mode: bool,
    /// Brightness, 0..=100.
    pub brightness: u8,
}

/// One contact.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Contact {
    /// Display name.
    pub name: String,
    /// Phone number as typed.
    pub phone: String,
}

/// One note.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Note {
    /// Title.
    pub title: String,
    /// Body.
    pub body: String,
}

/// The day the phone thinks it is until told otherwise (a Monday).
pub const DEFAULT_DATE: &str = "2025-06-02";

/// One alarm.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Alarm {
    /// Hour, 0..=23.
    pub hour: u8,
    /// Minute, 0..=59.
    pub minute: u8,
    /// Whether it will ring.
    pub enabled: bool,
}

/// The Calculator's display.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Calculator {
    /// What the display shows (an expression or a result).
    pub display: String,
}

/// The browser's current page.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(default)]
pub struct Browser {
    /// Current URL (empty: new tab page).
    pub url: String,
}

/// Input methods.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Ime {
    /// The current input method id.
    pub current: String,
    /// Enabled input method ids.
    pub enabled: Vec<String>,
}

/// A screen on the back stack.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "screen", rename_all = "snake_case")]
pub enum Screen {
    /// Home screen.
    Launcher,
    /// Overview of recent apps.
    Recents,
    /// Settings main page.
    Settings,
    /// Contacts list.
    Contacts,
    /// One contact.
    ContactDetail {
        /// Index into `contacts`.
        index: usize,
    },
    /// New-contact form.
    ContactEditor,
    /// Notes list.
    Notes,
    /// Note editor; `index` is `None` for a new note.
    NoteEditor {
        /// Index into `notes`, or `None` for a new one.
        index: Option<usize>,
    },
    /// Clock: alarm list.
    Alarms,
    /// Clock: time picker for a new alarm.
    AlarmPicker,
    /// Calculator.
    Calculator,
    /// Chrome.
    Browser,
    /// Any other launchable app: a plain page with its label.
    Generic {
        /// Its package.
        package: String,
    },
}

/// A modal dialog over the current screen.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "dialog", rename_all = "snake_case")]
pub enum Dialog {
    /// "Turn on airplane mode?"
    AirplaneConfirm,
    /// Long-press menu on a note: Edit / Delete.
    NoteMenu {
        /// Index into `notes`.
        index: usize,
    },
    /// "Discard changes?" when leaving a modified note.
    DiscardNote,
    /// "Delete alarm?"
    DeleteAlarm {
        /// Index into `alarms`.
        index: usize,
    },
}

/// A text field that can hold focus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    /// Note title.
    NoteTitle,
    /// Note body.
    NoteBody,
    /// New contact's name.
    ContactName,
    /// New contact's phone.
    ContactPhone,
    /// Contacts search box.
    ContactSearch,
    /// Browser address bar.
    BrowserUrl,
}

/// A scrollable region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScrollKey {
    /// Notes list.
    Notes,
    /// Contacts list.
    Contacts,
    /// Alarm list.
    Alarms,
}

/// Transient UI state: navigation, focus, drafts, scroll.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Ui {
    /// Back stack, bottom first; never empty (the launcher is at the bottom).
    pub stack: Vec<Screen>,
    /// Open dialog.
    pub dialog: Option<Dialog>,
    /// Focused text field.
    pub focus: Option<Field>,
    /// Launcher page, from 0.
    pub launcher_page: usize,
    /// Recently used packages, most recent first.
    pub recents: Vec<String>,
    /// Scroll offsets in design pixels (1080-wide units).
    pub scroll: BTreeMap<ScrollKey, i32>,
    /// Note editor draft title.
    pub note_title: String,
    /// Note editor draft body.
    pub note_body: String,
    /// New-contact draft name.
    pub contact_name: String,
    /// New-contact draft phone.
    pub contact_phone: String,
    /// Contacts search query.
    pub contact_query: String,
    /// Browser address bar draft.
    pub browser_input: String,
    /// Time picker hour.
    pub alarm_hour: u8,
    /// Time picker minute.
    pub alarm_minute: u8,
    /// On-screen keyboard: next letter upper case.
    pub shift: bool,
    /// On-screen keyboard: digits and symbols page.
    pub symbols: bool,
}

impl Ui {
    /// The screen on top of the back stack.
    pub fn top(&self) -> Screen {
        self.stack.last().cloned().unwrap_or(Screen::Launcher)
    }

    /// Opens `screen` over the current one (closing any dialog and the keyboard).
    pub fn push(&mut self, screen: Screen) {
        self.focus = None;
        self.dialog = None;
        self.stack.push(screen);
    }

    /// Closes the top screen; the launcher stays at the bottom.
    pub fn pop(&mut self) {
        self.focus = None;
        self.dialog = None;
        self.stack.pop();
        if self.stack.is_empty() {
            self.stack.push(Screen::Launcher);
        }
    }

    /// Back to the home screen alone.
    pub fn home(&mut self) {
        self.focus = None;
        self.dialog = None;
        self.stack = vec![Screen::Launcher];
    }

    /// The draft text a field shows.
    pub fn draft(&self, field: Field) -> &str {
        match field {
            Field::NoteTitle => &self.note_title,
            Field::NoteBody => &self.note_body,
            Field::ContactName => &self.contact_name,
            Field::ContactPhone => &self.contact_phone,
            Field::ContactSearch => &self.contact_query,
            Field::BrowserUrl => &self.browser_input,
        }
    }

    /// The draft text a field edits.
    pub fn field_mut(&mut self, field: Field) -> &mut String {
        match field {
            Field::NoteTitle => &mut self.note_title,
            Field::NoteBody => &mut self.note_body,
            Field::ContactName => &mut self.contact_name,
            Field::ContactPhone => &mut self.contact_phone,
            Field::ContactSearch => &mut self.contact_query,
            Field::BrowserUrl => &mut self.browser_input,
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            wifi: true,
            bluetooth: false,
            airplane_mode: false,
            brightness: 60,
        }
    }
}

impl Default for Calculator {
    fn default() -> Self {
        Self {
            display: "0".to_owned(),
        }
    }
}

impl Default for Ime {
    fn default() -> Self {
        Self {
            current: LATIN_IME.to_owned(),
            enabled: vec![LATIN_IME.to_owned()],
        }
    }
}

impl Default for Ui {
    fn default() -> Self {
        Self {
            stack: vec![Screen::Launcher],
            dialog: None,
            focus: None,
            launcher_page: 0,
            recents: Vec::new(),
            scroll: BTreeMap::new(),
            note_title: String::new(),
            note_body: String::new(),
            contact_name: String::new(),
            contact_phone: String::new(),
            contact_query: String::new(),
            browser_input: String::new(),
            alarm_hour: 7,
            alarm_minute: 0,
            shift: false,
            symbols: false,
        }
    }
}

impl Default for PhoneState {
    fn default() -> Self {
        let contacts = [
            ("Alice Martin", "+1 555-0101"),
            ("Bob Chen", "+1 555-0102"),
            ("Carla Gomez", "+1 555-0103"),
            ("David Okafor", "+1 555-0104"),
            ("Emma Schulz", "+1 555-0105"),
            ("Farid Haddad", "+1 555-0106"),
            ("Grace Liu", "+1 555-0107"),
            ("Hugo Bernard", "+1 555-0108"),
            ("Ines Costa", "+1 555-0109"),
            ("Jamal Wright", "+1 555-0110"),
            ("Kenji Sato", "+1 555-0111"),
            ("Lena Novak", "+1 555-0112"),
            ("Mateo Rossi", "+1 555-0113"),
            ("Nina Petrova", "+1 555-0114"),
            ("Omar Aziz", "+1 555-0115"),
            ("Priya Nair", "+1 555-0116"),
            ("Quinn Murphy", "+1 555-0117"),
            ("Rosa Diaz", "+1 555-0118"),
            ("Zoe Walker", "+1 555-0126"),
        ]
        .into_iter()
        .map(|(name, phone)| Contact {
            name: name.to_owned(),
            phone: phone.to_owned(),
        })
        .collect();
        let notes = [
            ("Shopping list", "Bread, butter, apples"),
            ("Meeting notes", "Discuss Q3 roadmap with the team"),
            ("Books to read", "Dune; The Left Hand of Darkness"),
            ("Gym plan", "Mon legs, Wed back, Fri chest"),
            ("Gift ideas", "Scarf for mum, puzzle for Leo"),
            ("Recipes", "Lentil soup: lentils, carrots, cumin"),
            ("Travel checklist", "Passport, charger, adapters"),
            ("Garden", "Water tomatoes every evening"),
            ("Car", "Service due in September"),
            ("Passwords hint", "Ask IT for the new policy"),
            ("Movie night", "Arrival, Paddington 2"),
            ("Birthday party", "Book the room for Saturday"),
            ("Podcast", "Episode 42 about sleep"),
            ("Language study", "Twenty new words per day"),
            ("Home repairs", "Fix the kitchen tap"),
            ("Wedding plans", "Venue visit on the 14th"),
        ]
        .into_iter()
        .map(|(title, body)| Note {
            title: title.to_owned(),
            body: body.to_owned(),
        })
        .collect();
        Self {
            foreground: LAUNCHER_PACKAGE.to_owned(),
            activity: String::new(),
            keyboard_visible: false,
            clock: "09:30".to_owned(),
            date: DEFAULT_DATE.to_owned(),
            settings: Settings::default(),
            contacts,
            notes,
            alarms: vec![
                Alarm {
                    hour: 6,
                    minute: 30,
                    enabled: false,
                },
                Alarm {
                    hour: 7,
                    minute: 0,
                    enabled: true,
                },
            ],
            calculator: Calculator::default(),
            browser: Browser::default(),
            ime: Ime::default(),
            ui: Ui::default(),
        }
    }
}
