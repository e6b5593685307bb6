//! Free TCP ports on 127.0.0.1 for daemons started together.
//!
//! A port found by binding port 0 comes from the kernel's ephemeral range,
//! the same range outgoing connections take their local ports from: in
//! the moment between finding it and a daemon listening on it, a zenoh
//! link being set up can take it. So this picks ports below that range,
//! checks that each can be bound, and hands out each at most once.

use std::collections::BTreeSet;
use std::net::TcpListener;
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

static GIVEN: Mutex<BTreeSet<u16>> = Mutex::new(BTreeSet::new());

/// The low end of the kernel's ephemeral port range (32768 when unknown).
fn ephemeral_low() -> u16 {
    std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|t| t.split_whitespace().next().and_then(|p| p.parse().ok()))
        .unwrap_or(32768)
}

/// A port on 127.0.0.1 that nothing listens on now, outside the ephemeral
/// range when there is room below it, not handed out before by this
/// process.
pub fn free_port() -> std::io::Result<u16> {
    let low = ephemeral_low();
    let (from, to) = if low > 12_000 { (10_000u32, u32::from(low)) } else { (u32::from(low), 65_536) };
    let mut x = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
        ^ (u64::from(std::process::id()) << 32);
    let mut given = GIVEN.lock().unwrap_or_else(|e| e.into_inner());
    for _ in 0..200 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let port = (from + (x % u64::from(to - from)) as u32) as u16;
        if !given.contains(&port) && TcpListener::bind(("127.0.0.1", port)).is_ok() {
            given.insert(port);
            return Ok(port);
        }
    }
    // a crowded machine: let the kernel choose
    let port = TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
    given.insert(port);
    Ok(port)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_are_free_distinct_and_below_the_ephemeral_range() {
        let low = ephemeral_low();
        let ports: Vec<u16> = (0..20).map(|_| free_port().unwrap()).collect();
        let distinct: BTreeSet<u16> = ports.iter().copied().collect();
        assert_eq!(distinct.len(), ports.len());
        if low > 12_000 {
            assert!(ports.iter().all(|&p| (10_000..low).contains(&p)), "{ports:?}");
        }
    }
}
