//! Escaping of user strings, one function per output context.
//!
//! Scenario names (the title, case, season and tracker names) reach HTML,
//! SVG, Markdown, CSV and file names. The scenario check restricts the
//! names that become file names and ids to a safe set, but every user
//! string still goes through the function of its context here, so that a
//! `Scenario` built by hand cannot inject markup either.
//!
//! Control characters (NUL included) are never passed through: they are
//! invalid in XML and confuse terminals and spreadsheet imports. Where line
//! breaks cannot be kept they become spaces.

/// U+FFFD, shown in place of a control character.
const REPLACEMENT: char = '\u{FFFD}';

/// `s` with control characters replaced: line breaks and tabs by a space
/// (or kept, with `keep_newlines`), everything else by U+FFFD.
fn clean(s: &str, keep_newlines: bool) -> impl Iterator<Item = char> + '_ {
    s.chars().map(move |c| match c {
        '\n' if keep_newlines => '\n',
        '\n' | '\r' | '\t' => ' ',
        c if c.is_control() => REPLACEMENT,
        c => c,
    })
}

fn html_common(s: &str, keep_newlines: bool, apostrophe: bool) -> String {
    let mut out = String::with_capacity(s.len() + 8);
    for c in clean(s, keep_newlines) {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' if apostrophe => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// HTML element text (also inside `<pre>`: line breaks are kept).
pub fn html_text(s: &str) -> String {
    html_common(s, true, false)
}

/// An HTML attribute value, double- or single-quoted (line breaks become
/// spaces).
pub fn html_attr(s: &str) -> String {
    html_common(s, false, true)
}

/// An HTML `id` value: [`html_attr`] with every space replaced by `_`
/// (an id holds no whitespace).
pub fn html_id(s: &str) -> String {
    html_attr(s).replace(' ', "_")
}

/// Text handed to the plot renderer for SVG and PNG: control characters
/// removed (plotters' SVG backend escapes `<`, `>`, `&` and quotes itself,
/// but passes control characters, which are invalid in XML).
pub fn svg_text(s: &str) -> String {
    clean(s, false).collect()
}

/// Markdown inline text (a table cell, a heading after its `#`, image alt
/// text). `<` and `>` become entities, so no raw HTML or autolink gets
/// through; `\\`, `` ` ``, `*`, `~` and `|` are backslash-escaped; `_` is
/// escaped unless it sits between two letters or digits (where it cannot
/// start emphasis); `]` is escaped before `(` or `[` (so no link forms);
/// `&` becomes `&amp;` where it could start an entity. Line breaks become
/// spaces (a cell is one line). Plain names and numbers come out unchanged.
pub fn md_inline(s: &str) -> String {
    let chars: Vec<char> = clean(s, false).collect();
    let mut out = String::with_capacity(s.len() + 8);
    for (i, &c) in chars.iter().enumerate() {
        let prev = i.checked_sub(1).map(|j| chars[j]);
        let next = chars.get(i + 1).copied();
        let alnum = |c: Option<char>| c.is_some_and(char::is_alphanumeric);
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' if next.is_some_and(|n| n.is_ascii_alphanumeric() || n == '#') => {
                out.push_str("&amp;")
            }
            '\\' | '`' | '*' | '~' | '|' => {
                out.push('\\');
                out.push(c);
            }
            '_' if !(alnum(prev) && alnum(next)) => out.push_str("\\_"),
            ']' if matches!(next, Some('(' | '[')) => out.push_str("\\]"),
            c => out.push(c),
        }
    }
    out
}

