//! The summarizer's reply is arbitrary text: its knowledge lines are read from any string,
//! never a panic (a curly apostrophe near the start once sliced a character in two).

use mobileuse_explorer::explore::knowledge_lines;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn knowledge_lines_never_panic(
        head in prop_oneof![Just("Knowledge"), Just("Knowledg’"), Just("知识"), Just("**K")],
        text in any::<String>(),
    ) {
        let _ = knowledge_lines(&format!("{head}{text}"));
        let _ = knowledge_lines(&text);
    }
}
