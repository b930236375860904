//! The environment of a test's child process: only what it needs, so a developer's
//! `MOBILEUSE_*` variables, journals and knowledge store never reach a test.
//!
//! `command.env_clear().envs(child_env(home))` starts a child with `PATH`, `RUST_LOG` (when
//! set), and `HOME` and the XDG folders inside `home`, a temporary folder of the test: the
//! operator's journal (`$XDG_STATE_HOME/mobileuse/journal`) and the explorer's knowledge store
//! (`$XDG_DATA_HOME/mobileuse/knowledge.sqlite`) land there unless the test names others.

use std::ffi::OsString;
use std::path::Path;

/// The variables of a child process whose home is `home` (created if missing). Add what the
/// test sets (an adb server port, a model URL) after them.
pub fn child_env(home: &Path) -> Vec<(&'static str, OsString)> {
    for folder in [".local/state", ".local/share", ".config"] {
        let _ = std::fs::create_dir_all(home.join(folder));
    }
    let mut env = vec![
        ("HOME", home.as_os_str().to_owned()),
        ("XDG_STATE_HOME", home.join(".local/state").into_os_string()),
        ("XDG_DATA_HOME", home.join(".local/share").into_os_string()),
        ("XDG_CONFIG_HOME", home.join(".config").into_os_string()),
    ];
    for name in ["PATH", "RUST_LOG"] {
        if let Some(value) = std::env::var_os(name) {
            env.push((name, value));
        }
    }
    env
}
