//! Turning the text of a `type` action into device commands.
//!
//! ASCII text goes through `input text`, whose argument passes through the device's
//! `sh -c`: every character is kept literal by single-quoting the whole argument (a `'`
//! becomes `'\''`), and spaces become `%s`, which `input` turns back into spaces. Because
//! `input` rewrites *every* `%s`, a literal `%s` in the text is typed in two pieces. Newlines
//! and tabs are sent as Enter and Tab key events. Anything outside printable ASCII goes
//! through the ADB keyboard's base64 broadcast instead.
//!
//! A long text is split, never refused: every shell command line is at most
//! [`MAX_COMMAND_BYTES`], so one adb request always carries it. Pieces are cut from the text
//! before it is escaped (each piece is escaped on its own), so a cut never falls inside an
//! escape sequence, and only between characters, never inside one's UTF-8 bytes.

use base64::Engine as _;

/// The ADB keyboard input method.
pub const ADB_KEYBOARD_IME: &str = "com.android.adbkeyboard/.AdbIME";

/// What to tell a user whose phone lacks the ADB keyboard.
pub const ADB_KEYBOARD_HELP: &str = "install ADBKeyboard on the phone: download ADBKeyboard.apk from \
     https://github.com/senzhk/ADBKeyBoard/releases and run `adb -s SERIAL install ADBKeyboard.apk` \
     (the bridge enables it for each non-ASCII text and then restores your keyboard)";

/// The longest shell command line sent in one adb request. Older adbd accepts 4096-byte
/// packets, and the `shell,v2,raw:` service name with its NUL must fit in one; the adb
/// server's own request limit (65535 bytes) is far above.
pub const MAX_COMMAND_BYTES: usize = 4000;

const INPUT_TEXT: &str = "input text ";
const BROADCAST_B64: &str = "am broadcast -a ADB_INPUT_B64 --es msg ";

/// Quotes `word` for `sh -c` so that every character stays literal: the whole word in single
/// quotes, a `'` as `'\''`. Kept rather than `shlex::try_quote`: shlex picks its quoting per
/// word (bare, single or double quotes), so an escaped piece's length cannot be counted one
/// character at a time as [`escaped_len`] must to cut a long text within
/// [`MAX_COMMAND_BYTES`]; and it refuses a NUL instead of quoting it.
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

/// How many bytes `c` takes in an `input text` argument once escaped: a space is `%s`, a
/// `'` is `'\''`.
fn escaped_len(c: char) -> usize {
    match c {
        ' ' => 2,
        '\'' => 4,
        c => c.len_utf8(),
    }
}

/// Shell commands that type ASCII `text` with `input text` and key events, each at most
/// `max_bytes` long (at least 32).
fn input_text_commands_within(text: &str, max_bytes: usize) -> Vec<String> {
    // `input text '` + `'`.
    let budget = max_bytes.max(32) - INPUT_TEXT.len() - 2;
    let mut commands = Vec::new();
    let mut chunk = String::new();
    let mut chunk_len = 0;
    let flush = |chunk: &mut String, chunk_len: &mut usize, commands: &mut Vec<String>| {
        if !chunk.is_empty() {
            let escaped = chunk.replace(' ', "%s");
            commands.push(format!("{INPUT_TEXT}{}", shell_quote(&escaped)));
            chunk.clear();
            *chunk_len = 0;
        }
    };
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\n' => {
                flush(&mut chunk, &mut chunk_len, &mut commands);
                commands.push("input keyevent 66".to_owned());
            }
            '\t' => {
                flush(&mut chunk, &mut chunk_len, &mut commands);
                commands.push("input keyevent 61".to_owned());
            }
            c => {
                if chunk_len + escaped_len(c) > budget {
                    flush(&mut chunk, &mut chunk_len, &mut commands);
                }
                chunk.push(c);
                chunk_len += escaped_len(c);
                if c == '%' && chars.peek() == Some(&'s') {
                    // `input` would read `%s` as a space: end the chunk after the `%`.
                    flush(&mut chunk, &mut chunk_len, &mut commands);
                }
            }
        }
    }
    flush(&mut chunk, &mut chunk_len, &mut commands);
    commands
}

