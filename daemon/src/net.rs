//! What every Zenoh-speaking command shares: the session from the command
//! line (a zenoh JSON5 config taken as it is, endpoints and lease on top),
//! the tokio runtime, logging, the shutdown signal, and the envelope of
//! what it sends with the decode errors of what it receives.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context, Result};
use iibt_proto::messages as wire;
use iibt_proto::trust::{check_speaker, Freshness, Said};
use iibt_proto::{decode, encode, Envelope, PROTOCOL_VERSION};
use serde::{de::DeserializeOwned, Serialize};

use crate::error::BadInput;

/// How a node joins the Zenoh network.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Talks to the peers it is linked with directly.
    Peer,
    /// Goes through a router.
    Client,
    /// Routes for the others.
    Router,
}

/// Zenoh options of every daemon and of `iibt ctl`.
#[derive(clap::Args, Debug, Clone)]
pub struct ZenohArgs {
    /// The swarm: every key is under `iibt/<swarm>/`, so that two swarms
    /// share a network without seeing each other.
    #[arg(long, default_value = "default", global = true)]
    pub swarm: String,
    /// A zenoh JSON5 configuration file, taken as it is (mode, endpoints,
    /// scouting, timeouts, TLS certificates and access control: `iibt
    /// certs` writes one per daemon; this build speaks TCP and TLS); the
    /// options below are applied on top.
    #[arg(long, value_name = "CONFIG.json5", global = true)]
    pub zenoh: Option<PathBuf>,
    /// peer, client or router (default: the config's, else peer; `iibt ctl`
    /// defaults to client).
    #[arg(long, value_enum, global = true)]
    pub mode: Option<Mode>,
    /// An endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT", global = true)]
    pub listen: Vec<String>,
    /// An endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT", global = true)]
    pub connect: Vec<String>,
    /// Link lease in milliseconds: how long a silent peer counts as alive
    /// (default 1000; with --zenoh, the file's, else zenoh's 10000).
    #[arg(long, value_name = "MS", global = true)]
    pub lease_ms: Option<u64>,
    /// Discover peers by UDP multicast (off unless asked for, or the config
    /// turns it on: explicit endpoints work in containers and CI).
    #[arg(long, global = true)]
    pub multicast: bool,
}

fn json_string(s: &str) -> String {
    serde_json::Value::String(s.to_string()).to_string()
}

impl ZenohArgs {
    /// The zenoh configuration these options describe; `default_mode`
    /// when neither the options nor the file name one.
    pub fn config(&self, default_mode: Mode) -> Result<zenoh::Config> {
        let bad = |what: &str, e: zenoh::Error| BadInput(format!("{what}: {e}"));
        let mut config = match &self.zenoh {
            Some(p) => {
                let text =
                    std::fs::read_to_string(p).map_err(|e| BadInput(format!("{}: cannot read: {e}", p.display())))?;
                zenoh::Config::from_json5(&text).map_err(|e| bad(&p.display().to_string(), e))?
            }
            None => zenoh::Config::default(),
        };
        let mode = match self.mode {
            Some(m) => Some(m),
            None if self.zenoh.is_none() => Some(default_mode),
            None => None,
        };
        if let Some(m) = mode {
            let m = match m {
                Mode::Peer => "peer",
                Mode::Client => "client",
                Mode::Router => "router",
            };
            config.insert_json5("mode", &json_string(m)).map_err(|e| bad("--mode", e))?;
        }
        for (key, eps, flag) in
            [("listen/endpoints", &self.listen, "--listen"), ("connect/endpoints", &self.connect, "--connect")]
        {
            if !eps.is_empty() {
                let list = serde_json::to_string(eps).context("endpoints")?;
                config.insert_json5(key, &list).map_err(|e| bad(flag, e))?;
            }
        }
        if self.zenoh.is_none() || self.multicast {
            config
                .insert_json5("scouting/multicast/enabled", if self.multicast { "true" } else { "false" })
                .map_err(|e| bad("--multicast", e))?;
        }
        let lease = match self.lease_ms {
            Some(0) => return Err(BadInput("--lease-ms is 0, expected at least 1".into()).into()),
            Some(ms) => Some(ms),
            None if self.zenoh.is_none() => Some(1000),
            None => None,
        };
        if let Some(ms) = lease {
            config.insert_json5("transport/link/tx/lease", &ms.to_string()).map_err(|e| bad("--lease-ms", e))?;
        }
        if self.zenoh.is_none() {
            // no message of the swarm is over 64 KiB: refuse to reassemble
            // more than a few times that (zenoh's default is 1 GiB)
            config
                .insert_json5("transport/link/rx/max_message_size", &(4 * iibt_proto::MAX_MESSAGE_BYTES).to_string())
                .map_err(|e| bad("max_message_size", e))?;
        }
        if !iibt_proto::keys::is_valid_chunk(&self.swarm) {
            return Err(BadInput(format!("--swarm {:?}: expected a name without / * $ ? #", self.swarm)).into());
        }
        let listen: Vec<String> =
            config.get_json("listen/endpoints").ok().and_then(|j| serde_json::from_str(&j).ok()).unwrap_or_default();
        if let Some(open) = listen.iter().find(|e| plain_beyond_loopback(e)) {
            static SAID: std::sync::Once = std::sync::Once::new();
            SAID.call_once(|| {
                tracing::warn!(
                    "plain mode: listening on {open} without TLS: anyone who reaches it can join swarm {}, command \
                     the world and forge any robot's messages. Plain mode is for a network you trust (one host, a \
                     private container network); elsewhere use mutual TLS (iibt certs, iibt run --secure; \
                     docs/SECURITY.md)",
                    self.swarm
                )
            });
        }
        Ok(config)
    }

