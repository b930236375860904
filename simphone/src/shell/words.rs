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
    let mut lexer = Lexer {
        chars: line.chars().peekable(),
        tokens: Vec::new(),
        word: String::new(),
        in_word: false,
        quoted: false,
    };
    while let Some(c) = lexer.chars.next() {
        match c {
            '\'' => lexer.single_quoted()?,
            '"' => lexer.double_quoted()?,
            '\\' => lexer.escaped(),
            ' ' | '\t' => lexer.flush(),
            '\n' | ';' => lexer.operator(Token::Semi),
            '&' => lexer.operator_or_doubled('&', Token::Semi, Token::And),
            '|' => lexer.operator_or_doubled('|', Token::Pipe, Token::Or),
            '>' => lexer.redirect_out()?,
            '<' => lexer.operator(Token::RedirIn),
            '#' if !lexer.in_word => lexer.comment(),
            ch => {
                lexer.in_word = true;
                lexer.word.push(ch);
            }
        }
    }
    lexer.flush();
    Ok(lexer.tokens)
}

/// The state of [`tokenize`]: the tokens so far and the word being read.
struct Lexer<'a> {
    chars: std::iter::Peekable<std::str::Chars<'a>>,
    tokens: Vec<Token>,
    word: String,
    /// A word exists (possibly empty, as in '') once any part of it was read.
    in_word: bool,
    /// Some part of the word was quoted or escaped (so `2` in `'2'>` is no descriptor).
    quoted: bool,
}

impl Lexer<'_> {
    /// Ends the word being read, if any.
    fn flush(&mut self) {
        if self.in_word {
            self.tokens
                .push(Token::Word(std::mem::take(&mut self.word)));
            self.in_word = false;
            self.quoted = false;
        }
    }

    /// An operator: ends the word before it.
    fn operator(&mut self, token: Token) {
        self.flush();
        self.tokens.push(token);
    }

    /// After `c`: `single` alone, or `doubled` when `c` follows at once (`&&`, `||`).
    fn operator_or_doubled(&mut self, c: char, single: Token, doubled: Token) {
        let token = if self.chars.next_if_eq(&c).is_some() {
            doubled
        } else {
            single
        };
        self.operator(token);
    }

    /// After `'`: everything up to the next `'` is literal.
    fn single_quoted(&mut self) -> Result<(), ParseError> {
        self.in_word = true;
        self.quoted = true;
        loop {
            match self.chars.next() {
                Some('\'') => return Ok(()),
                Some(ch) => self.word.push(ch),
                None => return Err(ParseError::UnclosedQuote),
            }
        }
    }

    /// After `"`: up to the next `"`, where `\` escapes `"`, `\`, `$`, `` ` `` and newline.
    fn double_quoted(&mut self) -> Result<(), ParseError> {
        self.in_word = true;
        self.quoted = true;
        loop {
            match self.chars.next() {
                Some('"') => return Ok(()),
                Some('\\') => match self.chars.next() {
                    Some(ch @ ('"' | '\\' | '$' | '`')) => self.word.push(ch),
                    Some('\n') => {}
                    Some(ch) => {
                        self.word.push('\\');
                        self.word.push(ch);
                    }
                    None => return Err(ParseError::UnclosedQuote),
                },
                Some(ch) => self.word.push(ch),
                None => return Err(ParseError::UnclosedQuote),
            }
        }
    }

    /// After an unquoted `\`: the next character is literal; a newline joins lines; at the
    /// end of the line the backslash itself stays.
    fn escaped(&mut self) {
        match self.chars.next() {
            Some('\n') => {}
            Some(ch) => {
                self.in_word = true;
                self.quoted = true;
                self.word.push(ch);
            }
            None => {
                self.in_word = true;
                self.word.push('\\');
            }
        }
    }

    /// After `>`: `>>` appends, `>&N` duplicates, and a lone unquoted digit just before it
    /// (`2>`) names the descriptor.
    fn redirect_out(&mut self) -> Result<(), ParseError> {
        let fd = if self.in_word
            && !self.quoted
            && self.word.len() == 1
            && self.word.chars().all(|d| d.is_ascii_digit())
        {
            let fd = self.word.as_bytes()[0] - b'0';
            self.word.clear();
            self.in_word = false;
            fd
        } else {
            self.flush();
            1
        };
        let append = self.chars.next_if_eq(&'>').is_some();
        let mut dup = None;
        if self.chars.next_if_eq(&'&').is_some() {
            match self.chars.peek().and_then(|d| d.to_digit(10)) {
                Some(d) => {
                    self.chars.next();
                    dup = Some(d as u8);
                }
                None => return Err(ParseError::MissingTarget),
            }
        }
        self.tokens.push(Token::Redir { fd, append, dup });
        Ok(())
    }

    /// After an unquoted `#` at the start of a word: skips to the end of the line.
    fn comment(&mut self) {
        for rest in self.chars.by_ref() {
            if rest == '\n' {
                self.tokens.push(Token::Semi);
                break;
            }
        }
    }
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

        /// Words quoted by `shlex` (a POSIX quoter, as a host would quote them) read back
        /// unchanged.
        #[test]
        fn quote_roundtrips(ws in proptest::collection::vec(".{0,12}", 1..5)) {
            let quoter = shlex::Quoter::new().allow_nul(true);
            let line: Vec<String> = ws
                .iter()
                .map(|w| quoter.quote(w).expect("quotes").into_owned())
                .collect();
            prop_assert_eq!(split(&line.join(" ")).expect("parses"), ws);
        }
    }
}
