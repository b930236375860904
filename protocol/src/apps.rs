//! The one table of well-known apps: the label a model or a user calls each by, the packages
//! it ships as, the names it also goes by, and the words in an instruction that imply it.
//!
//! The device bridge reads it to label installed packages and to resolve an `open` action
//! ("browser" -> `com.android.chrome`); the explorer reads it to tell which app an
//! instruction is about ("set an alarm" -> Clock). Add an app here and both learn it.

/// One well-known app.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KnownApp {
    /// What the launcher shows and the model is told to say ("Clock").
    pub label: &'static str,
    /// The packages it ships as on common phones (and on the simulated phone).
    pub packages: &'static [&'static str],
    /// Other names for the app itself ("browser" for Chrome), matched against a whole name.
    pub aliases: &'static [&'static str],
    /// Words and phrases in an instruction that imply the app ("alarm", "wake me"), matched
    /// on whole words; a plural `s` is stripped on both sides first.
    pub keywords: &'static [&'static str],
}

const fn app(
    label: &'static str,
    packages: &'static [&'static str],
    aliases: &'static [&'static str],
    keywords: &'static [&'static str],
) -> KnownApp {
    KnownApp {
        label,
        packages,
        aliases,
        keywords,
    }
}

/// Every well-known app. The order is the order the explorer considers apps in.
#[rustfmt::skip]
pub const KNOWN_APPS: &[KnownApp] = &[
    app("Clock", &["com.android.deskclock", "com.google.android.deskclock"],
        &["alarm", "alarms", "timer", "stopwatch", "desk clock"],
        &["clock", "alarm", "timer", "stopwatch", "wake me", "bedtime", "deskclock"]),
    app("Notes", &["com.simphone.notes"], &["note", "notepad", "memo"],
        &["note", "notes", "memo", "jot", "notepad"]),
    app("Settings", &["com.android.settings"], &["system settings", "preferences"],
        &["setting", "wifi", "wi fi", "bluetooth", "airplane", "flight mode", "brightness",
          "dark mode", "display"]),
    app("Contacts", &["com.android.contacts", "com.google.android.contacts"],
        &["people", "address book", "phonebook", "google contacts"],
        &["contact", "address book", "people"]),
    app("Calendar", &["com.google.android.calendar", "com.android.calendar"],
        &["google calendar", "agenda"],
        &["calendar", "event", "meeting", "appointment", "schedule"]),
    app("Calculator", &["com.android.calculator2", "com.google.android.calculator"], &["calc"],
        &["calculator", "calculate", "multiply", "divide", "sum of", "square root", "percent"]),
    app("Chrome", &["com.android.chrome"],
        &["google chrome", "browser", "web browser", "internet"],
        &["chrome", "browser", "website", "web page", "url", "bookmark"]),
    app("Gmail", &["com.google.android.gm"], &["email", "mail", "google mail"],
        &["gmail", "email", "e mail", "inbox", "mail"]),
    app("Maps", &["com.google.android.apps.maps"], &["google maps", "navigation"],
        &["map", "direction", "navigate", "route to"]),
    app("Camera", &["com.android.camera2", "com.google.android.GoogleCamera"], &["take photo"],
        &["camera", "selfie", "take a photo", "take a picture"]),
    app("Photos", &["com.google.android.apps.photos"], &["google photos", "gallery", "pictures"],
        &["photo", "gallery", "album"]),
    app("Messages", &["com.google.android.apps.messaging", "com.android.messaging"],
        &["sms", "text messages", "messaging", "google messages"],
        &["sms", "text message", "messages"]),
    app("Phone", &["com.android.dialer", "com.google.android.dialer"],
        &["dialer", "call", "phone app"],
        &["dial", "dialer", "phone call"]),
    app("Spotify", &["com.spotify.music"], &["music"],
        &["spotify", "song", "playlist", "music"]),
    app("YouTube", &["com.google.android.youtube"], &["you tube", "videos"],
        &["youtube", "video"]),
    app("Files", &["com.google.android.documentsui", "com.google.android.apps.nbu.files"],
        &["file manager", "files by google", "downloads"],
        &["file manager", "files", "download", "folder"]),
    app("Drive", &["com.google.android.apps.docs"], &["google drive"], &["drive"]),
    app("WhatsApp", &["com.whatsapp"], &["whats app"], &["whatsapp"]),
    app("Play Store", &["com.android.vending"], &["google play", "play", "app store", "store"],
        &["play store", "playstore"]),
    app("Gallery", &["com.android.gallery3d"], &["photos", "pictures"], &[]),
    app("Keep Notes", &["com.google.android.keep"], &["keep", "google keep", "notes"], &[]),
    app("Tasks", &["com.google.android.apps.tasks", "org.tasks"],
        &["google tasks", "to do", "todo"], &[]),
    app("Google", &["com.google.android.googlequicksearchbox"], &["google search", "search"], &[]),
    app("Recorder", &["com.google.android.apps.recorder"],
        &["voice recorder", "audio recorder"], &[]),
    app("Sound Recorder", &["com.android.soundrecorder"], &["recorder", "voice recorder"], &[]),
    app("Telegram", &["org.telegram.messenger"], &[], &[]),
    app("Facebook", &["com.facebook.katana"], &["fb"], &[]),
    app("Instagram", &["com.instagram.android"], &["insta"], &[]),
    app("X", &["com.twitter.android"], &["twitter"], &[]),
    app("WeChat", &["com.tencent.mm"], &["weixin", "微信"], &[]),
    app("Alipay", &["com.eg.android.AlipayGphone"], &["支付宝"], &[]),
    app("Pixel Launcher", &["com.android.launcher3"], &["launcher", "home screen"], &[]),
    app("Firefox", &["org.mozilla.firefox"], &["browser"], &[]),
    app("OsmAnd", &["net.osmand"], &["maps", "offline maps"], &[]),
    app("Simple Gallery Pro", &["com.simplemobiletools.gallery.pro"], &["gallery"], &[]),
    app("Broccoli", &["com.flauschcode.broccoli"], &["recipes", "recipe app"], &[]),
    app("Pro Expense", &["com.arduia.expense"], &["expense", "expenses"], &[]),
    app("Markor", &["net.gsantner.markor"], &["markdown", "notes"], &[]),
    app("Retro Music", &["code.name.monkey.retromusic"], &["music player", "music"], &[]),
    app("Simple Calendar Pro", &["com.simplemobiletools.calendar.pro"], &["calendar"], &[]),
    app("Simple SMS Messenger", &["com.simplemobiletools.smsmessenger"], &["sms"], &[]),
    app("Audio Recorder", &["com.dimowner.audiorecorder"], &["recorder"], &[]),
];

/// The well-known app a package belongs to.
pub fn by_package(package: &str) -> Option<&'static KnownApp> {
    KNOWN_APPS.iter().find(|a| a.packages.contains(&package))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_package_belongs_to_one_app_and_labels_are_unique() {
        let mut packages: Vec<&str> = KNOWN_APPS
            .iter()
            .flat_map(|a| a.packages.iter().copied())
            .collect();
        let all = packages.len();
        packages.sort_unstable();
        packages.dedup();
        assert_eq!(packages.len(), all, "a package is listed twice");
        let mut labels: Vec<&str> = KNOWN_APPS.iter().map(|a| a.label).collect();
        labels.sort_unstable();
        labels.dedup();
        assert_eq!(labels.len(), KNOWN_APPS.len(), "a label is listed twice");
        assert_eq!(by_package("org.tasks").map(|a| a.label), Some("Tasks"));
        assert_eq!(by_package("com.example.unknown"), None);
    }
}