/// A Markdown paragraph line: [`md_inline`], and a leading character that
/// would start a heading, list, quote, rule or link definition (`#`, `-`,
/// `+`, `=`, `>`, `[`, a number followed by `.` or `)`) is escaped too.
pub fn md_line(s: &str) -> String {
    let trimmed = s.trim_start();
    let lead = &s[..s.len() - trimmed.len()];
    let body = md_inline(trimmed);
    let digits = body.chars().take_while(char::is_ascii_digit).count();
    let after = body[digits..].chars().next();
    if body.starts_with(['#', '-', '+', '=', '[']) || body.starts_with("&gt;") {
        format!("{lead}\\{body}")
    } else if digits > 0 && matches!(after, Some('.' | ')')) {
        format!("{lead}{}\\{}", &body[..digits], &body[digits..])
    } else {
        format!("{lead}{body}")
    }
}

/// A fenced Markdown code block holding `s` verbatim: the fence is longer
/// than any run of backticks in `s`, so `s` cannot close it.
pub fn md_code_block(s: &str) -> String {
    let text: String = clean(s, true).collect();
    let mut longest = 0;
    let mut run = 0;
    for c in text.chars() {
        run = if c == '`' { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    let fence = "`".repeat((longest + 1).max(3));
    let nl = if text.ends_with('\n') { "" } else { "\n" };
    format!("{fence}\n{text}{nl}{fence}\n")
}

/// One CSV field: a text cell starting with `=`, `+`, `-`, `@` (or a tab
/// or carriage return) gets a leading `'` so that spreadsheets do not run
/// it as a formula, and a field holding a comma, quote or line break is
/// quoted with its quotes doubled (RFC 4180). Numbers are written directly,
/// not through this function.
pub fn csv_field(s: &str) -> String {
    let mut v = String::with_capacity(s.len() + 2);
    if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        v.push('\'');
    }
    v.extend(s.chars().map(|c| match c {
        '\n' | '\r' | ',' | '"' => c,
        c if c.is_control() => REPLACEMENT,
        c => c,
    }));
    if v.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", v.replace('"', "\"\""))
    } else {
        v
    }
}

