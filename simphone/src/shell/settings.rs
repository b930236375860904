//! `settings get|put NAMESPACE KEY`: the input methods, airplane mode, Wi-Fi, Bluetooth and
//! brightness.

use crate::adb::CommandOutput;
use crate::phone::Phone;

/// `settings ARGS`.
pub fn run(phone: &mut Phone, args: &[&str]) -> CommandOutput {
    let st = phone.state();
    let get = |ns: &str, key: &str| -> String {
        match (ns, key) {
            ("secure", "default_input_method") => st.ime.current.clone(),
            ("secure", "enabled_input_methods") => st.ime.enabled.join(":"),
            ("global", "airplane_mode_on") => u8::from(st.settings.airplane_mode).to_string(),
            ("global", "wifi_on") => u8::from(st.settings.wifi).to_string(),
            ("global", "bluetooth_on") => u8::from(st.settings.bluetooth).to_string(),
            ("system", "screen_brightness") => {
                (u32::from(st.settings.brightness) * 255 / 100).to_string()
            }
            _ => "null".to_owned(),
        }
    };
    match args {
        ["get", ns, key, ..] => CommandOutput::ok(format!("{}\n", get(ns, key))),
        ["put", ns, key, value, ..] => {
            let on = *value == "1" || *value == "true";
            let mut st = phone.state();
            match (*ns, *key) {
                ("global", "airplane_mode_on") => st.settings.airplane_mode = on,
                ("global", "wifi_on") => st.settings.wifi = on,
                ("global", "bluetooth_on") => st.settings.bluetooth = on,
                ("system", "screen_brightness") => {
                    st.settings.brightness =
                        value.parse::<u32>().map_or(st.settings.brightness, |v| {
                            u8::try_from(v.min(255) * 100 / 255).unwrap_or(100)
                        });
                }
                _ => return CommandOutput::default(),
            }
            phone.set_state(st);
            CommandOutput::default()
        }
        _ => CommandOutput::fail(1, "usage: settings [get|put] NAMESPACE KEY [VALUE]\n"),
    }
}
