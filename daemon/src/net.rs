//! What every Zenoh-speaking command shares: the session from the command
//! line (a zenoh JSON5 config taken as it is, endpoints and lease on top),
//! the tokio runtime, logging, the shutdown signal, and the envelope of
//! what it sends with the decode errors of what it receives.

use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context, Result};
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
        Ok(config)
    }

    /// Opens the session.
    pub async fn open(&self, default_mode: Mode) -> Result<zenoh::Session> {
        let config = self.config(default_mode)?;
        zenoh::open(config).await.map_err(|e| anyhow!("cannot open the zenoh session: {}", brief(&e)))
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
/// `warn,iibt=info`).
pub fn init_tracing(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .try_init();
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

/// The envelopes of one sender: its id and its sequence numbers.
pub struct Outgoing {
    sender: String,
    seq: u64,
}

impl Outgoing {
    /// For the sender `id`.
    pub fn new(id: &str) -> Outgoing {
        Outgoing { sender: id.to_string(), seq: 0 }
    }

    /// `body` in the next envelope, encoded.
    pub fn wrap<T: Serialize>(&mut self, body: T) -> Result<Vec<u8>> {
        self.seq += 1;
        let e = Envelope {
            version: PROTOCOL_VERSION,
            sender: self.sender.clone(),
            seq: self.seq,
            timestamp_ms: now_ms(),
            body,
        };
        encode(&e).map_err(|e| anyhow!("cannot encode a message: {e}"))
    }
}

/// Counts what could not be decoded and logs it, at most once a second.
#[derive(Default)]
pub struct Incoming {
    /// Messages dropped since the start.
    pub errors: u64,
    last_log: Option<Instant>,
    unlogged: u64,
}

impl Incoming {
    /// The message in `bytes`, or `None` (counted, logged) when it is not one.
    pub fn open<T: DeserializeOwned>(&mut self, key: &str, bytes: &[u8]) -> Option<Envelope<T>> {
        match decode::<T>(bytes) {
            Ok(e) => Some(e),
            Err(e) => {
                self.drop_message(key, &e.to_string());
                None
            }
        }
    }

    /// A robot's message from its own key (`.../robot/<id>/<topic>`):
    /// one that names another robot than its key is counted and dropped.
    pub fn open_own<T: DeserializeOwned>(&mut self, key: &str, bytes: &[u8], robot: impl Fn(&T) -> &str) -> Option<T> {
        let e = self.open::<T>(key, bytes)?;
        let named = robot(&e.body);
        if key.rsplit('/').nth(1) != Some(named) {
            let why = format!("a message of {named:?} on another robot's key");
            self.drop_message(key, &why);
            return None;
        }
        Some(e.body)
    }

    /// Counts and logs (rate-limited) a message that was dropped.
    pub fn drop_message(&mut self, key: &str, why: &str) {
        self.errors += 1;
        self.unlogged += 1;
        let now = Instant::now();
        if self.last_log.is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1)) {
            tracing::warn!("dropped {} message(s) that did not decode, the last on {key}: {why}", self.unlogged);
            self.unlogged = 0;
            self.last_log = Some(now);
        }
    }
}