/// A part of a file name (or an HTML id built from one): every character
/// outside `A-Z a-z 0-9 . _ + -` becomes `_`, an `x` is put in front when
/// the first character is not a letter or digit (so no `.` or `..` starts
/// it), and the result is at most 64 characters. Names that pass the
/// scenario check come out unchanged.
pub fn file_part(s: &str) -> String {
    let mapped = s.chars().map(|c| {
        if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '+' | '-') {
            c
        } else {
            '_'
        }
    });
    let lead = (!s.starts_with(|c: char| c.is_ascii_alphanumeric())).then_some('x');
    lead.into_iter().chain(mapped).take(64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hostile strings: markup, script end, quotes, `&`, newlines, NUL,
    /// Markdown and formula syntax.
    pub(crate) const HOSTILE: [&str; 8] = [
        "x\"><img src=x onerror=alert(1)>",
        "</script><script>alert(1)</script>",
        "a'b\"c&d",
        "line1\nline2\r\n# heading",
        "nul\0here\u{1b}[31m",
        "| a | `b` *c* [d](e) <b>f</b>",
        "=HYPERLINK(\"http://x\",\"y\")",
        "../../etc/passwd",
    ];

    #[test]
    fn html_text_and_attributes_hold_no_markup() {
        for h in HOSTILE {
            for (e, ctx) in [
                (html_text(h), "text"),
                (html_attr(h), "attr"),
                (html_id(h), "id"),
            ] {
                assert!(!e.contains('<') && !e.contains('>'), "{ctx}: {e}");
                assert!(!e.contains('"'), "{ctx}: {e}");
                assert!(!e.contains('\0') && !e.contains('\u{1b}'), "{ctx}: {e}");
                // Every `&` starts an entity we wrote.
                for (i, _) in e.match_indices('&') {
                    let rest = &e[i..];
                    assert!(
                        ["&amp;", "&lt;", "&gt;", "&quot;", "&#39;"]
                            .iter()
                            .any(|x| rest.starts_with(x)),
                        "{ctx}: {e}"
                    );
                }
            }
            assert!(!html_attr(h).contains('\n') && !html_id(h).contains(' '));
            assert!(!html_attr(h).contains('\''));
        }
        assert_eq!(html_text("it's"), "it's");
        assert_eq!(
            html_attr("x\"><img src=x onerror=alert(1)>"),
            "x&quot;&gt;&lt;img src=x onerror=alert(1)&gt;"
        );
        assert_eq!(html_text("a\nb & c"), "a\nb &amp; c");
        assert_eq!(html_text("roll+30"), "roll+30");
    }

    #[test]
    fn svg_text_has_no_control_characters() {
        for h in HOSTILE {
            let e = svg_text(h);
            assert!(!e.chars().any(char::is_control), "{e:?}");
        }
        assert_eq!(svg_text("a\0b\nc"), "a\u{FFFD}b c");
    }

    #[test]
    fn markdown_is_inert() {
        for h in HOSTILE {
            for e in [md_inline(h), md_line(h)] {
                assert!(!e.contains('<') && !e.contains('>'), "{e}");
                assert!(
                    !e.contains('\n') && !e.contains('\r') && !e.contains('\0'),
                    "{e}"
                );
                // Every `|`, backtick and `*` is escaped, and no link forms.
                let b = e.as_bytes();
                for (i, c) in b.iter().enumerate() {
                    if b"|`*".contains(c) {
                        assert!(i > 0 && b[i - 1] == b'\\', "{e}");
                    }
                }
                let unescaped = e.replace("\\]", "");
                assert!(
                    !unescaped.contains("](") && !unescaped.contains("]["),
                    "{e}"
                );
            }
        }
        assert_eq!(md_inline("a|b"), "a\\|b");
        assert_eq!(md_line("# x"), "\\# x");
        assert_eq!(md_line("- x"), "\\- x");
        assert_eq!(md_line("1. x"), "1\\. x");
        assert_eq!(md_line("> x"), "\\&gt; x");
        assert_eq!(md_line("plain 1. x"), "plain 1. x");
        assert_eq!(
            md_line("[x]: javascript:alert(1)"),
            "\\[x]: javascript:alert(1)"
        );
        assert_eq!(md_inline("[d](e)"), "[d\\](e)");
        assert_eq!(md_inline("_a_ b_c"), "\\_a\\_ b_c");
        assert_eq!(md_inline("&amp; & x"), "&amp;amp; & x");
        for plain in [
            "roll+30",
            "tracker_noise",
            "peak [arcsec]",
            "Rhee & Kim",
            "-5.4 FAIL",
        ] {
            assert_eq!(md_inline(plain), plain);
        }
        let b = md_code_block("a ``` b\n````\n");
        assert!(b.starts_with("`````\n") && b.ends_with("\n`````\n"), "{b}");
        assert_eq!(md_code_block("x"), "```\nx\n```\n");
    }

    #[test]
    fn csv_fields_are_quoted_and_formulas_neutralised() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(csv_field("a\nb"), "\"a\nb\"");
        for f in ["=1+1", "+1", "-1", "@SUM(A1)"] {
            assert!(csv_field(f).starts_with('\''), "{f}");
        }
        assert_eq!(
            csv_field("=HYPERLINK(\"http://x\",\"y\")"),
            "\"'=HYPERLINK(\"\"http://x\"\",\"\"y\"\")\""
        );
        assert_eq!(csv_field("nul\0"), "nul\u{FFFD}");
        assert_eq!(csv_field("ST1+ST2"), "ST1+ST2");
    }

    #[test]
    fn file_parts_are_safe() {
        for h in HOSTILE
            .iter()
            .copied()
            .chain(["", ".", "..", &"x".repeat(300)])
        {
            let f = file_part(h);
            assert!(adkit::scenario::is_safe_name(&f), "{h:?} -> {f:?}");
        }
        for ok in ["roll+30", "lunar-gap", "no-gap", "ST1", "a.b_c"] {
            assert_eq!(file_part(ok), ok);
        }
    }
}
