//! Model text is arbitrary: the reply parser and the labelled-field reader return a value or
//! an error for any string, never panic (no byte slicing inside a character).

use mobileuse_model::{labelled_field, parse_reply, CoordinateContract, ModelFamily};
use mobileuse_protocol::messages::Size;
use proptest::prelude::*;

/// Strings near what a model writes: tags, labels, braces, quotes and multi-byte text.
fn model_text() -> impl Strategy<Value = String> {
    let pieces = prop_oneof![
        Just("<tool_call>".to_owned()),
        Just("</tool_call>".to_owned()),
        Just("Thought: ".to_owned()),
        Just("Action: ".to_owned()),
        Just("{\"name\": \"mobile_use\", \"arguments\": {\"action\": \"".to_owned()),
        Just("\"coordinate\": [".to_owned()),
        Just("’“”…é知识🙂".to_owned()),
        Just("\n".to_owned()),
        "[a-z{}\\[\\]\":,0-9 ]{0,12}",
        any::<String>(),
    ];
    prop::collection::vec(pieces, 0..16).prop_map(|p| p.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn the_reply_parser_never_panics(text in model_text()) {
        let screen = Size { width: 1080, height: 2400 };
        for family in ModelFamily::ALL {
            let contract = CoordinateContract::new(family, screen).unwrap();
            let _ = parse_reply(&text, &contract);
        }
    }

    #[test]
    fn labelled_fields_never_panic(text in model_text(), label in "[A-Za-z ]{0,12}|.{0,4}") {
        let _ = labelled_field(&text, &label);
        let _ = labelled_field(&text, "Verdict");
    }
}
