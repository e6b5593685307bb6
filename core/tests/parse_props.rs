//! The file decoders on arbitrary input: scenario TOML, model JSON, task
//! JSON and tree XML return a value or an error, and never panic. Random
//! text, and the shipped files with random edits (lines cut, duplicated or
//! swapped, characters replaced by the formats' own punctuation and
//! numbers), which reach much deeper than random text does. The
//! coverage-guided version is `fuzz/` (docs/RELIABILITY.md).

use std::path::Path;

use iibt::bt::Forest;
use iibt::infer::{ModelFile, Normalize};
use iibt::node::TaskFile;
use iibt::scenario::Scenario;
use proptest::prelude::*;

fn shipped(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)).unwrap()
}

fn parse_all(text: &str) {
    let _ = Scenario::parse(text, "s.toml", &mut |m| Err(format!("no map {m}")));
    let _ = ModelFile::parse(text, Normalize::Reject);
    let _ = ModelFile::parse(text, Normalize::Columns);
    let _ = TaskFile::parse(text, "t.json");
    let _ = Forest::parse(text, "t.xml", &mut |p, _| Err(format!("no {p}")));
}

/// One edit of a text: what to do, where, and with what.
#[derive(Clone, Debug)]
enum Edit {
    CutLine(usize),
    DoubleLine(usize),
    SwapLines(usize, usize),
    Replace(usize, &'static str),
    Insert(usize, &'static str),
}

const PIECES: &[&str] = &[
    "",
    "0",
    "-1",
    "1e309",
    "NaN",
    "99999999999999999999",
    "\"",
    "'",
    "[",
    "]",
    "{",
    "}",
    ",",
    "=",
    ":",
    "<",
    ">",
    "/>",
    "</",
    "&",
    "\\",
    "\n",
    "p",
    "[x, y]",
    "true",
    "null",
    "{{",
    "\u{feff}",
    "é",
    "<!--",
    "]]>",
];

fn edit() -> impl Strategy<Value = Edit> {
    let piece = proptest::sample::select(PIECES);
    prop_oneof![
        any::<usize>().prop_map(Edit::CutLine),
        any::<usize>().prop_map(Edit::DoubleLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        (any::<usize>(), piece.clone()).prop_map(|(a, p)| Edit::Replace(a, p)),
        (any::<usize>(), piece).prop_map(|(a, p)| Edit::Insert(a, p)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for e in edits {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match e {
            Edit::CutLine(i) => {
                lines.remove(i % n);
            }
            Edit::DoubleLine(i) => {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
            Edit::SwapLines(a, b) => lines.swap(a % n, b % n),
            Edit::Replace(at, p) | Edit::Insert(at, p) => {
                let line = &mut lines[at % n];
                let chars: Vec<char> = line.chars().collect();
                let k = (at / n.max(1)) % (chars.len() + 1);
                let (before, after): (String, String) = if matches!(e, Edit::Replace(..)) {
                    (chars[..k].iter().collect(), chars.get(k + 1..).unwrap_or_default().iter().collect())
                } else {
                    (chars[..k].iter().collect(), chars[k..].iter().collect())
                };
                *line = format!("{before}{p}{after}");
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,400}") {
        parse_all(&text);
    }

    #[test]
    fn edited_scenarios_never_panic(edits in proptest::collection::vec(edit(), 1..6), which in 0usize..4) {
        let file = ["scenarios/factory.toml", "scenarios/stations.toml", "scenarios/manipulation.toml",
            "scenarios/examples/corridor.toml"][which];
        parse_all(&apply(&shipped(file), &edits));
    }

    #[test]
    fn edited_models_and_task_files_never_panic(edits in proptest::collection::vec(edit(), 1..6), which in 0usize..2) {
        let file = ["scenarios/models/manipulation-stage1.json", "examples/docking/dock.task.json"][which];
        parse_all(&apply(&shipped(file), &edits));
    }

    #[test]
    fn edited_trees_never_panic(edits in proptest::collection::vec(edit(), 1..6), which in 0usize..3) {
        let file = ["scenarios/trees/factory-iibt.xml", "scenarios/trees/navigation-traditional.xml",
            "scenarios/trees/manipulation-traditional.xml"][which];
        parse_all(&apply(&shipped(file), &edits));
    }
}
