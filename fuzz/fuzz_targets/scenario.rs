//! Scenario files: any text is a scenario or an error naming file, line and
//! key, never a panic.
#![no_main]

use iibt::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let _ = Scenario::parse(text, "fuzz.toml", &mut |m| Err(format!("no map {m}")));
});
