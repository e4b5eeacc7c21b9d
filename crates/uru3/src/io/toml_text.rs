//! The text of the TOML input files (design and spec files): reading one with a size cap and
//! a named error, the line of a TOML span, the dotted field a TOML error refers to, and text
//! excerpts as one-line messages show them. Used by [`crate::io::design_file`] and
//! [`crate::io::spec_file`].

use std::ops::Range;
use std::path::Path;

/// A design or spec file that failed to load: where and why (the error of every TOML input
/// file; [`crate::io::design_file`] and [`crate::io::spec_file`] return it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}{}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default(), field.as_ref().map(|f| format!(": {f}")).unwrap_or_default())]
pub struct DesignFileError {
    /// The file as given.
    pub path: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// Dotted field name, e.g. `mechanism.psi`, where known.
    pub field: Option<String>,
    /// What is wrong, on one line.
    pub message: String,
}

/// Text from the input as a message shows it: escaped (a string may hold line breaks, and a
/// message is one line) and cut after `max` characters (a field may be 1 MiB long).
pub fn excerpt(t: &str, max: usize) -> String {
    let mut s: String = t.chars().take(max).flat_map(char::escape_debug).collect();
    if t.chars().nth(max).is_some() {
        s.push('…');
    }
    s
}

/// The 1-based line of `text` on which the byte span `span` (a TOML span) starts.
pub(crate) fn line_of(text: &str, span: &Range<usize>) -> usize {
    text[..span.start.min(text.len())].matches('\n').count() + 1
}

/// The largest design or spec file read, in bytes (1 MiB): a saved design with the largest
/// surface field (64 × 64 cells, 67² coefficients) takes about 100 kB. Reading stops there, so
/// `/dev/zero` or a 2 GB file named as a design cannot grow memory.
pub const MAX_TOML_BYTES: usize = 1 << 20;

/// Read a small TOML file (a design or spec file; `what` names it in messages, e.g. "design
/// file"): at most [`MAX_TOML_BYTES`] bytes, UTF-8. Errors name the file, and for bad UTF-8
/// the line.
pub fn read_text_file(path: &Path, what: &str) -> Result<String, DesignFileError> {
    use std::io::Read;
    let shown = path.display().to_string();
    let fail = |line: Option<usize>, message: String| DesignFileError {
        path: shown.clone(),
        line,
        field: None,
        message,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_TOML_BYTES as u64 + 1).read_to_end(&mut bytes))
        .map_err(|e| fail(None, format!("cannot read the {what}: {e}")))?;
    if bytes.len() > MAX_TOML_BYTES {
        return Err(fail(
            None,
            format!(
                "the {what} is larger than {MAX_TOML_BYTES} bytes (1 MiB), the limit of a {what}"
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..valid]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        fail(
            Some(line),
            format!("the {what} is not UTF-8 text (invalid byte at offset {valid})"),
        )
    })
}

/// The enclosing `[section]` (or `[[section]]`) of the line starting at byte `line_start`.
fn section_before(text: &str, line_start: usize) -> Option<String> {
    text[..line_start].lines().rev().find_map(|l| {
        let l = l.trim();
        (l.starts_with('[') && l.ends_with(']'))
            .then(|| l.trim_matches(['[', ']']).trim().to_string())
    })
}

/// Guess the dotted field a toml error refers to from the text at its span: the key of its
/// line or, inside a multi-line array (earlier lines ending in `[` or `,`), of the line that
/// opens it, within its section.
fn field_at(text: &str, span: &Range<usize>) -> Option<String> {
    let start = span.start.min(text.len());
    let mut line_start = text[..start].rfind('\n').map(|i| i + 1).unwrap_or(0);
    loop {
        let line_end = text[line_start..]
            .find('\n')
            .map(|i| line_start + i)
            .unwrap_or(text.len());
        let line = text[line_start..line_end].trim();
        if let Some((key, _)) = line.split_once('=') {
            let key = key.trim();
            let plain = key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.\"' ".contains(c));
            return (!key.is_empty() && plain).then(|| match section_before(text, line_start) {
                Some(s) => format!("{s}.{key}"),
                None => key.to_string(),
            });
        }
        if line_start == 0 {
            return None;
        }
        // The value may have begun on an earlier line (a multi-line array).
        let before = text[..line_start - 1]
            .rfind('\n')
            .map(|i| i + 1)
            .unwrap_or(0);
        let previous = text[before..line_start - 1].trim_end();
        if !(previous.ends_with('[') || previous.ends_with(',')) {
            return None;
        }
        line_start = before;
    }
}

/// A toml parse or type error of `text` as a located [`DesignFileError`]: the line of its span
/// and the dotted field there (for a missing key, the key in the table the span names).
pub(crate) fn toml_error(text: &str, path: &str, e: &toml::de::Error) -> DesignFileError {
    let span = e.span();
    let message = e.message().trim().replace('\n', " ");
    let missing = message
        .strip_prefix("missing field `")
        .and_then(|m| m.split('`').next())
        .map(str::to_string);
    let field = match (&missing, &span) {
        (Some(name), Some(s)) => {
            // The span of a table's missing key is its header; of a top-level one, empty.
            let start = s.start.min(text.len());
            let line = text[start..].lines().next().unwrap_or("").trim();
            if s.start < s.end && line.starts_with('[') && line.ends_with(']') {
                let table = line.trim_matches(['[', ']']).trim();
                Some(format!("{table}.{name}"))
            } else {
                Some(name.clone())
            }
        }
        (Some(name), None) => Some(name.clone()),
        (None, Some(s)) => field_at(text, s).or_else(|| {
            // A duplicate table: its header.
            let header = text.get(s.clone())?.trim();
            (message == "duplicate key" && !header.is_empty())
                .then(|| header.trim_matches(['[', ']']).trim().to_string())
        }),
        (None, None) => None,
    };
    DesignFileError {
        path: path.to_string(),
        line: span.as_ref().map(|s| line_of(text, s)),
        field,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excerpts_are_escaped_and_cut() {
        assert_eq!(excerpt("ab\ncd", 10), "ab\\ncd");
        assert_eq!(excerpt("a\nb", 10), "a\\nb");
        assert_eq!(excerpt("abcdef", 3), "abc…");
        assert_eq!(excerpt("abc", 3), "abc");
    }

    #[test]
    fn spans_are_located_on_their_line() {
        let text = "[a]\nx = 1\ny = 2\n";
        assert_eq!(line_of(text, &(0..3)), 1);
        assert_eq!(line_of(text, &(10..11)), 3);
        assert_eq!(line_of(text, &(100..101)), 4);
        let e = toml::from_str::<toml::Table>("[a]\nx = \n").unwrap_err();
        let located = toml_error("[a]\nx = \n", "f.toml", &e);
        assert_eq!(
            (located.line, located.field.as_deref()),
            (Some(2), Some("a.x"))
        );
    }
}
