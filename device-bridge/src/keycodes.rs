//! Android key codes by name, for the `key` and `system_button` actions.

use mobileuse_protocol::SystemButton;

/// `(name, code)`: the `KEYCODE_` name without its prefix, lower case.
#[rustfmt::skip]
const KEYS: &[(&str, u32)] = &[
    ("soft_left", 1), ("soft_right", 2), ("home", 3), ("back", 4), ("call", 5), ("endcall", 6),
    ("0", 7), ("1", 8), ("2", 9), ("3", 10), ("4", 11), ("5", 12), ("6", 13), ("7", 14),
    ("8", 15), ("9", 16), ("star", 17), ("pound", 18), ("dpad_up", 19), ("dpad_down", 20),
    ("dpad_left", 21), ("dpad_right", 22), ("dpad_center", 23), ("volume_up", 24),
    ("volume_down", 25), ("power", 26), ("camera", 27), ("clear", 28),
    ("a", 29), ("b", 30), ("c", 31), ("d", 32), ("e", 33), ("f", 34), ("g", 35), ("h", 36),
    ("i", 37), ("j", 38), ("k", 39), ("l", 40), ("m", 41), ("n", 42), ("o", 43), ("p", 44),
    ("q", 45), ("r", 46), ("s", 47), ("t", 48), ("u", 49), ("v", 50), ("w", 51), ("x", 52),
    ("y", 53), ("z", 54), ("comma", 55), ("period", 56), ("alt_left", 57), ("alt_right", 58),
    ("shift_left", 59), ("shift_right", 60), ("tab", 61), ("space", 62), ("sym", 63),
    ("explorer", 64), ("envelope", 65), ("enter", 66), ("del", 67), ("grave", 68),
    ("minus", 69), ("equals", 70), ("left_bracket", 71), ("right_bracket", 72),
    ("backslash", 73), ("semicolon", 74), ("apostrophe", 75), ("slash", 76), ("at", 77),
    ("num", 78), ("headsethook", 79), ("focus", 80), ("plus", 81), ("menu", 82),
    ("notification", 83), ("search", 84), ("media_play_pause", 85), ("media_stop", 86),
    ("media_next", 87), ("media_previous", 88), ("media_rewind", 89),
    ("media_fast_forward", 90), ("mute", 91), ("page_up", 92), ("page_down", 93),
    ("escape", 111), ("forward_del", 112), ("ctrl_left", 113), ("ctrl_right", 114),
    ("caps_lock", 115), ("move_home", 122), ("move_end", 123), ("insert", 124),
    ("forward", 125), ("media_play", 126), ("media_pause", 127), ("volume_mute", 164),
    ("info", 165), ("channel_up", 166), ("channel_down", 167), ("zoom_in", 168),
    ("zoom_out", 169), ("settings", 176), ("app_switch", 187), ("assist", 219),
    ("brightness_down", 220), ("brightness_up", 221), ("sleep", 223), ("wakeup", 224),
    ("voice_assist", 231), ("all_apps", 284),
];

/// Common words people (and models) use for keys.
#[rustfmt::skip]
const ALIASES: &[(&str, &str)] = &[
    ("backspace", "del"), ("delete", "del"), ("return", "enter"), ("esc", "escape"),
    ("recents", "app_switch"), ("recent_apps", "app_switch"), ("overview", "app_switch"),
    ("volumeup", "volume_up"), ("volumedown", "volume_down"), ("vol_up", "volume_up"),
    ("vol_down", "volume_down"), ("up", "dpad_up"), ("down", "dpad_down"),
    ("left", "dpad_left"), ("right", "dpad_right"), ("center", "dpad_center"),
    ("ok", "dpad_center"), ("play_pause", "media_play_pause"), ("end", "move_end"),
    ("pageup", "page_up"), ("pagedown", "page_down"), ("lock", "power"),
];

/// Why a key name was not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown key {name:?}; use a key name such as {suggestions}, a KEYCODE_* name, or a key code number")]
pub struct UnknownKey {
    pub name: String,
    pub suggestions: String,
}

/// Resolves `volume_up`, `Volume Up`, `KEYCODE_VOLUME_UP`, `backspace` or `24` to a key code.
pub fn parse_key(name: &str) -> Result<u32, UnknownKey> {
    let trimmed = name.trim();
    if let Ok(code) = trimmed.parse::<u32>() {
        return Ok(code);
    }
    let lower = trimmed.to_ascii_lowercase().replace([' ', '-'], "_");
    let bare = lower.strip_prefix("keycode_").unwrap_or(&lower);
    let bare = ALIASES
        .iter()
        .find(|(alias, _)| *alias == bare)
        .map_or(bare, |(_, real)| real);
    if let Some((_, code)) = KEYS.iter().find(|(n, _)| *n == bare) {
        return Ok(*code);
    }
    let mut scored: Vec<(usize, &str)> = KEYS
        .iter()
        .map(|(n, _)| (strsim::levenshtein(bare, n), *n))
        .collect();
    scored.sort();
    let suggestions = scored
        .iter()
        .take(3)
        .map(|(_, n)| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ");
    Err(UnknownKey {
        name: name.to_owned(),
        suggestions,
    })
}

/// The key code of a system button.
pub fn system_button_code(button: SystemButton) -> u32 {
    match button {
        SystemButton::Back => 4,
        SystemButton::Home => 3,
        SystemButton::Menu => 82,
        SystemButton::Enter => 66,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_codes_and_aliases() {
        assert_eq!(parse_key("volume_up"), Ok(24));
        assert_eq!(parse_key("KEYCODE_VOLUME_UP"), Ok(24));
        assert_eq!(parse_key("Volume Up"), Ok(24));
        assert_eq!(parse_key("keycode_home"), Ok(3));
        assert_eq!(parse_key("backspace"), Ok(67));
        assert_eq!(parse_key("187"), Ok(187));
        assert_eq!(parse_key("a"), Ok(29));
        let err = parse_key("volum_upp").unwrap_err();
        assert!(err.suggestions.contains("volume_up"), "{err}");
        assert!(err.to_string().contains("KEYCODE_"));
    }

    #[test]
    fn buttons() {
        assert_eq!(system_button_code(SystemButton::Back), 4);
        assert_eq!(system_button_code(SystemButton::Enter), 66);
    }
}
