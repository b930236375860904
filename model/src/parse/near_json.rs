//! Near-JSON, shared by every parser: where an object ends (strings in either quote style
//! respected) and the repairs models need (single quotes, trailing commas, bare words, Python
//! literals, raw newlines in strings, missing closers).

use crate::error::ParseError;

/// The end of the object starting at `start` (a `{`), respecting strings in either quote
/// style. `None` when the text ends first.
pub(crate) fn balanced_end(text: &str, start: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut quote: Option<u8> = None;
    let mut escaped = false;
    let mut i = start;
    while i < bytes.len() {
        let c = bytes[i];
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == b'\\' {
                    escaped = true;
                } else if c == q && (q == b'"' || closes_single_quote(bytes, i)) {
                    quote = None;
                }
            }
            None => match c {
                b'"' | b'\'' => quote = Some(c),
                b'{' | b'[' => depth += 1,
                b'}' | b']' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        return Some(i + 1);
                    }
                }
                _ => {}
            },
        }
        i += 1;
    }
    None
}

/// A `'` inside a single-quoted string closes it only when what follows can follow a string
/// value; `'Bob's list'` keeps its apostrophe.
fn closes_single_quote(bytes: &[u8], i: usize) -> bool {
    let rest = &bytes[i + 1..];
    match rest.iter().find(|c| !c.is_ascii_whitespace()) {
        None => true,
        Some(c) => matches!(c, b',' | b'}' | b']' | b':'),
    }
}

/// Rewrites near-JSON into JSON. Returns the text and whether anything changed.
pub(crate) fn repair_json(input: &str) -> (String, bool) {
    let chars: Vec<char> = input.chars().collect();
    let mut out = String::with_capacity(input.len() + 8);
    let mut stack: Vec<char> = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        match c {
            '"' | '\'' => {
                i = copy_string(&chars, i, &mut out);
                continue;
            }
            '{' => stack.push('}'),
            '[' => stack.push(']'),
            '}' | ']' => {
                stack.pop();
            }
            ',' => {
                let next = chars[i + 1..].iter().find(|c| !c.is_whitespace());
                if matches!(next, Some('}') | Some(']') | None) {
                    i += 1;
                    continue;
                }
            }
            c if c.is_ascii_alphabetic() || c == '_' => {
                let start = i;
                while i < chars.len()
                    && (chars[i].is_ascii_alphanumeric() || matches!(chars[i], '_' | '-' | '.'))
                {
                    i += 1;
                }
                let word: String = chars[start..i].iter().collect();
                match word.as_str() {
                    "true" | "false" | "null" => out.push_str(&word),
                    "True" => out.push_str("true"),
                    "False" => out.push_str("false"),
                    "None" | "nil" => out.push_str("null"),
                    _ => {
                        out.push('"');
                        out.push_str(&word);
                        out.push('"');
                    }
                }
                continue;
            }
            _ => {}
        }
        out.push(c);
        i += 1;
    }
    while let Some(closer) = stack.pop() {
        out.push(closer);
    }
    let changed = out != input;
    (out, changed)
}

/// Copies the string starting at `chars[start]` (either quote style) as a JSON string and
/// returns the index after it. Raw control characters are escaped; an unterminated string
/// is closed at the end.
fn copy_string(chars: &[char], start: usize, out: &mut String) -> usize {
    let quote = chars[start];
    out.push('"');
    let mut i = start + 1;
    while i < chars.len() {
        let c = chars[i];
        if c == '\\' && i + 1 < chars.len() {
            let next = chars[i + 1];
            if quote == '\'' && next == '\'' {
                out.push('\'');
            } else {
                out.push('\\');
                out.push(next);
            }
            i += 2;
            continue;
        }
        if c == quote {
            let closes = quote == '"' || {
                let rest = chars[i + 1..].iter().find(|c| !c.is_whitespace());
                matches!(rest, None | Some(',') | Some('}') | Some(']') | Some(':'))
            };
            if closes {
                out.push('"');
                return i + 1;
            }
        }
        match c {
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
        i += 1;
    }
    out.push('"');
    i
}

/// Parses the object as JSON, repairing it when strict parsing fails.
pub(crate) fn parse_object(
    raw: &str,
    notes: &mut Vec<String>,
) -> Result<serde_json::Value, ParseError> {
    match serde_json::from_str::<serde_json::Value>(raw) {
        Ok(v) => Ok(v),
        Err(strict) => {
            let (fixed, changed) = repair_json(raw);
            if !changed {
                return Err(ParseError::InvalidJson {
                    detail: strict.to_string(),
                });
            }
            match serde_json::from_str::<serde_json::Value>(&fixed) {
                Ok(v) => {
                    notes.push("repaired near-JSON".to_string());
                    Ok(v)
                }
                Err(_) => Err(ParseError::InvalidJson {
                    detail: strict.to_string(),
                }),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repairs_single_quotes_trailing_commas_and_bare_words() {
        let (fixed, _) = repair_json("{'action': 'type', 'text': 'Bob's list', flag: True,}");
        let v: serde_json::Value = serde_json::from_str(&fixed).unwrap();
        assert_eq!(v["text"], "Bob's list");
        assert_eq!(v["flag"], true);
        let (fixed, _) = repair_json("{\"a\": [1, 2,], \"b\": {\"c\": 1");
        let v: serde_json::Value = serde_json::from_str(&fixed).unwrap();
        assert_eq!(v["b"]["c"], 1);
    }
}
