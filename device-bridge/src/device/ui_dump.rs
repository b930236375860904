//! Reading a `uiautomator dump` (window_dump.xml): what the focused field holds.

/// The number of characters in the focused field of a `uiautomator dump`, its entities
/// (`&amp;`, `&#10;`, ...) decoded. `None` when the dump holds no XML or nothing focused has
/// a text.
pub fn focused_text_len(dump: &str) -> Option<usize> {
    let document = roxmltree::Document::parse(xml_of(dump)?).ok()?;
    let focused = document
        .descendants()
        .find(|n| n.has_tag_name("node") && n.attribute("focused") == Some("true"))?;
    Some(focused.attribute("text")?.chars().count())
}

/// The XML document in a dump: `uiautomator dump /dev/tty` prints
/// `UI hierchary dumped to: /dev/tty` right after it.
fn xml_of(dump: &str) -> Option<&str> {
    let start = dump.find('<')?;
    let end = dump.rfind('>')?;
    (start < end).then(|| &dump[start..=end])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn focused_field_length() {
        let xml = r#"<hierarchy><node index="0" text="Notes" focused="false" /><node index="1" text="Untitled &amp; co" resource-id="x" focused="true" /></hierarchy>"#;
        assert_eq!(focused_text_len(xml), Some(13));
        assert_eq!(focused_text_len("<hierarchy/>"), None);
    }

    #[test]
    fn the_dump_to_tty_is_read_with_its_trailer_and_entities() {
        let dump = "<?xml version='1.0' encoding='UTF-8' standalone='yes' ?><hierarchy rotation=\"0\">\
            <node index=\"0\" text=\"\" focused=\"false\"><node index=\"0\" text=\"a&lt;b&gt;&#10;&quot;c&quot; &apos;d&apos; caf\u{e9}\" focused=\"true\" /></node>\
            </hierarchy>UI hierchary dumped to: /dev/tty\n";
        // a<b>, a newline, "c", a space, 'd', a space, café: 17 characters.
        assert_eq!(focused_text_len(dump), Some(17));
        assert_eq!(
            focused_text_len("ERROR: null root node returned by UiTestAutomationBridge."),
            None
        );
        assert_eq!(
            focused_text_len("<hierarchy><node focused=\"true\" /></hierarchy>"),
            None
        );
    }
}
