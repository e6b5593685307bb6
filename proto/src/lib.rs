//! The IIBT swarm's wire protocol: the messages (`messages`), the envelope
//! every message travels in (protocol version, sender, sequence number,
//! timestamp), its postcard codec, the key expressions of one swarm, and
//! what a receiver checks of each message (`trust`: its sender, its
//! freshness).
//!
//! No zenoh and no tokio here: the daemons own the transport. Decoding never
//! panics; truncated, oversized, garbage or unknown-version input is an
//! [`Error`].
#![deny(missing_docs)]

mod envelope;
pub mod keys;
pub mod messages;
pub mod trust;

pub use envelope::{decode, encode, Envelope, Error, ErrorKind, MAX_MESSAGE_BYTES, PROTOCOL_VERSION};
