//! Which app an instruction is about ("alarm" -> Clock, "note" -> Notes, "wifi" -> Settings,
//! ...), from the keywords of `protocol::apps`, and the text normalization the store shares.

use mobileuse_protocol::apps::KNOWN_APPS;

/// The apps an instruction can imply, from the one table of well-known apps: those with
/// keywords. Their label and keywords are matched on whole normalized tokens (a phrase on
/// consecutive tokens), with a plural `s` stripped first, so "alarms" is "alarm". Apps
/// without keywords ("X", "Tasks") are never guessed from ordinary words.
fn implied_apps() -> impl Iterator<Item = (&'static str, &'static [&'static str])> {
    KNOWN_APPS
        .iter()
        .filter(|a| !a.keywords.is_empty())
        .map(|a| (a.label, a.keywords))
}

/// Lowercase alphanumeric tokens of `text` (everything else separates tokens).
pub fn tokens(text: &str) -> Vec<String> {
    text.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|t| !t.is_empty())
        .map(str::to_owned)
        .collect()
}

/// A token with a plural `s` removed ("alarms" -> "alarm", but "bus" stays).
fn singular(token: &str) -> &str {
    if token.len() > 3 && token.ends_with('s') && !token.ends_with("ss") {
        &token[..token.len() - 1]
    } else {
        token
    }
}

/// The canonical name of an app the user or the model named: an alias's app ("alarm" ->
/// "Clock", "notes" -> "Notes"), else the name trimmed as given.
pub fn canonical_app(name: &str) -> String {
    let words: Vec<String> = tokens(name)
        .iter()
        .map(|t| singular(t).to_owned())
        .collect();
    let joined = words.join(" ");
    for (app, aliases) in implied_apps() {
        if tokens(app).join(" ") == joined
            || aliases.iter().any(|a| {
                tokens(a)
                    .iter()
                    .map(|t| singular(t))
                    .collect::<Vec<_>>()
                    .join(" ")
                    == joined
            })
        {
            return app.to_owned();
        }
    }
    name.trim().to_owned()
}

/// The apps an instruction names or implies, in the order their words first appear.
/// `known` (the apps the store holds) are matched by name too, so an app missing from the
/// alias table is still found when the instruction names it.
pub fn apps_in(instruction: &str, known: &[String]) -> Vec<String> {
    let words: Vec<String> = tokens(instruction)
        .iter()
        .map(|t| singular(t).to_owned())
        .collect();
    let mut found: Vec<(usize, String)> = Vec::new();
    let mut consider = |app: &str, phrase: &str| {
        let phrase: Vec<String> = tokens(phrase)
            .iter()
            .map(|t| singular(t).to_owned())
            .collect();
        if phrase.is_empty() || phrase.len() > words.len() {
            return;
        }
        if let Some(at) =
            (0..=words.len() - phrase.len()).find(|&i| words[i..i + phrase.len()] == phrase[..])
        {
            match found.iter_mut().find(|(_, a)| a.eq_ignore_ascii_case(app)) {
                Some(entry) => entry.0 = entry.0.min(at),
                None => found.push((at, app.to_owned())),
            }
        }
    };
    for (app, aliases) in implied_apps() {
        consider(app, app);
        for alias in aliases {
            consider(app, alias);
        }
    }
    for app in known {
        consider(app, app);
    }
    found.sort_by_key(|(at, _)| *at);
    found.into_iter().map(|(_, app)| app).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aliases_imply_apps() {
        assert_eq!(apps_in("Set an alarm for 7:30", &[]), vec!["Clock"]);
        assert_eq!(apps_in("Turn off Wi-Fi", &[]), vec!["Settings"]);
        assert_eq!(
            apps_in("Create a note called Groceries", &[]),
            vec!["Notes"]
        );
        assert_eq!(
            apps_in("Open Frobnicator and add a widget", &["Frobnicator".into()]),
            vec!["Frobnicator"]
        );
        assert!(apps_in("do the thing", &[]).is_empty());
    }

    #[test]
    fn names_are_canonical() {
        assert_eq!(canonical_app("notes"), "Notes");
        assert_eq!(canonical_app("Alarms"), "Clock");
        assert_eq!(canonical_app(" Frobnicator "), "Frobnicator");
    }
}
