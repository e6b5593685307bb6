//! The wire decoder: any bytes, decoded as every message the swarm sends,
//! return a message or an error, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    iibt_proto::messages::decode_as_every_kind(bytes);
});