    /// Opens the session.
    pub async fn open(&self, default_mode: Mode) -> Result<zenoh::Session> {
        let config = self.config(default_mode)?;
        zenoh::open(config).await.map_err(|e| anyhow!("cannot open the zenoh session: {}", brief(&e)))
    }
}

/// Whether `endpoint` (`tcp/0.0.0.0:7447`) listens without TLS on an
/// address other hosts can reach: not `tls/` or `quic/`, not loopback.
pub fn plain_beyond_loopback(endpoint: &str) -> bool {
    let Some((proto, rest)) = endpoint.split_once('/') else { return false };
    if matches!(proto, "tls" | "quic" | "unixsock-stream" | "unixpipe" | "vsock") {
        return false;
    }
    let addr = rest.split(['#', '?']).next().unwrap_or("");
    let host = match addr.rsplit_once(':') {
        Some((h, _)) => h.trim_start_matches('[').trim_end_matches(']'),
        None => addr,
    };
    !(host == "localhost" || host == "::1" || host.starts_with("127."))
}

/// Tries at opening a daemon's session before it gives up (20 s).
const OPEN_TRIES: u32 = 100;

/// A daemon's session (`who` names it in the log), with tries 200 ms apart
/// for up to [`OPEN_TRIES`]: a daemon that is a client of another (a robot
/// of the world with `iibt run --via-world`, the world or a robot of `iibt
/// router`) fails to open while that one is not listening yet (zenoh's
/// client gives up at once), which a daemon started beside it does on a
/// loaded machine; and a robot's session opened again after a relink may
/// find its listening port not free yet for a moment. A configuration that
/// is wrong is said at once, not tried again; a failing try is logged
/// every 5 s.
pub async fn open_patiently(zenoh: &ZenohArgs, default_mode: Mode, who: &str) -> Result<zenoh::Session> {
    let config = zenoh.config(default_mode)?;
    let mut tries = 0;
    loop {
        match zenoh::open(config.clone()).await {
            Ok(s) => return Ok(s),
            Err(e) if tries < OPEN_TRIES => {
                if tries % 25 == 0 {
                    tracing::warn!("{who}: cannot open the zenoh session: {}; trying again", brief(&e));
                }
                tries += 1;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            Err(e) => return Err(anyhow!("cannot open the zenoh session: {}", brief(&e))),
        }
    }
}

/// A zenoh error without the source locations zenoh appends.
pub fn brief(e: &zenoh::Error) -> String {
    let text = e.to_string();
    match text.find(" at /") {
        Some(k) => text[..k].trim_end().to_string(),
        None => text,
    }
}

/// The multi-thread runtime zenoh needs.
pub fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the tokio runtime")
}

/// Logs to stderr, filtered by RUST_LOG, else by `default` (the daemons:
/// `warn,iibt=info`), and counts and says the access rules' denials
/// ([`AccessLog`]) whatever the filter.
pub fn init_tracing(default: &str) {
    use tracing_subscriber::layer::SubscriberExt;
    use tracing_subscriber::util::SubscriberInitExt;
    use tracing_subscriber::Layer;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let fmt = tracing_subscriber::fmt::layer()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_filter(filter);
    let _ = tracing_subscriber::registry().with(fmt).with(AccessLog.with_filter(access_log_filter())).try_init();
}

