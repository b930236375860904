//! What a touch on a view does: the [`Action`] each tappable node carries, grouped by the
//! app that handles it, and the on-screen keyboard's [`KeyCap`]s.

use super::state::Field;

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
    /// Recents: open an app.
    RecentsOpen(String),
    /// Recents: clear all.
    RecentsClear,
    /// Focus a text field.
    Focus(Field),
    /// On-screen keyboard key.
    Key(KeyCap),
    /// Any dialog: cancel.
    DismissDialog,
    /// The Settings app.
    Settings(SettingsAction),
    /// The Contacts app.
    Contacts(ContactsAction),
    /// The Notes app.
    Notes(NotesAction),
    /// The Clock app.
    Clock(ClockAction),
    /// Calculator key.
    Calc(char),
}

/// What a touch in Settings does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SettingsAction {
    /// Wi-Fi switch.
    ToggleWifi,
    /// Bluetooth switch.
    ToggleBluetooth,
    /// Airplane mode switch (asks first when turning on).
    ToggleAirplane,
    /// The airplane dialog's confirm button.
    AirplaneConfirm,
    /// Brightness slider (value from the touch position).
    Brightness,
}

/// What a touch in Contacts does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactsAction {
    /// Open one.
    Open(usize),
    /// New contact form.
    New,
    /// Save the form.
    Save,
}

/// What a touch in Notes does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotesAction {
    /// Open one in the editor.
    Open(usize),
    /// New note.
    New,
    /// Save the editor.
    Save,
    /// Long-press menu.
    Menu(usize),
    /// Menu: edit.
    Edit(usize),
    /// Menu: delete.
    Delete(usize),
    /// Discard-changes dialog: discard.
    Discard,
}

/// What a touch in Clock does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockAction {
    /// Add alarm.
    New,
    /// Alarm switch.
    Toggle(usize),
    /// Long-press on an alarm.
    Menu(usize),
    /// Confirm deletion.
    Delete(usize),
    /// Time picker: hour step.
    Hour(i8),
    /// Time picker: minute step.
    Minute(i8),
    /// Time picker: OK.
    Save,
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
