//! Resolving what a model calls an app ("Clock", "contacts", "Google Chrome") to an
//! installed package.
//!
//! Android's shell cannot print launcher labels, so each installed launchable package gets a
//! label from a table of common apps, or else one derived from its package name
//! (`com.simphone.notes` -> "Notes"). [`resolve`] then tries, in order: the package name
//! itself, an exact label, the common-app aliases ("browser" -> Chrome), a label or package
//! word that contains the name, and a fuzzy match by edit distance. When nothing is close
//! enough it fails with the closest labels, so the model can try again.

use mobileuse_protocol::apps::{self, KNOWN_APPS};
use mobileuse_protocol::AppInfo;

/// Package-name words that say nothing about the app.
const FILLER_WORDS: &[&str] = &[
    "com", "org", "net", "android", "google", "apps", "app", "mobile", "main", "pro", "free",
    "client", "lite",
];

/// The label of an installed package: from the common table, else from its package name.
pub fn label_for(package: &str) -> String {
    if let Some(known) = apps::by_package(package) {
        return known.label.to_owned();
    }
    let word = package
        .rsplit('.')
        .find(|w| !FILLER_WORDS.contains(&w.to_ascii_lowercase().as_str()))
        .unwrap_or(package);
    let mut chars = word.chars();
    match chars.next() {
        Some(first) => first.to_uppercase().chain(chars).collect(),
        None => package.to_owned(),
    }
}

/// Lower case letters and digits only ("Google Chrome" -> "googlechrome").
pub fn normalize(text: &str) -> String {
    text.chars()
        .filter(|c| c.is_alphanumeric())
        .flat_map(char::to_lowercase)
        .collect()
}

/// Similarity in 0..=1 (1 is equal): one minus the Levenshtein distance over characters,
/// divided by the longer length.
fn similarity(a: &str, b: &str) -> f64 {
    strsim::normalized_levenshtein(a, b)
}

/// Why no app was found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ResolveError {
    #[error("no installed app matches {name:?}; the closest are {closest}. Use one of those labels or a package name")]
    NoMatch { name: String, closest: String },
    #[error("the phone lists no launchable apps; is it fully booted?")]
    NoApps,
}

/// How close a fuzzy match must be.
const MIN_SIMILARITY: f64 = 0.7;

