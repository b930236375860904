//! The system UI around the apps: the status bar, the navigation bar, the keyboards and the
//! overview of recent apps.

pub mod keyboard;
pub mod navigation_bar;
pub mod recents;
pub mod status_bar;
