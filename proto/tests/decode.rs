//! The wire decoder on arbitrary input: no panic, whatever arrives. Random
//! bytes, and well-formed envelopes of every message with bytes flipped,
//! cut or appended, decoded as every message type (a message on the wrong
//! key is decoded as the type that key carries). The coverage-guided
//! version of this is `fuzz/` (docs/RELIABILITY.md).

use iibt_proto::messages::*;
use iibt_proto::{decode, encode, Envelope, PROTOCOL_VERSION};
use proptest::prelude::*;

fn envelope<T: serde::Serialize>(body: T) -> Vec<u8> {
    encode(&Envelope { version: PROTOCOL_VERSION, sender: "r1".into(), session: 1, seq: 3, timestamp_ms: 9, body })
        .unwrap()
}

/// One well-formed message of each kind, as the daemons send them.
fn samples() -> Vec<Vec<u8>> {
    vec![
        envelope(Intention {
            robot: "r1".into(),
            tick: 4,
            policy: "goal p24 path 0".into(),
            factors: vec!["r1".into(), "r2".into()],
            steps: vec![vec!["up".into(), "wait".into()], vec!["to_3".into(), "left".into()]],
            top: vec![("a".into(), 0.5)],
            goal: Some(24),
            parts: vec![Meaning::Goal { goal: 24, rank: 0, waits: 1, via: Some(3) }, Meaning::Wait],
            assigned: None,
        }),
        envelope(ActionRequest {
            robot: "r2".into(),
            tick: 7,
            action: Some(Action::PlaceOn("plate".into())),
            done: false,
        }),
        envelope(Observation {
            tick: 2,
            own: 30,
            peers: vec![("r2".into(), 31)],
            obstacles: vec![23],
            battery: 40.0,
            holding: Some("cup".into()),
            objects: vec![("cup".into(), Place::Held("r1".into())), ("plate".into(), Place::On("table".into()))],
            waypoints: vec![(String::new(), vec![4])],
        }),
        envelope(Command::SetBattery { robot: "r3".into(), level: 10.0 }),
        envelope(Step { tick: 5, robots: vec![("r1".into(), 3, 90.0)], violations: 0, finished: None }),
        envelope(WorldEvent { tick: 1, text: "obstacle added at p30".into(), kind: EventKind::ObstacleAdded(30) }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        decode_as_every_kind(&bytes);
    }

    #[test]
    fn damaged_messages_never_panic(
        which in 0usize..6,
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8),
        cut in any::<usize>(),
        tail in proptest::collection::vec(any::<u8>(), 0..16),
    ) {
        let mut bytes = samples()[which].clone();
        for (at, b) in flips {
            let n = bytes.len();
            bytes[at % n] = b;
        }
        bytes.truncate(cut % (bytes.len() + 1));
        bytes.extend(tail);
        decode_as_every_kind(&bytes);
    }
}

#[test]
fn every_sample_decodes_as_its_own_type() {
    let s = samples();
    assert!(decode::<Intention>(&s[0]).is_ok());
    assert!(decode::<ActionRequest>(&s[1]).is_ok());
    assert!(decode::<Observation>(&s[2]).is_ok());
    assert!(decode::<Command>(&s[3]).is_ok());
    assert!(decode::<Step>(&s[4]).is_ok());
    assert!(decode::<WorldEvent>(&s[5]).is_ok());
}
