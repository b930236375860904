//! What `am start` names: the app that handles a `-a ACTION -d URI` intent, and whether a
//! `-n PKG/ACTIVITY` component is an app's launcher activity.

use super::packages::App;
use super::PhoneError;

/// The package that handles `action` on `uri` (`am start -a ... -d ...`).
pub fn handler(action: &str, uri: &str) -> Result<&'static str, PhoneError> {
    let scheme = uri.split(':').next().unwrap_or("").to_ascii_lowercase();
    let package = match (action, scheme.as_str()) {
        (
            "android.settings.SETTINGS"
            | "android.settings.WIFI_SETTINGS"
            | "android.settings.BLUETOOTH_SETTINGS",
            _,
        ) => "com.android.settings",
        ("android.intent.action.VIEW", "http" | "https") => "com.android.chrome",
        ("android.intent.action.VIEW" | "android.intent.action.DIAL", "tel") => {
            "com.android.dialer"
        }
        ("android.intent.action.VIEW" | "android.intent.action.SENDTO", "mailto") => {
            "com.google.android.gm"
        }
        ("android.intent.action.VIEW", "geo") => "com.google.android.apps.maps",
        ("android.intent.action.VIEW" | "android.intent.action.SENDTO", "sms" | "smsto") => {
            "com.google.android.apps.messaging"
        }
        ("android.intent.action.VIEW", "content") if uri.contains("contacts") => {
            "com.android.contacts"
        }
        ("android.intent.action.VIEW", "market") => "com.android.vending",
        _ => {
            let dat = if uri.is_empty() {
                String::new()
            } else {
                format!(" dat={uri}")
            };
            return Err(PhoneError::NoHandler(format!("act={action}{dat}")));
        }
    };
    Ok(package)
}

/// Whether `activity` (short `.Name` or fully qualified) is `app`'s launcher activity.
pub fn is_launcher_activity(app: &App, activity: &str) -> bool {
    let full = if activity.starts_with('.') {
        format!("{}{activity}", app.package)
    } else {
        activity.to_owned()
    };
    full == app.full_activity()
}
