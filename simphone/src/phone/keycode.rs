//! Android key codes the phone reacts to, and the names `input keyevent` accepts.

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
