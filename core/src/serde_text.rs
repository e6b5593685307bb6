//! serde's messages in the words of the file formats: "expected struct
//! FileModel with 7 elements" names a type of ours that no user knows;
//! [`plain`] says which form is accepted instead.

/// `message` with every `struct Name` (and a following `with N elements`)
/// of `names` replaced by its description.
pub(crate) fn plain(message: &str, names: &[(&str, &str)]) -> String {
    let mut out = message.to_string();
    if let Some(near) = nearest_field(message) {
        out.push_str(&format!("; did you mean `{near}`?"));
    }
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

/// For serde's "unknown field `X`, expected one of `a`, `b`" (or "expected
/// `a` or `b`"): the expected name nearest to `X`, when it is near enough
/// to be a slip (an edit or two, a third of the name at most).
fn nearest_field(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (given, rest) = rest.split_once('`')?;
    let names: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    let (best, d) = names.iter().map(|n| (*n, edits(given, n))).min_by_key(|(_, d)| *d)?;
    (d > 0 && d <= (given.chars().count() / 3).max(2)).then(|| best.to_string())
}

/// Levenshtein distance: insertions, deletions and substitutions.
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let here = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(here + 1);
            prev = here;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_slip_in_a_field_name_is_pointed_at_the_nearest() {
        let m = "unknown field `max_step`, expected one of `name`, `seed`, `max_steps`, `tick_ms`";
        assert_eq!(super::nearest_field(m).as_deref(), Some("max_steps"));
        assert_eq!(super::nearest_field("unknown field `colour`, expected `rows` or `file`"), None);
        assert_eq!(super::nearest_field("unknown field `fil`, expected `rows` or `file`").as_deref(), Some("file"));
        assert_eq!(super::edits("kitten", "sitting"), 3);
    }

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