/// Shell commands that type ASCII `text` with `input text` and key events, one per piece.
pub fn input_text_commands(text: &str) -> Vec<String> {
    input_text_commands_within(text, MAX_COMMAND_BYTES)
}

/// Joins `commands` with `&&` into as few shell command lines as fit in `max_bytes` each.
fn join_within(commands: Vec<String>, max_bytes: usize) -> Vec<String> {
    const AND: &str = " && ";
    let mut lines: Vec<String> = Vec::new();
    for command in commands {
        match lines.last_mut() {
            Some(line) if line.len() + AND.len() + command.len() <= max_bytes => {
                line.push_str(AND);
                line.push_str(&command);
            }
            _ => lines.push(command),
        }
    }
    lines
}

/// The shell command lines, one adb request each, that type ASCII `text`: its `input text`
/// pieces and key events joined with `&&` while a line stays within [`MAX_COMMAND_BYTES`].
pub fn input_text_lines(text: &str) -> Vec<String> {
    join_within(input_text_commands(text), MAX_COMMAND_BYTES)
}

/// `am broadcast` that makes the ADB keyboard type `text` (any Unicode).
pub fn adb_keyboard_broadcast(text: &str) -> String {
    let b64 = base64::engine::general_purpose::STANDARD.encode(text.as_bytes());
    format!("{BROADCAST_B64}{b64}")
}

/// The ADB keyboard broadcasts that type `text`, each at most `max_bytes` long (at least 64):
/// the text is cut between characters so that each piece's base64 fits.
fn adb_keyboard_broadcasts_within(text: &str, max_bytes: usize) -> Vec<String> {
    // base64 turns every 3 bytes into 4 characters.
    let piece_bytes = (max_bytes.max(64) - BROADCAST_B64.len()) / 4 * 3;
    let mut broadcasts = Vec::new();
    let mut start = 0;
    let mut end = 0;
    for (at, c) in text.char_indices() {
        if at + c.len_utf8() - start > piece_bytes {
            broadcasts.push(adb_keyboard_broadcast(&text[start..end]));
            start = at;
        }
        end = at + c.len_utf8();
    }
    if end > start {
        broadcasts.push(adb_keyboard_broadcast(&text[start..end]));
    }
    broadcasts
}

/// The ADB keyboard broadcasts, one adb request each, that type `text` (any Unicode).
pub fn adb_keyboard_broadcasts(text: &str) -> Vec<String> {
    adb_keyboard_broadcasts_within(text, MAX_COMMAND_BYTES)
}

/// How many adb requests typing `text` takes.
pub fn request_count(text: &str) -> usize {
    if is_plain_ascii(text) {
        input_text_lines(text).len()
    } else {
        adb_keyboard_broadcasts(text).len()
    }
}

