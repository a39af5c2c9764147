//! Parser messages that show none of the file's content.
//!
//! A scene or map file may come from anywhere, and a path may name a file that is not a
//! scene at all: the messages of the TOML and YAML readers quote the offending line, or the
//! value they could not use (`invalid type: string "…"`). Errors say instead where the
//! problem is (line and column) and what was expected; the only words of the file they keep
//! are key names (short identifiers between backticks, as in ``unknown field `colour` ``),
//! which say what to fix.

/// The longest key name a message keeps.
const MAX_KEY_CHARS: usize = 64;

/// Whether `word` (from between backticks) is a key name worth showing.
fn is_key_name(word: &str) -> bool {
    !word.is_empty()
        && word.chars().count() <= MAX_KEY_CHARS
        && word.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && word
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The byte offset in `text` of the `quote` that closes a quoted text it continues, skipping
/// backslash escapes (readers quote strings Rust-style: `"a \"b\""`).
fn closing(text: &str, quote: char) -> Option<usize> {
    let mut escaped = false;
    for (i, c) in text.char_indices() {
        if escaped {
            escaped = false;
        } else if c == '\\' && quote == '"' {
            escaped = true;
        } else if c == quote {
            return Some(i);
        }
    }
    None
}

/// `message` with every double-quoted text, and every backquoted text that is not a key
/// name, replaced by `(not shown)`; only its first line (readers append the quoted source
/// line below it).
pub(crate) fn without_content(message: &str) -> String {
    let first_line = message.lines().next().unwrap_or_default();
    let mut out = String::with_capacity(first_line.len());
    let mut rest = first_line;
    while let Some(i) = rest.find(['"', '`']) {
        let quote = rest[i..].chars().next().unwrap_or('"');
        out.push_str(&rest[..i]);
        let after = &rest[i + 1..];
        let Some(len) = closing(after, quote) else {
            // An unterminated quote: everything after it may be content.
            out.push_str("(not shown)");
            return out;
        };
        let word = &after[..len];
        if quote == '`' && is_key_name(word) {
            out.push('`');
            out.push_str(word);
            out.push('`');
        } else {
            out.push_str("(not shown)");
        }
        rest = &after[len + 1..];
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset).unwrap_or(text);
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_quoted_lines_are_dropped_key_names_kept() {
        assert_eq!(
            without_content("invalid type: string \"root:x:0:0\", expected f64"),
            "invalid type: string (not shown), expected f64"
        );
        assert_eq!(
            without_content("unknown field `colour`, expected one of `name`, `width`"),
            "unknown field `colour`, expected one of `name`, `width`"
        );
        assert_eq!(
            without_content("invalid value: `root:x:0:0:/bin/sh`\n  |\n1 | secret"),
            "invalid value: (not shown)"
        );
        assert_eq!(
            without_content("bad `unterminated secret"),
            "bad (not shown)"
        );
        assert_eq!(without_content("key `a b`"), "key (not shown)");
        assert_eq!(
            without_content(r#"string "a = \"secret\" \\", expected x"#),
            "string (not shown), expected x"
        );
    }

    #[test]
    fn positions_count_lines_and_characters_from_one() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_column(text, 0), (1, 1));
        assert_eq!(line_column(text, 6), (2, 1));
        assert_eq!(line_column(text, 9), (2, 3)); // after the two-byte é
        assert_eq!(line_column(text, 1000), (3, 1));
    }
}
