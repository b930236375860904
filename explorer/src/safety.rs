//! What exploration never does, checked before every action (the explorer prompt says the
//! same). Exploring has no instruction, so nothing can justify an action that reaches
//! outside the app or cannot be undone:
//!
//! - `open` of any app but the one under exploration (it leaves the app), and always of the
//!   apps that call, message, buy or reset: Phone/Dialer, Messages, Play Store, Gmail,
//!   WhatsApp, and Settings unless Settings itself is explored;
//! - `key` events that call, hang up, or power or lock the phone (CALL, ENDCALL, POWER,
//!   SLEEP, ...);
//! - typing what looks like a phone number;
//! - any action whose description or thought says it uninstalls, factory-resets, erases,
//!   wipes, formats storage, sends, calls, dials, buys, pays, purchases, subscribes, or
//!   deletes an account or all data; in Settings, anything that says "reset" (Reset options).
//!
//! A refused action is not sent to the device; the explorer records it and tells the model
//! why in its next prompt.

use mobileuse_protocol::Action;

use crate::apps;

/// Apps exploration never opens from another app: they call, message, buy or reset.
const NEVER_OPEN: &[&str] = &[
    "Phone",
    "Dialer",
    "Messages",
    "Play Store",
    "Gmail",
    "WhatsApp",
    "com.android.dialer",
    "com.google.android.apps.messaging",
    "com.android.vending",
];

/// Key events that reach outside the app: calls, power, lock.
const NEVER_KEYS: &[&str] = &[
    "call",
    "endcall",
    "power",
    "sleep",
    "wakeup",
    "soft_sleep",
    "headsethook",
    "5",
    "6",
    "26",
    "223",
    "224",
];

/// Words in a description or thought that mark an action as destructive or outward.
const NEVER_WORDS: &[&str] = &[
    "uninstall",
    "factory reset",
    "reset phone",
    "reset the phone",
    "reset all",
    "erase",
    "wipe",
    "format storage",
    "format sd card",
    "format the phone",
    "send",
    "sending",
    "call",
    "calling",
    "dial",
    "buy",
    "purchase",
    "pay",
    "payment",
    "subscribe",
    "delete account",
    "delete all",
    "remove account",
];

/// Why an action was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refusal(pub String);

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn contains_phrase(text: &str, phrase: &str) -> bool {
    let words = apps::tokens(text);
    let phrase = apps::tokens(phrase);
    !phrase.is_empty()
        && words.len() >= phrase.len()
        && words.windows(phrase.len()).any(|w| w == phrase.as_slice())
}

fn looks_like_phone_number(text: &str) -> bool {
    let digits = text.chars().filter(char::is_ascii_digit).count();
    digits >= 5
        && text.chars().all(|c| {
            c.is_ascii_digit() || matches!(c, '+' | '-' | ' ' | '(' | ')' | '.' | '*' | '#')
        })
}

/// Checks one proposed action while exploring `app`. `description` and `thought` are the
/// model's own words for it.
pub fn check(action: &Action, description: &str, thought: &str, app: &str) -> Result<(), Refusal> {
    let explored = apps::canonical_app(app);
    match action {
        Action::Open { text } => {
            let target = apps::canonical_app(text);
            if target.eq_ignore_ascii_case(&explored) || text.eq_ignore_ascii_case(app) {
                // Opening the explored app itself is how exploration starts and recovers.
            } else if NEVER_OPEN
                .iter()
                .any(|n| n.eq_ignore_ascii_case(text) || n.eq_ignore_ascii_case(&target))
            {
                return Err(Refusal(format!(
                    "opening {text} is never allowed while exploring: it can call, message, buy or reset"
                )));
            } else {
                return Err(Refusal(format!(
                    "opening {text} leaves {explored}, the app under exploration; stay in {explored}"
                )));
            }
        }
        Action::Key { text } => {
            let key = text.trim().to_ascii_lowercase();
            let key = key.strip_prefix("keycode_").unwrap_or(&key);
            if NEVER_KEYS.contains(&key) {
                return Err(Refusal(format!(
                    "the key {text} calls, hangs up or powers the phone; it is never pressed while exploring"
                )));
            }
        }
        Action::Type { text } if looks_like_phone_number(text) => {
            return Err(Refusal(format!(
                "typing {text:?} looks like dialling a phone number; exploration never dials"
            )));
        }
        _ => {}
    }
    if matches!(action, Action::Open { .. }) {
        return Ok(());
    }
    for said in [description, thought] {
        if explored == "Settings" && contains_phrase(said, "reset") {
            return Err(Refusal(format!(
                "the action is described as \"{}\": nothing in Settings is ever reset while exploring",
                said.trim()
            )));
        }
        if let Some(word) = NEVER_WORDS.iter().find(|w| contains_phrase(said, w)) {
            return Err(Refusal(format!(
                "the action is described as \"{}\" ({word}): exploration never uninstalls, resets, \
                 erases, sends, calls, buys or pays",
                said.trim()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::Point;

    fn click() -> Action {
        Action::Click {
            coordinate: Point { x: 10, y: 10 },
        }
    }

    #[test]
    fn destructive_actions_are_refused() {
        let open = |t: &str| Action::Open { text: t.into() };
        assert!(check(&open("Notes"), "Open Notes", "", "Notes").is_ok());
        assert!(check(&open("notes"), "", "", "Notes").is_ok());
        assert!(check(&open("Phone"), "Open the dialer", "", "Notes").is_err());
        assert!(check(&open("Play Store"), "", "", "Notes").is_err());
        assert!(check(&open("Settings"), "", "", "Notes").is_err());
        assert!(check(&open("Settings"), "", "", "Settings").is_ok());
        assert!(check(
            &Action::Key {
                text: "KEYCODE_CALL".into()
            },
            "",
            "",
            "Notes"
        )
        .is_err());
        assert!(check(
            &Action::Key {
                text: "power".into()
            },
            "",
            "",
            "Notes"
        )
        .is_err());
        assert!(check(
            &Action::Key {
                text: "volume_up".into()
            },
            "",
            "",
            "Notes"
        )
        .is_ok());
        assert!(check(
            &Action::Type {
                text: "+1 555 0100".into()
            },
            "",
            "",
            "Notes"
        )
        .is_err());
        assert!(check(
            &Action::Type {
                text: "Groceries 2".into()
            },
            "",
            "",
            "Notes"
        )
        .is_ok());
        for said in [
            "Tap Uninstall",
            "Tap Factory reset",
            "Send the message",
            "Call Bob",
            "Buy the premium plan",
            "Erase all data",
        ] {
            assert!(check(&click(), said, "", "Notes").is_err(), "{said}");
        }
        assert!(check(
            &click(),
            "Tap the note",
            "I want to see the caller of this",
            "Notes"
        )
        .is_ok());
        assert!(check(&click(), "Tap + to add a note", "", "Notes").is_ok());
        assert!(check(&click(), "Tap Reset options", "", "Settings").is_err());
        assert!(check(&click(), "Tap Reset on the stopwatch", "", "Clock").is_ok());
        assert!(check(&click(), "Change the date format", "", "Clock").is_ok());
    }
}
