//! `monkey -p PKG ...`: launches the package, as agents use it to open an app.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// `monkey ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let pkg = args
        .iter()
        .position(|a| *a == "-p")
        .and_then(|i| args.get(i + 1));
    let Some(pkg) = pkg else {
        return CommandOutput::fail(1, "** Error: you must specify a package with -p\n");
    };
    match phone.launch(pkg) {
        Ok(_) => CommandOutput::ok(format!(
            "  bash arg: -p\n  bash arg: {pkg}\n  bash arg: -c\n  bash arg: android.intent.category.LAUNCHER\n  bash arg: 1\nargs: [-p, {pkg}, -c, android.intent.category.LAUNCHER, 1]\nEvents injected: 1\n## Network stats: elapsed time=14ms (0ms mobile, 0ms wifi, 14ms not connected)\n"
        )),
        Err(_) => CommandOutput::fail(251, "** No activities found to run, monkey aborted.\n"),
    }
}
