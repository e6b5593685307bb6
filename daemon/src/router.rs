//! `iibt router`: a Zenoh router and nothing else, for a host whose
//! daemons link to it (one per host, the hosts' routers linked to each
//! other) or for a swarm whose links do not form a full mesh: peers and
//! clients that reach the router hear each other through it. It takes the
//! same Zenoh options as every daemon (`--zenoh FILE`, `--listen`,
//! `--connect`; TLS and access control from `iibt certs` included) and
//! runs until SIGINT or SIGTERM. `deploy/router.json5` is a per-host
//! configuration to start from.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{anyhow, Result};

use crate::net::{self, Mode, ZenohArgs};

/// Arguments of `iibt router`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    zenoh: ZenohArgs,
}

/// Runs `iibt router`.
pub fn run(args: &Args) -> Result<ExitCode> {
    net::init_tracing("warn,iibt=info");
    let mut zenoh = args.zenoh.clone();
    zenoh.mode = Some(zenoh.mode.unwrap_or(Mode::Router));
    if zenoh.listen.is_empty() && zenoh.zenoh.is_none() {
        return Err(crate::error::BadInput(
            "iibt router needs an endpoint to listen on: --listen tcp/ADDRESS:PORT (or a --zenoh file with one)".into(),
        )
        .into());
    }
    net::runtime()?
        .block_on(async {
            let session = zenoh.open(Mode::Router).await?;
            tracing::info!("router {} up, listening on {:?}", session.zid(), zenoh.listen);
            net::shutdown_signal().await;
            tracing::info!("router shutting down");
            net::close(session, Duration::from_secs(2)).await;
            Ok::<_, anyhow::Error>(())
        })
        .map_err(|e| anyhow!("iibt router: {e:#}"))?;
    Ok(ExitCode::SUCCESS)
}
