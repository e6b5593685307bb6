//! serde's messages in the words of the file formats: "expected struct
//! FileModel with 7 elements" names a type of ours that no user knows;
//! [`plain`] says which form is accepted instead.

/// `message` with every `struct Name` (and a following `with N elements`)
/// of `names` replaced by its description.
pub(crate) fn plain(message: &str, names: &[(&str, &str)]) -> String {
    let mut out = message.to_string();
    for (name, words) in names {
        let needle = format!("struct {name}");
        let mut from = 0;
        while let Some(found) = out[from..].find(&needle) {
            let at = from + found;
            let mut end = at + needle.len();
            // a whole name: "struct File" is not the start of "struct FileX"
            if out[end..].chars().next().is_some_and(|c| c.is_alphanumeric() || c == '_') {
                from = end;
                continue;
            }
            // " with 7 elements": serde's count of the fields, as if the
            // object were written as an array
            if let Some(rest) = out[end..].strip_prefix(" with ") {
                let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
                if digits > 0 && rest[digits..].starts_with(" element") {
                    let word = if rest[digits..].starts_with(" elements") { " elements" } else { " element" };
                    end += " with ".len() + digits + word.len();
                }
            }
            out.replace_range(at..end, words);
            from = at + words.len();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::plain;

    #[test]
    fn names_the_form_not_the_type() {
        let names = [("FileModel", "an object with factors, modalities and policies")];
        assert_eq!(
            plain("invalid length 0, expected struct FileModel with 7 elements at line 1 column 2", &names),
            "invalid length 0, expected an object with factors, modalities and policies at line 1 column 2"
        );
        assert_eq!(
            plain("invalid type: string \"x\", expected struct FileModel", &names),
            "invalid type: string \"x\", expected an object with factors, modalities and policies"
        );
        assert_eq!(plain("missing field `name`", &names), "missing field `name`");
        let file = [("File", "a scenario")];
        assert_eq!(plain("expected struct FileModel", &file), "expected struct FileModel");
        assert_eq!(plain("expected struct File, or struct File", &file), "expected a scenario, or a scenario");
    }
}
