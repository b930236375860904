//! A small POSIX-ish command-line parser: the phone receives one string per `shell:` stream
//! and must split it as `/system/bin/sh -c` would. Supported: single quotes, double quotes
//! (with `\` escaping `"`, `\`, `$`, `` ` `` and newline), backslash escapes, `;`, newline,
//! `&&`, `||`, `|`, `&` (run as `;`), `#` comments, and the redirections `>`, `>>`, `N>`,
//! `N>&M`, `<`. No variable expansion or globbing: `$` and `*` stay literal.

use thiserror::Error;

/// A parse failure, worded as mksh words it.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum ParseError {
    /// A quote was opened and not closed.
    #[error("no closing quote")]
    UnclosedQuote,
    /// An operator appeared where a command was expected.
    #[error("syntax error: '{0}' unexpected")]
    Unexpected(String),
    /// A redirection without a target.
    #[error("syntax error: redirection without a target")]
    MissingTarget,
}

/// Where a redirection sends a stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A file path (on the simulated storage).
    File(String),
    /// Another descriptor (`2>&1`).
    Fd(u8),
}

/// One redirection.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Redirect {
    /// The descriptor redirected (0, 1 or 2).
    pub fd: u8,
    /// Append (`>>`) rather than truncate.
    pub append: bool,
    /// Destination.
    pub target: Target,
}

/// A command and its redirections.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimpleCommand {
    /// argv.
    pub words: Vec<String>,
    /// Redirections in order.
    pub redirects: Vec<Redirect>,
}

/// How a pipeline joins the one before it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Connector {
    /// First, or after `;` / `&` / newline: always runs.
    Always,
    /// After `&&`: runs if the previous status was 0.
    And,
    /// After `||`: runs if the previous status was not 0.
    Or,
}

/// Commands joined by `|`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Pipeline {
    /// Commands, left to right.
    pub commands: Vec<SimpleCommand>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Token {
    Word(String),
    Semi,
    And,
    Or,
    Pipe,
    Redir {
        fd: u8,
        append: bool,
        dup: Option<u8>,
    },
    RedirIn,
}

fn tokenize(line: &str) -> Result<Vec<Token>, ParseError> {
    let mut tokens = Vec::new();
    let mut chars = line.chars().peekable();
    let mut word = String::new();
    // A word exists (possibly empty, as in '') once any part of it was read.
    let mut in_word = false;
    let mut quoted = false;
    macro_rules! flush {
        () => {
            if in_word {
                tokens.push(Token::Word(std::mem::take(&mut word)));
                in_word = false;
                quoted = false;
            }
        };
    }
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                in_word = true;
                quoted = true;
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(ch) => word.push(ch),
                        None => return Err(ParseError::UnclosedQuote),
                    }
                }
            }
            '"' => {
                in_word = true;
                quoted = true;
                loop {
                    match chars.next() {
                        Some('"') => break,
                        Some('\\') => match chars.next() {
                            Some(ch @ ('"' | '\\' | '$' | '`')) => word.push(ch),
                            Some('\n') => {}
                            Some(ch) => {
                                word.push('\\');
                                word.push(ch);
                            }
                            None => return Err(ParseError::UnclosedQuote),
                        },
                        Some(ch) => word.push(ch),
                        None => return Err(ParseError::UnclosedQuote),
                    }
                }
            }
            '\\' => match chars.next() {
                Some('\n') => {}
                Some(ch) => {
                    in_word = true;
                    quoted = true;
                    word.push(ch);
                }
                None => {
                    in_word = true;
                    word.push('\\');
                }
            },
            ' ' | '\t' => flush!(),
            '\n' | ';' => {
                flush!();
                tokens.push(Token::Semi);
            }
            '&' => {
                flush!();
                if chars.peek() == Some(&'&') {
                    chars.next();
                    tokens.push(Token::And);
                } else {
                    tokens.push(Token::Semi);
                }
            }
            '|' => {
                flush!();
                if chars.peek() == Some(&'|') {
                    chars.next();
                    tokens.push(Token::Or);
                } else {
                    tokens.push(Token::Pipe);
                }
            }
            '>' => {
                // `2>` : the digits just read are the descriptor, if unquoted and alone.
                let fd = if in_word
                    && !quoted
                    && word.len() == 1
                    && word.chars().all(|d| d.is_ascii_digit())
                {
                    let fd = word.as_bytes()[0] - b'0';
                    word.clear();
                    in_word = false;
                    fd
                } else {
                    flush!();
                    1
                };
                let append = chars.peek() == Some(&'>');
                if append {
                    chars.next();
                }
                let mut dup = None;
                if chars.peek() == Some(&'&') {
                    chars.next();
                    match chars.peek().and_then(|d| d.to_digit(10)) {
                        Some(d) => {
                            chars.next();
                            dup = Some(d as u8);
                        }
                        None => return Err(ParseError::MissingTarget),
                    }
                }
                tokens.push(Token::Redir { fd, append, dup });
            }
            '<' => {
                flush!();
                tokens.push(Token::RedirIn);
            }
            '#' if !in_word => {
                for rest in chars.by_ref() {
                    if rest == '\n' {
                        tokens.push(Token::Semi);
                        break;
                    }
                }
            }
            ch => {
                in_word = true;
                word.push(ch);
            }
        }
    }
    if in_word {
        tokens.push(Token::Word(word));
    }
    Ok(tokens)
}