/// Resolves on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match (signal(SignalKind::interrupt()), signal(SignalKind::terminate())) {
            (Ok(mut int), Ok(mut term)) => {
                tokio::select! {
                    _ = int.recv() => {}
                    _ = term.recv() => {}
                }
            }
            _ => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// Closes a session within `limit` (zenoh's close can block for seconds).
pub async fn close(session: zenoh::Session, limit: Duration) {
    let _ = tokio::time::timeout(limit, session.close()).await;
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as u64)
}

/// Microseconds since the Unix epoch.
pub fn now_us() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_micros() as u64)
}

/// The envelopes of one sender: its id, its session (when it started) and
/// its sequence numbers.
pub struct Outgoing {
    sender: String,
    session: u64,
    seq: u64,
}

impl Outgoing {
    /// For the sender `id`, in a session that starts now.
    pub fn new(id: &str) -> Outgoing {
        Outgoing { sender: id.to_string(), session: now_us(), seq: 0 }
    }

    /// `body` in the next envelope, encoded.
    pub fn wrap<T: Serialize>(&mut self, body: T) -> Result<Vec<u8>> {
        self.seq += 1;
        let e = Envelope {
            version: PROTOCOL_VERSION,
            sender: self.sender.clone(),
            session: self.session,
            seq: self.seq,
            timestamp_ms: now_ms(),
            body,
        };
        encode(&e).map_err(|e| anyhow!("cannot encode a message: {e}"))
    }
}

/// Why a message was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Why {
    /// It did not decode.
    Garbage,
    /// Its sender may not speak on its key (`trust::check_speaker`).
    Misattributed,
    /// Not newer than what its sender said there (`trust::Freshness`).
    Replayed,
    /// Not of this swarm.
    Mismatched,
    /// A step whose end is not the world's verdict (`iibt_swarm::end`).
    FalseEnd,
}

/// What arrives, checked before anyone acts on it: decoded, said by the
/// sender its key belongs to, newer than what that sender said there
/// before. What is dropped is counted by why and logged, at most once a
/// second.
#[derive(Default)]
pub struct Incoming {
    dropped: wire::Dropped,
    last_drop: Option<String>,
    fresh: Freshness,
    last_log: Option<Instant>,
    unlogged: u64,
}

impl Incoming {
    /// The message in `bytes` that arrived on `key` (a sample's or a
    /// reply's), or `None` (counted, logged) when it does not decode, its
    /// sender may not speak there, or it is not newer than the last one
    /// from that sender's session.
    pub fn open<T: DeserializeOwned + Said>(&mut self, key: &str, bytes: &[u8]) -> Option<Envelope<T>> {
        let e = match decode::<T>(bytes) {
            Ok(e) => e,
            Err(e) => {
                self.drop_message(Why::Garbage, key, &e.to_string());
                return None;
            }
        };
        if let Err(why) = check_speaker(key, &e.sender, &e.body) {
            self.drop_message(Why::Misattributed, key, &why);
            return None;
        }
        if let Err(why) = self.fresh.check(key, &e.sender, e.session, e.seq, now_us()) {
            self.drop_message(Why::Replayed, key, &why);
            return None;
        }
        Some(e)
    }

    /// What was dropped so far, with the access rules' denials in this
    /// process ([`denied`]).
    pub fn dropped(&self) -> wire::Dropped {
        wire::Dropped { denied: denied(), ..self.dropped.clone() }
    }

    /// Why the last message dropped was, with its key.
    pub fn last_drop(&self) -> Option<String> {
        self.last_drop.clone()
    }

    /// Counts and logs (rate-limited) a message that was dropped.
    pub fn drop_message(&mut self, why: Why, key: &str, text: &str) {
        self.last_drop = Some(format!("{key}: {text}"));
        let d = &mut self.dropped;
        *match why {
            Why::Garbage => &mut d.garbage,
            Why::Misattributed => &mut d.misattributed,
            Why::Replayed => &mut d.replayed,
            Why::Mismatched => &mut d.mismatched,
            Why::FalseEnd => &mut d.false_ends,
        } += 1;
        self.unlogged += 1;
        let now = Instant::now();
        if self.last_log.is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1)) {
            tracing::warn!("dropped {} message(s), the last on {key}: {text}", self.unlogged);
            self.unlogged = 0;
            self.last_log = Some(now);
        }
    }
}

