//! The wire decoder: any bytes, decoded as every message the swarm sends,
//! return a message or an error, never panic.
#![no_main]

use iibt_proto::decode;
use iibt_proto::messages::*;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    let _ = decode::<Intention>(bytes);
    let _ = decode::<Summary>(bytes);
    let _ = decode::<ActionRequest>(bytes);
    let _ = decode::<Observation>(bytes);
    let _ = decode::<WorldEvent>(bytes);
    let _ = decode::<Command>(bytes);
    let _ = decode::<CommandReply>(bytes);
    let _ = decode::<Step>(bytes);
    let _ = decode::<RobotState>(bytes);
    let _ = decode::<WorldState>(bytes);
});