/// Parses a command line into pipelines with their connectors.
pub fn parse(line: &str) -> Result<Vec<(Connector, Pipeline)>, ParseError> {
    let tokens = tokenize(line)?;
    let mut out = Vec::new();
    let mut connector = Connector::Always;
    let mut pipeline = Pipeline::default();
    let mut command = SimpleCommand::default();
    let mut iter = tokens.into_iter().peekable();
    let op_name = |t: &Token| match t {
        Token::Semi => ";",
        Token::And => "&&",
        Token::Or => "||",
        Token::Pipe => "|",
        _ => "?",
    };
    while let Some(token) = iter.next() {
        match token {
            Token::Word(w) => command.words.push(w),
            Token::Redir { fd, append, dup } => {
                let target = match dup {
                    Some(d) => Target::Fd(d),
                    None => match iter.next() {
                        Some(Token::Word(w)) => Target::File(w),
                        _ => return Err(ParseError::MissingTarget),
                    },
                };
                command.redirects.push(Redirect { fd, append, target });
            }
            Token::RedirIn => match iter.next() {
                Some(Token::Word(w)) => command.redirects.push(Redirect {
                    fd: 0,
                    append: false,
                    target: Target::File(w),
                }),
                _ => return Err(ParseError::MissingTarget),
            },
            op @ (Token::Pipe | Token::And | Token::Or | Token::Semi) => {
                let empty = command.words.is_empty() && command.redirects.is_empty();
                if empty {
                    // `;` alone (or trailing) is fine; other operators need a command first.
                    if op == Token::Semi && pipeline.commands.is_empty() {
                        continue;
                    }
                    return Err(ParseError::Unexpected(op_name(&op).to_owned()));
                }
                pipeline.commands.push(std::mem::take(&mut command));
                if op == Token::Pipe {
                    continue;
                }
                out.push((connector, std::mem::take(&mut pipeline)));
                connector = match op {
                    Token::And => Connector::And,
                    Token::Or => Connector::Or,
                    _ => Connector::Always,
                };
            }
        }
    }
    if !command.words.is_empty() || !command.redirects.is_empty() {
        pipeline.commands.push(command);
    } else if !pipeline.commands.is_empty() || connector != Connector::Always {
        return Err(ParseError::Unexpected("end of line".to_owned()));
    }
    if !pipeline.commands.is_empty() {
        out.push((connector, pipeline));
    }
    Ok(out)
}

