//! Reading the reflectors' labelled replies (`Verdict: ...` then `Error:`/`Advice:`/`Reason:`),
//! robust to Markdown, case, spaces for underscores and stray punctuation. A reply whose
//! verdict cannot be read is never an error: it becomes `uncertain` with the raw text noted.

use mobileuse_model::labelled_field;
use mobileuse_protocol::{ActionVerdict, GlobalVerdict, TrajectoryVerdict};

/// How much of an unreadable reply is kept in the record.
const RAW_CHARS: usize = 300;

/// `wrong page`, `**Wrong-Page**.` -> `wrong_page`.
fn normalise(s: &str) -> String {
    let mut out = String::new();
    for c in s.trim().chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if (c == ' ' || c == '_' || c == '-') && !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_owned()
}

/// The first of `options` (checked in order, so `not_done` before `done`) that the verdict
/// field starts with; `None` when there is no field or it names none of them.
fn pick<T: Copy>(text: &str, options: &[(&str, T)]) -> Option<T> {
    let field = normalise(&labelled_field(text, "Verdict")?);
    options
        .iter()
        .find(|(name, _)| field.starts_with(name))
        .map(|(_, v)| *v)
}

/// The raw reply, shortened, for records of unreadable replies.
pub fn raw(text: &str) -> String {
    let t = text.trim();
    match t.char_indices().nth(RAW_CHARS) {
        Some((i, _)) => format!("{}...", &t[..i]),
        None => t.to_owned(),
    }
}

/// A free-text field; `none`, `n/a` and empty count as absent.
pub fn field(text: &str, label: &str) -> Option<String> {
    let value = labelled_field(text, label)?;
    let v = value.trim();
    let n = normalise(v);
    if n.is_empty() || n == "none" || n == "n_a" || n == "no_error" {
        None
    } else {
        Some(v.to_owned())
    }
}

/// The action reflector's verdict and error.
pub fn action(text: &str) -> (ActionVerdict, Option<String>) {
    let verdict = pick(
        text,
        &[
            ("success", ActionVerdict::Success),
            ("wrong_page", ActionVerdict::WrongPage),
            ("wrongpage", ActionVerdict::WrongPage),
            ("no_change", ActionVerdict::NoChange),
            ("nochange", ActionVerdict::NoChange),
            ("uncertain", ActionVerdict::Uncertain),
        ],
    );
    match verdict {
        Some(v) => {
            let error = field(text, "Error");
            (
                v,
                if v == ActionVerdict::Success {
                    None
                } else {
                    error
                },
            )
        }
        None => (
            ActionVerdict::Uncertain,
            Some(format!(
                "the action check's reply could not be read: {}",
                raw(text)
            )),
        ),
    }
}

/// The trajectory reflector's verdict and advice. There is no `uncertain` here: an unreadable
/// reply counts as on track (nothing to change), with the raw text as the advice.
pub fn trajectory(text: &str) -> (TrajectoryVerdict, String) {
    let verdict = pick(
        text,
        &[
            ("off_track", TrajectoryVerdict::OffTrack),
            ("offtrack", TrajectoryVerdict::OffTrack),
            ("on_track", TrajectoryVerdict::OnTrack),
            ("ontrack", TrajectoryVerdict::OnTrack),
        ],
    );
    match verdict {
        Some(v) => (v, field(text, "Advice").unwrap_or_default()),
        None => (
            TrajectoryVerdict::OnTrack,
            format!(
                "the trajectory review's reply could not be read: {}",
                raw(text)
            ),
        ),
    }
}

/// The global reflector's verdict and reason.
pub fn global(text: &str) -> (GlobalVerdict, String) {
    let verdict = pick(
        text,
        &[
            ("not_done", GlobalVerdict::NotDone),
            ("notdone", GlobalVerdict::NotDone),
            ("done", GlobalVerdict::Done),
            ("uncertain", GlobalVerdict::Uncertain),
        ],
    );
    match verdict {
        Some(v) => (v, field(text, "Reason").unwrap_or_default()),
        None => (
            GlobalVerdict::Uncertain,
            format!("the final check's reply could not be read: {}", raw(text)),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn action_verdicts_in_many_spellings() {
        assert_eq!(
            action("Verdict: success\nError: none"),
            (ActionVerdict::Success, None)
        );
        let (v, e) = action("**Verdict:** Wrong page.\n**Error:** The title now reads UntitledGroceries; clear it first.");
        assert_eq!(v, ActionVerdict::WrongPage);
        assert_eq!(
            e.as_deref(),
            Some("The title now reads UntitledGroceries; clear it first.")
        );
        assert_eq!(
            action("verdict: NO-CHANGE\nerror: tap missed").0,
            ActionVerdict::NoChange
        );
        assert_eq!(action("Verdict: `uncertain`").0, ActionVerdict::Uncertain);
    }

    #[test]
    fn an_unreadable_reply_is_uncertain_with_the_raw_text() {
        let (v, e) = action("I think it went fine?");
        assert_eq!(v, ActionVerdict::Uncertain);
        assert!(e.unwrap().contains("I think it went fine?"));
        let (g, reason) = global("");
        assert_eq!(g, GlobalVerdict::Uncertain);
        assert!(reason.contains("could not be read"));
    }

    #[test]
    fn not_done_is_not_done() {
        assert_eq!(
            global("Verdict: not done\nReason: the body is empty"),
            (GlobalVerdict::NotDone, "the body is empty".to_owned())
        );
        assert_eq!(
            global("Verdict: done\nReason: saved").0,
            GlobalVerdict::Done
        );
    }

    #[test]
    fn trajectory_verdicts() {
        assert_eq!(
            trajectory("Verdict: off_track\nAdvice: stop tapping the banner"),
            (
                TrajectoryVerdict::OffTrack,
                "stop tapping the banner".to_owned()
            )
        );
        assert_eq!(trajectory("Verdict: On Track\nAdvice: none").1, "");
        assert_eq!(trajectory("hmm").0, TrajectoryVerdict::OnTrack);
    }

    #[test]
    fn long_raw_text_is_shortened() {
        let long = "x".repeat(1000);
        assert!(raw(&long).len() < 400);
    }
}