/// Finds the app the user means among `apps` (launchable ones first).
pub fn resolve<'a>(apps: &'a [AppInfo], name: &str) -> Result<&'a AppInfo, ResolveError> {
    let launchable: Vec<&AppInfo> = apps
        .iter()
        .filter(|a| a.launch_activity.is_some())
        .collect();
    if launchable.is_empty() {
        return Err(ResolveError::NoApps);
    }
    let wanted = normalize(name);
    let trimmed = name.trim();
    // 1. A package name.
    if let Some(app) = apps.iter().find(|a| a.package == trimmed) {
        return Ok(app);
    }
    let label = |a: &AppInfo| a.label.clone().unwrap_or_else(|| label_for(&a.package));
    // 2. An exact label.
    if let Some(app) = launchable.iter().find(|a| normalize(&label(a)) == wanted) {
        return Ok(app);
    }
    // 3. An alias of a common app that is installed.
    for known in KNOWN_APPS {
        if known.aliases.iter().any(|alias| normalize(alias) == wanted) {
            if let Some(app) = launchable
                .iter()
                .find(|a| known.packages.contains(&a.package.as_str()))
            {
                return Ok(app);
            }
        }
    }
    // 4. A label that contains the name, or the name contains the label ("Google Chrome"),
    //    or the last package word equals the name.
    if wanted.len() >= 3 {
        let mut hits: Vec<&&AppInfo> = launchable
            .iter()
            .filter(|a| {
                let l = normalize(&label(a));
                let tail = a
                    .package
                    .rsplit('.')
                    .next()
                    .map(normalize)
                    .unwrap_or_default();
                (l.len() >= 3 && (l.contains(&wanted) || wanted.contains(&l))) || tail == wanted
            })
            .collect();
        hits.sort_by_key(|a| normalize(&label(a)).len().abs_diff(wanted.len()));
        if let Some(app) = hits.first() {
            return Ok(app);
        }
    }
    // 5. Fuzzy, over labels and aliases.
    let mut scored: Vec<(f64, &AppInfo)> = launchable
        .iter()
        .map(|a| {
            let mut best = similarity(&wanted, &normalize(&label(a)));
            if let Some(known) = apps::by_package(&a.package) {
                for alias in known.aliases {
                    best = best.max(similarity(&wanted, &normalize(alias)));
                }
            }
            (best, *a)
        })
        .collect();
    scored.sort_by(|x, y| y.0.total_cmp(&x.0));
    match scored.first() {
        Some((score, app)) if *score >= MIN_SIMILARITY => Ok(app),
        _ => Err(ResolveError::NoMatch {
            name: name.to_owned(),
            closest: scored
                .iter()
                .take(3)
                .map(|(_, a)| format!("{:?} ({})", label(a), a.package))
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn app(package: &str) -> AppInfo {
        AppInfo {
            package: package.to_owned(),
            label: Some(label_for(package)),
            launch_activity: Some(".Main".to_owned()),
        }
    }

    fn phone() -> Vec<AppInfo> {
        let mut apps: Vec<AppInfo> = [
            "com.android.chrome",
            "com.android.settings",
            "com.android.contacts",
            "com.android.deskclock",
            "com.simphone.notes",
            "com.google.android.apps.maps",
            "com.whatsapp",
            "org.example.weatherapp",
        ]
        .into_iter()
        .map(app)
        .collect();
        apps.push(AppInfo {
            package: "com.android.providers.contacts".into(),
            label: None,
            launch_activity: None,
        });
        apps
    }

    #[test]
    fn labels_come_from_the_table_or_the_package() {
        assert_eq!(label_for("com.android.deskclock"), "Clock");
        assert_eq!(label_for("com.simphone.notes"), "Notes");
        assert_eq!(label_for("org.example.weatherapp"), "Weatherapp");
        assert_eq!(label_for("com.foo.android"), "Foo");
    }

    #[test]
    fn resolves_labels_aliases_and_typos() {
        let apps = phone();
        let pkg = |name: &str| resolve(&apps, name).map(|a| a.package.clone());
        assert_eq!(pkg("Clock").unwrap(), "com.android.deskclock");
        assert_eq!(pkg("contacts").unwrap(), "com.android.contacts");
        assert_eq!(pkg("Google Chrome").unwrap(), "com.android.chrome");
        assert_eq!(pkg("browser").unwrap(), "com.android.chrome");
        assert_eq!(pkg("alarm").unwrap(), "com.android.deskclock");
        assert_eq!(pkg("Google Maps").unwrap(), "com.google.android.apps.maps");
        assert_eq!(pkg("Setings").unwrap(), "com.android.settings");
        assert_eq!(pkg("whats app").unwrap(), "com.whatsapp");
        assert_eq!(pkg("com.simphone.notes").unwrap(), "com.simphone.notes");
        assert_eq!(pkg("weather").unwrap(), "org.example.weatherapp");
    }

    #[test]
    fn no_match_names_the_closest() {
        let apps = phone();
        let err = resolve(&apps, "Spreadsheet Pro").unwrap_err();
        let text = err.to_string();
        assert!(text.contains("closest are"), "{text}");
        assert_eq!(text.matches('(').count(), 3, "{text}");
        assert_eq!(resolve(&[], "x"), Err(ResolveError::NoApps));
    }

    #[test]
    fn similarity_is_over_characters() {
        assert!((similarity("kitten", "sitting") - (1.0 - 3.0 / 7.0)).abs() < 1e-9);
        assert_eq!(similarity("", ""), 1.0);
        assert_eq!(similarity("同", "同"), 1.0);
        assert_eq!(similarity("", "abc"), 0.0);
    }
}
