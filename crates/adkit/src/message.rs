//! User text inside one-line error messages.
//!
//! Every value an error message echoes from the user's input (a key path,
//! a `--set` value, an AEM keyword value, a CSV field, a file path) goes
//! through one of these helpers, so that a message is always one line of
//! bounded length: control characters and invisible format characters
//! (byte-order mark, zero-width and bidirectional controls) are escaped, and
//! long values are cut with the count of what was left out. A front end may
//! then print a message as it is.

use std::path::Path;

/// Characters of a user string shown in a message before it is cut.
pub const SHOWN_CHARS: usize = 40;
/// Characters of a file path shown in a message before it is cut (its end,
/// which names the file, is kept).
pub const SHOWN_PATH_CHARS: usize = 160;

/// True for characters a message must not carry as they are: control
/// characters and the invisible format characters that can hide or reorder
/// text on a terminal.
fn hidden(c: char) -> bool {
    c.is_control()
        || matches!(c,
            '\u{00AD}' | '\u{061C}' | '\u{180E}' | '\u{200B}'..='\u{200F}'
            | '\u{2028}'..='\u{202E}' | '\u{2060}'..='\u{2069}' | '\u{FEFF}')
}

/// `s` with every hidden character written as an escape (`\n`, `\t`,
/// `\r`, `\0`, `\u{feff}`), everything else unchanged.
pub fn escape_hidden(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if hidden(c) {
            match c {
                '\n' => out.push_str("\\n"),
                '\r' => out.push_str("\\r"),
                '\t' => out.push_str("\\t"),
                '\0' => out.push_str("\\0"),
                c => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// A user string shown in a one-line message: quoted, control characters
/// escaped, cut after [`SHOWN_CHARS`] characters with the total count.
pub fn show_text(s: &str) -> String {
    let n = s.chars().count();
    if n > SHOWN_CHARS {
        let head: String = s.chars().take(SHOWN_CHARS).collect();
        format!("\"{}\"... ({n} characters)", quote_inner(&head))
    } else {
        format!("\"{}\"", quote_inner(s))
    }
}

/// `s` as it stands between double quotes: hidden characters escaped, and
/// `"` and `\` too.
fn quote_inner(s: &str) -> String {
    escape_hidden(&s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// A user string shown unquoted (where the message's own punctuation
/// delimits it, as after `--set `): hidden characters escaped, cut after
/// `max` characters with the count of the rest.
pub fn show_unquoted(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n > max {
        let head: String = s.chars().take(max).collect();
        format!("{}... ({n} characters)", escape_hidden(&head))
    } else {
        escape_hidden(s)
    }
}

/// A file path shown in a message: hidden characters escaped; a path longer
/// than [`SHOWN_PATH_CHARS`] keeps its end (the file's name), marked with
/// a leading `...`.
pub fn show_path(p: &Path) -> String {
    let s = p.display().to_string();
    let n = s.chars().count();
    if n > SHOWN_PATH_CHARS {
        let tail: String = s.chars().skip(n - SHOWN_PATH_CHARS).collect();
        format!("...{}", escape_hidden(&tail))
    } else {
        escape_hidden(&s)
    }
}

/// A whole message made safe to print on one line: hidden characters
/// escaped. Front ends pass every error message through it, as a last
/// guard behind the helpers above.
pub fn one_line(message: &str) -> String {
    escape_hidden(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hidden_characters_are_escaped_and_long_values_cut() {
        assert_eq!(show_text("ST1"), "\"ST1\"");
        assert_eq!(show_text("a\nb\"c\\"), "\"a\\nb\\\"c\\\\\"");
        assert_eq!(
            escape_hidden("\u{feff}x\u{202e}\0"),
            "\\u{feff}x\\u{202e}\\0"
        );
        let long = "x".repeat(10_000_000);
        let shown = show_text(&long);
        assert!(
            shown.len() < 80 && shown.ends_with("(10000000 characters)"),
            "{shown}"
        );
        let u = show_unquoted(&format!("k\r{long}"), 60);
        assert!(u.starts_with("k\\rxx") && u.len() < 100, "{u}");
        let p = format!("/tmp/{}/scenario.toml", "d".repeat(500));
        let sp = show_path(Path::new(&p));
        assert!(sp.starts_with("...") && sp.ends_with("/scenario.toml"));
        assert_eq!(sp.chars().count(), SHOWN_PATH_CHARS + 3);
        assert_eq!(show_path(Path::new("a\nb.toml")), "a\\nb.toml");
        // Text that needs no escape is unchanged, Unicode included.
        assert_eq!(one_line("Sun angle 24.6° ≤ 30″"), "Sun angle 24.6° ≤ 30″");
        assert!(!one_line("a\u{1b}[31mred").contains('\u{1b}'));
    }
}
