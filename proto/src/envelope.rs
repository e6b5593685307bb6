//! The envelope around every message and its postcard codec.

use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::fmt;

/// Version of this wire protocol; a message with another is rejected.
pub const PROTOCOL_VERSION: u16 = 6;

/// Largest encoded message accepted (64 KiB).
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// Header and body of one message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope<T> {
    /// Protocol version of the sender.
    pub version: u16,
    /// Sender id (a robot id or `world`).
    pub sender: String,
    /// The sender's session: when its process started, microseconds since
    /// the Unix epoch, so that a restarted sender's session is newer than
    /// the one it had before (what a receiver drops as replayed depends on
    /// it: `trust::Freshness`).
    pub session: u64,
    /// Sender's sequence number, increasing by one per message within its
    /// session.
    pub seq: u64,
    /// Sender's timestamp, milliseconds.
    pub timestamp_ms: u64,
    /// The message.
    pub body: T,
}

/// Why a message could not be decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// Larger than [`MAX_MESSAGE_BYTES`].
    Oversized,
    /// Ended before the message did.
    Truncated,
    /// Not a message of this protocol.
    Garbage,
    /// A protocol version other than [`PROTOCOL_VERSION`].
    UnknownVersion,
    /// The message could not be encoded.
    Encode,
}

/// A codec error.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    kind: ErrorKind,
    detail: String,
}

impl Error {
    /// What kind of error.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}: {}", self.kind, self.detail)
    }
}

impl std::error::Error for Error {}

/// Encodes a message.
pub fn encode<T: Serialize>(envelope: &Envelope<T>) -> Result<Vec<u8>, Error> {
    let bytes = postcard::to_stdvec(envelope).map_err(|e| Error { kind: ErrorKind::Encode, detail: e.to_string() })?;
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(Error {
            kind: ErrorKind::Oversized,
            detail: format!("{} bytes, at most {MAX_MESSAGE_BYTES}", bytes.len()),
        });
    }
    Ok(bytes)
}

/// Decodes a message, checking size, version and that nothing trails it.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<Envelope<T>, Error> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(Error {
            kind: ErrorKind::Oversized,
            detail: format!("{} bytes, at most {MAX_MESSAGE_BYTES}", bytes.len()),
        });
    }
    // The version comes first: read it alone so a newer sender gets a clear
    // "unknown version" rather than "garbage".
    let (version, _) = postcard::take_from_bytes::<u16>(bytes).map_err(classify)?;
    if version != PROTOCOL_VERSION {
        return Err(Error {
            kind: ErrorKind::UnknownVersion,
            detail: format!("version {version}, expected {PROTOCOL_VERSION}"),
        });
    }
    let (envelope, rest) = postcard::take_from_bytes::<Envelope<T>>(bytes).map_err(classify)?;
    if !rest.is_empty() {
        return Err(Error { kind: ErrorKind::Garbage, detail: format!("{} bytes after the message", rest.len()) });
    }
    Ok(envelope)
}

fn classify(e: postcard::Error) -> Error {
    let kind = match e {
        postcard::Error::DeserializeUnexpectedEnd => ErrorKind::Truncated,
        _ => ErrorKind::Garbage,
    };
    Error { kind, detail: e.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Envelope<Vec<u32>> {
        Envelope {
            version: PROTOCOL_VERSION,
            sender: "r1".into(),
            session: 5,
            seq: 7,
            timestamp_ms: 1234,
            body: vec![1, 2, 3],
        }
    }

    #[test]
    fn round_trip() {
        let bytes = encode(&sample()).unwrap();
        assert_eq!(decode::<Vec<u32>>(&bytes).unwrap(), sample());
    }

    #[test]
    fn truncated_garbage_version_and_size_are_errors() {
        let bytes = encode(&sample()).unwrap();
        for cut in 0..bytes.len() {
            assert!(decode::<Vec<u32>>(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        assert_eq!(decode::<Vec<u32>>(&bytes[..bytes.len() - 1]).unwrap_err().kind(), ErrorKind::Truncated);
        let mut longer = bytes.clone();
        longer.push(0);
        assert_eq!(decode::<Vec<u32>>(&longer).unwrap_err().kind(), ErrorKind::Garbage);
        let mut other = sample();
        other.version = PROTOCOL_VERSION + 1;
        assert_eq!(decode::<Vec<u32>>(&encode(&other).unwrap()).unwrap_err().kind(), ErrorKind::UnknownVersion);
        assert_eq!(decode::<Vec<u32>>(&vec![0u8; MAX_MESSAGE_BYTES + 1]).unwrap_err().kind(), ErrorKind::Oversized);
    }

    #[test]
    fn random_bytes_never_panic() {
        let mut x: u64 = 0x9e3779b97f4a7c15;
        for len in 0..512 {
            let bytes: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x as u8
                })
                .collect();
            let _ = decode::<Vec<u32>>(&bytes);
        }
    }
}
