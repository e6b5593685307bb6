//! Leniency for BT.CPP's XML: tinyxml2 accepts a raw `&` or `<` inside an
//! attribute value (BT.CPP's own examples write `_skipIf="a && b"`), strict
//! XML parsers do not. [`escape`] rewrites those characters to entities and
//! keeps the map back to the original positions, so that errors still name
//! the user's line and column.

/// A rewritten text and where its insertions are.
pub(crate) struct Escaped {
    /// The text with stray `&` and `<` in attribute values escaped.
    pub text: String,
    /// `(offset in text, bytes added there)` for every insertion, in order.
    inserts: Vec<(usize, usize)>,
}

fn starts_entity(rest: &str) -> bool {
    let Some(end) = rest.find(';') else { return false };
    let name = &rest[1..end];
    match name {
        "amp" | "lt" | "gt" | "quot" | "apos" => true,
        _ => {
            if let Some(hex) = name.strip_prefix("#x").or_else(|| name.strip_prefix("#X")) {
                !hex.is_empty() && hex.chars().all(|c| c.is_ascii_hexdigit())
            } else if let Some(dec) = name.strip_prefix('#') {
                !dec.is_empty() && dec.chars().all(|c| c.is_ascii_digit())
            } else {
                false
            }
        }
    }
}

/// Escapes raw `&` (not starting an entity) and `<` inside attribute values.
pub(crate) fn escape(src: &str) -> Escaped {
    #[derive(PartialEq)]
    enum State {
        Text,
        Tag,
        Value(u8),
        Comment,
        Special,
    }
    let mut out = String::with_capacity(src.len());
    let mut inserts = Vec::new();
    let mut state = State::Text;
    let mut i = 0;
    let bytes = src.as_bytes();
    while i < bytes.len() {
        let c = bytes[i];
        match state {
            State::Text => {
                if src[i..].starts_with("<!--") {
                    state = State::Comment;
                } else if src[i..].starts_with("<!") || src[i..].starts_with("<?") {
                    state = State::Special;
                } else if c == b'<' {
                    state = State::Tag;
                }
            }
            State::Tag => {
                if c == b'"' || c == b'\'' {
                    state = State::Value(c);
                } else if c == b'>' {
                    state = State::Text;
                }
            }
            State::Value(q) => {
                if c == q {
                    state = State::Tag;
                } else if c == b'&' && !starts_entity(&src[i..]) {
                    out.push_str("&amp;");
                    inserts.push((out.len() - 5, 4));
                    i += 1;
                    continue;
                } else if c == b'<' {
                    out.push_str("&lt;");
                    inserts.push((out.len() - 4, 3));
                    i += 1;
                    continue;
                }
            }
            State::Comment => {
                if src[i..].starts_with("-->") {
                    out.push_str("-->");
                    i += 3;
                    state = State::Text;
                    continue;
                }
            }
            State::Special => {
                if c == b'>' {
                    state = State::Text;
                }
            }
        }
        // copy one whole UTF-8 character
        let len = src[i..].chars().next().map_or(1, char::len_utf8);
        out.push_str(&src[i..i + len]);
        i += len;
    }
    Escaped { text: out, inserts }
}

impl Escaped {
    /// The offset in the original text of offset `pos` in the escaped one.
    pub(crate) fn original_offset(&self, pos: usize) -> usize {
        let mut shift = 0;
        for &(at, added) in &self.inserts {
            if at < pos {
                shift += added.min(pos - at);
            } else {
                break;
            }
        }
        pos - shift
    }
}

/// 1-based line and column (in characters) of byte offset `pos` in `src`.
pub(crate) fn line_col(src: &str, pos: usize) -> (u32, u32) {
    let pos = pos.min(src.len());
    let before = &src[..pos];
    let line = before.matches('\n').count() as u32 + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) as u32 + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_only_inside_attribute_values() {
        let src = "<a code=\"x && y &lt; z < w\"><!-- a && b --></a>";
        let e = escape(src);
        assert_eq!(e.text, "<a code=\"x &amp;&amp; y &lt; z &lt; w\"><!-- a && b --></a>");
        let doc = roxmltree::Document::parse(&e.text).unwrap();
        assert_eq!(doc.root_element().attribute("code"), Some("x && y < z < w"));
        // the closing tag's position maps back to the original
        let at = e.text.find("</a>").unwrap();
        assert_eq!(e.original_offset(at), src.find("</a>").unwrap());
    }

    #[test]
    fn line_and_column() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
        assert_eq!(line_col("ab", 0), (1, 1));
    }
}
