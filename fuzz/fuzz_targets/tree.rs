//! Behavior trees in BehaviorTree.CPP v4 XML: a forest or a load error
//! naming line and column, never a panic.
#![no_main]

use iibt::bt::Forest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let _ = Forest::parse(text, "fuzz.xml", &mut |p, _| Err(format!("no {p}")));
});