/// Undoes [`shell_quote`] and `%s`, as the device's shell and `input` do; for tests. Panics
/// when a quote is left open (the shell would wait for more).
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
    assert!(!quoted, "a quote is left open: {command}");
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
    fn shell_quote_keeps_every_character_literal() {
        for word in [
            "",
            "'",
            "it's",
            "''",
            "a\nb",
            "tab\there",
            "café 牛奶 😀",
            "$HOME ${PATH}",
            "`id` $(id)",
            "back\\slash \"quoted\"",
            "; | & < > * ? ~ # !",
        ] {
            let quoted = shell_quote(word);
            assert!(
                quoted.starts_with('\'') && quoted.ends_with('\''),
                "{quoted}"
            );
            assert_eq!(device_view(&quoted), word);
        }
        assert_eq!(shell_quote(""), "''");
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

    /// What the phone ends up with after running `lines` (one adb request each).
    fn typed(lines: &[String]) -> String {
        let mut out = String::new();
        for line in lines {
            // Escaped arguments hold no spaces, so ` && ` only ever joins commands.
            for command in line.split(" && ") {
                match command {
                    "input keyevent 66" => out.push('\n'),
                    "input keyevent 61" => out.push('\t'),
                    c => {
                        assert!(c.starts_with("input text '"), "{c}");
                        out.push_str(&device_view(c));
                    }
                }
            }
        }
        out
    }

    fn broadcast_text(broadcasts: &[String]) -> String {
        broadcasts
            .iter()
            .map(|b| {
                let b64 = b.strip_prefix(BROADCAST_B64).expect("a B64 broadcast");
                let bytes = base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .expect("base64");
                // Each piece alone is valid UTF-8: no cut fell inside a character.
                String::from_utf8(bytes).expect("a piece cut inside a character")
            })
            .collect()
    }

    #[test]
    fn a_long_text_is_split_into_requests_that_each_fit() {
        let sentence = "Buy 2 'fresh' loaves & milk at 100%sure $5; \"quick\"\n\ttab ";
        let text = sentence.repeat(3000 / sentence.len() + 1);
        assert!(text.len() > 3000);
        let lines = input_text_lines(&text);
        assert!(lines.len() > 1, "3,000 characters need several requests");
        for line in &lines {
            assert!(line.len() <= MAX_COMMAND_BYTES, "{} bytes", line.len());
        }
        assert_eq!(typed(&lines), text);
        // A short text stays one request, as before.
        assert_eq!(
            input_text_lines("milk and eggs"),
            vec!["input text 'milk%sand%seggs'"]
        );
    }

    #[test]
    fn cuts_never_fall_inside_an_escape() {
        // Tiny budgets put a cut at every possible place next to `'`, ` ` and `%s`.
        let text = "a' b''  c%s%%s '%' s 'x y' %s% s end%";
        for max in 32..80 {
            let commands = input_text_commands_within(text, max);
            for c in &commands {
                assert!(c.len() <= max, "{c:?} is over {max}");
            }
            assert_eq!(typed(&join_within(commands, max)), text, "budget {max}");
        }
    }

    #[test]
    fn non_ascii_is_split_between_characters() {
        let text = "牛奶和鸡蛋 café 😀👍🏽 ".repeat(400);
        let broadcasts = adb_keyboard_broadcasts(&text);
        assert!(broadcasts.len() > 1);
        for b in &broadcasts {
            assert!(b.len() <= MAX_COMMAND_BYTES, "{} bytes", b.len());
        }
        assert_eq!(broadcast_text(&broadcasts), text);
        let start: String = text.chars().take(100).collect();
        for max in 64..90 {
            let broadcasts = adb_keyboard_broadcasts_within(&start, max);
            assert!(broadcasts.iter().all(|b| b.len() <= max));
            assert_eq!(broadcast_text(&broadcasts), start, "budget {max}");
        }
        assert_eq!(
            adb_keyboard_broadcasts("牛奶"),
            vec![adb_keyboard_broadcast("牛奶")]
        );
    }

    proptest::proptest! {
        #[test]
        fn any_ascii_text_round_trips_within_any_budget(
            text in "[ -~\n\t]{0,300}",
            max in 32usize..200,
        ) {
            let commands = input_text_commands_within(&text, max);
            proptest::prop_assert!(commands.iter().all(|c| c.len() <= max));
            proptest::prop_assert_eq!(typed(&join_within(commands, max)), text);
        }

        #[test]
        fn any_text_round_trips_through_broadcasts(text in "\\PC{0,200}", max in 64usize..200) {
            let broadcasts = adb_keyboard_broadcasts_within(&text, max);
            proptest::prop_assert!(broadcasts.iter().all(|b| b.len() <= max));
            proptest::prop_assert_eq!(broadcast_text(&broadcasts), text);
        }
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
