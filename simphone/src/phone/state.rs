//! The phone's observable state, as `simctl state` prints it and `simctl load` / `--state`
//! read it. Every field has a default, so a partial JSON document (say only `"notes"`) loads.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The package of the home screen.
pub const LAUNCHER_PACKAGE: &str = "com.android.launcher3";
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

/// An app the phone knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct App {
    /// Package name.
    pub package: &'static str,
    /// Launcher label.
    pub label: &'static str,
    /// Launcher activity, as `cmd package resolve-activity --brief` prints it (short form
    /// when it starts with a dot).
    pub activity: &'static str,
    /// Shown by `pm list packages -3`.
    pub third_party: bool,
    /// Icon colour.
    pub color: (u8, u8, u8),
}

impl App {
    /// `PKG/ACTIVITY` as `dumpsys` prints it.
    pub fn component(&self) -> String {
        format!("{}/{}", self.package, self.activity)
    }

    /// The fully qualified activity class.
    pub fn full_activity(&self) -> String {
        if self.activity.starts_with('.') {
            format!("{}{}", self.package, self.activity)
        } else {
            self.activity.to_owned()
        }
    }
}

const fn app(
    package: &'static str,
    label: &'static str,
    activity: &'static str,
    third_party: bool,
    color: (u8, u8, u8),
) -> App {
    App {
        package,
        label,
        activity,
        third_party,
        color,
    }
}

/// Launchable apps, in launcher order (16 per page).
pub const APPS: &[App] = &[
    app(
        "com.android.dialer",
        "Phone",
        ".main.impl.MainActivity",
        false,
        (52, 168, 83),
    ),
    app(
        "com.google.android.apps.messaging",
        "Messages",
        ".ui.ConversationListActivity",
        false,
        (26, 115, 232),
    ),
    app(
        "com.android.chrome",
        "Chrome",
        "com.google.android.apps.chrome.Main",
        false,
        (234, 67, 53),
    ),
    app(
        "com.android.camera2",
        "Camera",
        "com.android.camera.CameraLauncher",
        false,
        (95, 99, 104),
    ),
    app(
        "com.android.settings",
        "Settings",
        ".Settings",
        false,
        (66, 133, 244),
    ),
    app(
        "com.android.contacts",
        "Contacts",
        ".activities.PeopleActivity",
        false,
        (3, 155, 229),
    ),
    app(
        "com.android.deskclock",
        "Clock",
        ".DeskClock",
        false,
        (57, 73, 171),
    ),
    app(
        "com.android.calculator2",
        "Calculator",
        ".Calculator",
        false,
        (0, 137, 123),
    ),
    app(
        "com.google.android.gm",
        "Gmail",
        ".ConversationListActivityGmail",
        false,
        (217, 48, 37),
    ),
    app(
        "com.google.android.apps.maps",
        "Maps",
        "com.google.android.maps.MapsActivity",
        false,
        (15, 157, 88),
    ),
    app(
        "com.google.android.apps.photos",
        "Photos",
        ".home.HomeActivity",
        false,
        (251, 188, 5),
    ),
    app(
        "com.android.vending",
        "Play Store",
        "com.google.android.finsky.activities.MainActivity",
        false,
        (1, 135, 95),
    ),
    app(
        "com.google.android.calendar",
        "Calendar",
        "com.android.calendar.AllInOneActivity",
        false,
        (66, 133, 244),
    ),
    app(
        "com.google.android.youtube",
        "YouTube",
        "com.google.android.apps.youtube.app.WatchWhileActivity",
        false,
        (255, 0, 0),
    ),
    app(
        "com.google.android.documentsui",
        "Files",
        "com.android.documentsui.files.FilesActivity",
        false,
        (26, 115, 232),
    ),
    app(
        "com.google.android.apps.docs",
        "Drive",
        ".app.NewMainProxyActivity",
        false,
        (244, 180, 0),
    ),
    app(
        "com.simphone.notes",
        "Notes",
        ".NotesActivity",
        true,
        (249, 171, 0),
    ),
    app(
        "com.spotify.music",
        "Spotify",
        ".MainActivity",
        true,
        (30, 215, 96),
    ),
    app("com.whatsapp", "WhatsApp", ".Main", true, (37, 211, 102)),
];

/// The home screen app (not shown in the launcher grid).
pub const LAUNCHER_APP: App = app(
    LAUNCHER_PACKAGE,
    "Pixel Launcher",
    "com.android.launcher3.uioverrides.QuickstepLauncher",
    false,
    (32, 33, 36),
);

/// Installed packages without a launcher icon (what `pm list packages` adds).
pub const SYSTEM_PACKAGES: &[&str] = &[
    "android",
    LAUNCHER_PACKAGE,
    "com.android.systemui",
    "com.android.phone",
    "com.android.shell",
    "com.android.bluetooth",
    "com.android.nfc",
    "com.android.providers.contacts",
    "com.android.providers.settings",
    "com.android.providers.media",
    "com.android.providers.downloads",
    "com.android.packageinstaller",
    "com.android.permissioncontroller",
    "com.android.keychain",
    "com.android.printspooler",
    "com.android.webview",
    "com.google.android.gms",
    "com.google.android.gsf",
    "com.google.android.inputmethod.latin",
];

/// Third-party packages without a launcher icon.
pub const THIRD_PARTY_PACKAGES: &[&str] = &["com.android.adbkeyboard"];

/// Looks up a launchable app.
pub fn find_app(package: &str) -> Option<&'static App> {
    if package == LAUNCHER_PACKAGE {
        return Some(&LAUNCHER_APP);
    }
    APPS.iter().find(|a| a.package == package)
}
