//! Model files and task files (JSON): a model or an error, never a panic.
#![no_main]

use iibt::infer::{ModelFile, Normalize};
use iibt::node::TaskFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let _ = ModelFile::parse(text, Normalize::Reject);
    let _ = ModelFile::parse(text, Normalize::Columns);
    let _ = TaskFile::parse(text, "fuzz.task.json");
});
