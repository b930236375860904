//! The progressor's reply is arbitrary text: its progress is read from any string.

use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn progress_is_read_from_any_text(text in any::<String>(), head in prop_oneof![Just("Progress:"), Just("**Progress**"), Just("进度’")]) {
        let _ = mobileuse_progressor::parse(&text);
        let _ = mobileuse_progressor::parse(&format!("{head}{text}"));
    }
}
