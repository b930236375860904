//! A reflector's reply is arbitrary text: every verdict reader gives a verdict for any
//! string (an unreadable one is `uncertain` / on track), never a panic.

use mobileuse_reflectors::verdict;
use proptest::prelude::*;

fn reply() -> impl Strategy<Value = String> {
    let pieces = prop_oneof![
        Just("Verdict: ".to_owned()),
        Just("**Error**:".to_owned()),
        Just("Advice: ".to_owned()),
        Just("Reason:".to_owned()),
        Just("no_change".to_owned()),
        Just("wrong_page".to_owned()),
        Just("’“知识🙂é".to_owned()),
        Just("\n".to_owned()),
        any::<String>(),
    ];
    prop::collection::vec(pieces, 0..12).prop_map(|p| p.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn verdicts_are_read_from_any_text(text in reply()) {
        let _ = verdict::action(&text);
        let _ = verdict::trajectory(&text);
        let _ = verdict::global(&text);
        let _ = verdict::raw(&text);
        let _ = verdict::field(&text, "Error");
    }
}