/// Just the words of a simple line (tests and callers that ignore operators).
pub fn split(line: &str) -> Result<Vec<String>, ParseError> {
    Ok(tokenize(line)?
        .into_iter()
        .filter_map(|t| match t {
            Token::Word(w) => Some(w),
            _ => None,
        })
        .collect())
}

/// Quotes a word so that [`parse`] (and a real `sh`) reads it back unchanged.
pub fn quote(word: &str) -> String {
    if !word.is_empty()
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:=,%+@".contains(c))
    {
        return word.to_owned();
    }
    format!("'{}'", word.replace('\'', r"'\''"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn words(line: &str) -> Vec<String> {
        split(line).expect("parses")
    }

    #[test]
    fn quoting_rules() {
        assert_eq!(
            words("input text 'hello world'"),
            ["input", "text", "hello world"]
        );
        assert_eq!(
            words(r#"echo "a \"b\" \$c \d""#),
            ["echo", r#"a "b" $c \d"#]
        );
        assert_eq!(words(r"echo a\ b c\'d"), ["echo", "a b", "c'd"]);
        assert_eq!(words("echo '' x"), ["echo", "", "x"]);
        assert_eq!(words("echo 'it'\\''s'"), ["echo", "it's"]);
        assert_eq!(words("a'b'\"c\"d"), ["abcd"]);
        assert_eq!(words("  spaced\t out  "), ["spaced", "out"]);
        assert_eq!(words("echo a # comment"), ["echo", "a"]);
        assert_eq!(words("echo a#b"), ["echo", "a#b"]);
        assert_eq!(split("echo 'open"), Err(ParseError::UnclosedQuote));
        assert_eq!(split("echo \"open"), Err(ParseError::UnclosedQuote));
    }

    #[test]
    fn sequences_and_pipes() {
        let p = parse("a 1; b && c || d | e").expect("parses");
        let shape: Vec<(Connector, Vec<Vec<String>>)> = p
            .into_iter()
            .map(|(c, pl)| (c, pl.commands.into_iter().map(|c| c.words).collect()))
            .collect();
        let w = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            shape,
            vec![
                (Connector::Always, vec![w(&["a", "1"])]),
                (Connector::Always, vec![w(&["b"])]),
                (Connector::And, vec![w(&["c"])]),
                (Connector::Or, vec![w(&["d"]), w(&["e"])]),
            ]
        );
        assert_eq!(parse("a;").expect("trailing ;").len(), 1);
        assert_eq!(parse("").expect("empty"), vec![]);
        assert!(parse("&& a").is_err());
        assert!(parse("a |").is_err());
        assert!(parse("a && ").is_err());
        assert_eq!(parse("'a;b'").expect("quoted").len(), 1);
    }

    #[test]
    fn redirections() {
        let p = parse("uiautomator dump /sdcard/x.xml 2>/dev/null >>out 2>&1").expect("parses");
        let cmd = &p[0].1.commands[0];
        assert_eq!(cmd.words, ["uiautomator", "dump", "/sdcard/x.xml"]);
        assert_eq!(
            cmd.redirects,
            vec![
                Redirect {
                    fd: 2,
                    append: false,
                    target: Target::File("/dev/null".into())
                },
                Redirect {
                    fd: 1,
                    append: true,
                    target: Target::File("out".into())
                },
                Redirect {
                    fd: 2,
                    append: false,
                    target: Target::Fd(1)
                },
            ]
        );
        assert_eq!(words("echo '2>x'"), ["echo", "2>x"]);
        assert!(parse("echo >").is_err());
    }

    proptest! {
        #[test]
        fn never_panics(line in ".{0,80}") {
            let _ = parse(&line);
        }

        #[test]
        fn quote_roundtrips(ws in proptest::collection::vec(".{0,12}", 1..5)) {
            let line: Vec<String> = ws.iter().map(|w| quote(w)).collect();
            prop_assert_eq!(split(&line.join(" ")).expect("parses"), ws);
        }
    }
}
