//! Turning the text of a `type` action into device commands.
//!
//! ASCII text goes through `input text`, whose argument passes through the device's
//! `sh -c`: every character is kept literal by single-quoting the whole argument (a `'`
//! becomes `'\''`), and spaces become `%s`, which `input` turns back into spaces. Because
//! `input` rewrites *every* `%s`, a literal `%s` in the text is typed in two pieces. Newlines
//! and tabs are sent as Enter and Tab key events. Anything outside printable ASCII goes
//! through the ADB keyboard's base64 broadcast instead (see [`crate::actions`]).

use base64::Engine as _;

/// The ADB keyboard input method.
pub const ADB_KEYBOARD_IME: &str = "com.android.adbkeyboard/.AdbIME";

/// What to tell a user whose phone lacks the ADB keyboard.
pub const ADB_KEYBOARD_HELP: &str = "install ADBKeyboard on the phone: download ADBKeyboard.apk from \
     https://github.com/senzhk/ADBKeyBoard/releases and run `adb -s SERIAL install ADBKeyboard.apk` \
     (the bridge enables it for each non-ASCII text and then restores your keyboard)";

/// Quotes `word` for `sh -c` so that every character stays literal.
pub fn shell_quote(word: &str) -> String {
    let mut out = String::with_capacity(word.len() + 2);
    out.push('\'');
    for c in word.chars() {
        if c == '\'' {
            out.push_str("'\\''");
        } else {
            out.push(c);
        }
    }
    out.push('\'');
    out
}

/// Whether `input text` can type all of `text` (printable ASCII, newline and tab).
pub fn is_plain_ascii(text: &str) -> bool {
    text.chars()
        .all(|c| matches!(c, ' '..='~') || c == '\n' || c == '\t')
}

/// Shell command lines that type ASCII `text` with `input text` and key events.
pub fn input_text_commands(text: &str) -> Vec<String> {
    let mut commands = Vec::new();
    let mut chunk = String::new();
    let flush = |chunk: &mut String, commands: &mut Vec<String>| {
        if !chunk.is_empty() {
            let escaped = chunk.replace(' ', "%s");
            commands.push(format!("input text {}", shell_quote(&escaped)));
            chunk.clear();
        }
    };
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\n' => {
                flush(&mut chunk, &mut commands);
                commands.push("input keyevent 66".to_owned());
            }
            '\t' => {
                flush(&mut chunk, &mut commands);
                commands.push("input keyevent 61".to_owned());
            }
            '%' if chars.peek() == Some(&'s') => {
                // `input` would read `%s` as a space: end the chunk after the `%`.
                chunk.push('%');
                flush(&mut chunk, &mut commands);
            }
            c => chunk.push(c),
        }
    }
    flush(&mut chunk, &mut commands);
    commands
}

/// `am broadcast` that makes the ADB keyboard type `text` (any Unicode).
pub fn adb_keyboard_broadcast(text: &str) -> String {
    let b64 = base64::engine::general_purpose::STANDARD.encode(text.as_bytes());
    format!("am broadcast -a ADB_INPUT_B64 --es msg {b64}")
}

/// Undoes [`shell_quote`] and `%s`, as the device's shell and `input` do; for tests.
#[cfg(test)]
fn device_view(command: &str) -> String {
    let arg = command.strip_prefix("input text ").unwrap_or(command);
    let mut out = String::new();
    let mut quoted = false;
    let mut chars = arg.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\'' => quoted = !quoted,
            '\\' if !quoted => {
                if let Some(n) = chars.next() {
                    out.push(n);
                }
            }
            c => out.push(c),
        }
    }
    out.replace("%s", " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shell_special_character_survives() {
        let text = r#"a b 'q' "d" & $HOME ; | < > ( ) ` \ * ? ~ # ! end"#;
        let commands = input_text_commands(text);
        assert_eq!(commands.len(), 1);
        let cmd = &commands[0];
        assert!(!cmd.contains(' ') || cmd.starts_with("input text '"));
        assert!(
            !cmd["input text ".len()..].contains(' '),
            "spaces are %s: {cmd}"
        );
        assert_eq!(device_view(cmd), text);
    }

    #[test]
    fn literal_percent_s_is_split() {
        let commands = input_text_commands("100%sure");
        assert_eq!(commands, vec!["input text '100%'", "input text 'sure'"]);
        let typed: String = commands.iter().map(|c| device_view(c)).collect();
        assert_eq!(typed, "100%sure");
    }

    #[test]
    fn newlines_and_tabs_are_key_events() {
        assert_eq!(
            input_text_commands("a\nb\tc"),
            vec![
                "input text 'a'",
                "input keyevent 66",
                "input text 'b'",
                "input keyevent 61",
                "input text 'c'"
            ]
        );
        assert!(input_text_commands("").is_empty());
    }

    #[test]
    fn ascii_detection_and_broadcast() {
        assert!(is_plain_ascii("Milk & eggs $5"));
        assert!(!is_plain_ascii("牛奶"));
        assert!(!is_plain_ascii("café"));
        assert_eq!(
            adb_keyboard_broadcast("牛奶"),
            "am broadcast -a ADB_INPUT_B64 --es msg 54mb5aW2"
        );
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }
}