/// Messages zenoh's access control denied in this process.
static DENIED: AtomicU64 = AtomicU64::new(0);

/// How many messages the access rules denied in this process so far, as
/// zenoh reported them to [`AccessLog`].
pub fn denied() -> u64 {
    DENIED.load(Ordering::Relaxed)
}

/// Where zenoh's access control says what it decided (at trace level).
const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";

/// A tracing layer that hears zenoh's access control decide: it counts
/// each message denied ([`denied`]) and says so on stderr, at most once a
/// second with the number since, so that a forger's attempts are seen
/// where they were stopped. Zenoh says a decision once per message and
/// subject (every certificate is one subject of its own:
/// `certs::access_control`), and also when it works out the permissions
/// of a key ahead of any message ("caching permissions"), which are not
/// denials and are skipped.
pub struct AccessLog;

struct Text(String);

impl tracing::field::Visit for Text {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

thread_local! {
    /// The key whose permissions zenoh is working out on this thread, and
    /// how many of its decisions are still to come.
    static CACHING: std::cell::RefCell<(String, u32)> = const { std::cell::RefCell::new((String::new(), 0)) };
}

/// The decisions zenoh makes when it caches a key's permissions: one per
/// message kind (`ALL` in certs.rs).
const CACHED_DECISIONS: u32 = 9;

static LAST_SAID: std::sync::Mutex<Option<(Instant, u64)>> = std::sync::Mutex::new(None);

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for AccessLog {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: tracing_subscriber::layer::Context<'_, S>) {
        let mut text = Text(String::new());
        event.record(&mut text);
        let t = text.0;
        if let Some(rest) = t
            .strip_prefix("ACL (ingress): caching permissions for `")
            .or_else(|| t.strip_prefix("ACL (egress): caching permissions for `"))
        {
            let key = rest.split('`').next().unwrap_or("").to_string();
            CACHING.with(|c| *c.borrow_mut() = (key, CACHED_DECISIONS));
            return;
        }
        let Some((who, what)) = t.split_once(" is unauthorized to ").or_else(|| t.split_once(" is authorized to "))
        else {
            return;
        };
        let denial = t.contains(" is unauthorized to ");
        let key = what.rsplit(" on ").next().unwrap_or("");
        let cached = t.starts_with("Using cached result: ");
        if !cached {
            let in_cache = CACHING.with(|c| {
                let mut c = c.borrow_mut();
                if c.1 > 0 && c.0 == key {
                    c.1 -= 1;
                    true
                } else {
                    c.1 = 0;
                    false
                }
            });
            if in_cache {
                return;
            }
        }
        if !denial {
            return;
        }
        let n = DENIED.fetch_add(1, Ordering::Relaxed) + 1;
        let now = Instant::now();
        let Ok(mut last) = LAST_SAID.lock() else { return };
        let since = match *last {
            Some((at, _)) if now.duration_since(at) < Duration::from_secs(1) => return,
            Some((_, then)) => n - then,
            None => n,
        };
        *last = Some((now, n));
        let who = who.trim_start_matches("Using cached result: ");
        let mut stamp = String::new();
        let _ = tracing_subscriber::fmt::time::FormatTime::format_time(
            &tracing_subscriber::fmt::time::SystemTime,
            &mut tracing_subscriber::fmt::format::Writer::new(&mut stamp),
        );
        // written here: an event sent from inside a layer would be dropped
        eprintln!(
            "{stamp}  WARN iibt::access: the access rules denied {since} message(s) ({n} in all), the last: {who} may not {what}"
        );
    }
}

/// The filter of [`AccessLog`]: zenoh's access control at trace level,
/// nothing else.
pub fn access_log_filter() -> tracing_subscriber::filter::Targets {
    tracing_subscriber::filter::Targets::new().with_target(ACL_TARGET, tracing::Level::TRACE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_listening_beyond_loopback_is_told_apart() {
        for open in ["tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/10.0.0.5:7447", "udp/0.0.0.0:7447"] {
            assert!(plain_beyond_loopback(open), "{open}");
        }
        for closed in ["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "tcp/localhost:7447", "tls/0.0.0.0:7447"] {
            assert!(!plain_beyond_loopback(closed), "{closed}");
        }
    }
}
