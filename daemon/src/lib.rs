//! The `iibt` command as a library: [`main`] is the `iibt` binary, and
//! [`main_with`] the same command with the user's leaves, predicates and
//! task models on every robot. Also what the command shares with its
//! tests: free ports for daemons started together ([`ports`]). The
//! protocol the daemons drive is the `iibt-swarm` crate.
#![deny(missing_docs)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod bench;
mod certs;
mod chaos;
mod ctl;
mod error;
mod faultbench;
mod infer;
mod launch;
mod load;
mod net;
pub mod ports;
mod progress;
mod report;
mod robotd;
mod router;
mod run;
mod runfile;
mod scalebench;
mod sim;
mod swarmbench;
mod tree;
mod worldd;

use error::BadInput;
use iibt::robot::Extensions;

/// Interactive Inference Behavior Trees: active-inference decisions for robot
/// teams.
#[derive(Parser, Debug)]
#[command(name = "iibt", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Score a model file's policies by expected free energy (Algorithm 2)
    /// and print the posterior over policies.
    Infer(infer::Args),
    /// Behavior trees in BehaviorTree.CPP v4 XML: run, stats, show, model.
    Tree(tree::Args),
    /// Run a scenario's world and robots in one process, deterministically.
    Sim(sim::Args),
    /// Run a scenario's swarm on this machine: the world daemon and one
    /// robot daemon per robot, over Zenoh on loopback. Plain TCP unless
    /// --secure: whoever reaches its port can command the swarm.
    Run(run::Args),
    /// Query and steer a running swarm: status, robot, world, obstacle,
    /// battery, waypoint, pause, resume, watch.
    Ctl(ctl::Args),
    /// One robot of a scenario as a daemon on Zenoh.
    Robot(robotd::Args),
    /// The scenario's world as a daemon on Zenoh.
    World(worldd::Args),
    /// A Zenoh router and nothing else: one per host, or the hub of a swarm
    /// whose links do not form a full mesh.
    Router(router::Args),
    /// A certificate authority, one certificate per daemon and each one's
    /// zenoh configuration: mutual TLS and access control by common name.
    Certs(certs::Args),
    /// Benchmarks: `coord` (coordination quality against a centralized
    /// controller), `latency`, `kill` and `cpu` (the swarm over Zenoh),
    /// `faults` (the protocol under seeded faults, in process), `scale`
    /// (a robot's tick against the team's size).
    Bench(bench::Args),
    /// The seeded fault suite over real daemons (kills, stops, world
    /// restarts, partitions, a partial mesh, packet loss) and the
    /// invariants checked after every run.
    Chaos(chaos::Args),
}

/// The `iibt` command: parses the command line and runs it.
pub fn main() -> ExitCode {
    main_with(Extensions::default())
}

/// The `iibt` command with the user's leaves, predicates and task models
/// on every robot it builds (`iibt sim`, `iibt run`, `iibt robot`): a
/// binary of one's own whose `main` calls this is a whole `iibt` for
/// one's own robots (examples/docking, docs/EMBEDDING.md). `iibt run`
/// starts its daemons from that same binary, so they have them too.
pub fn main_with(ext: Extensions) -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Infer(args) => infer::run(&args),
        Command::Tree(args) => tree::run(&args),
        Command::Sim(args) => sim::run(&args, &ext),
        Command::Bench(args) => bench::run(&args),
        Command::Run(args) => run::run(&args, &ext),
        Command::Ctl(args) => ctl::run(&args),
        Command::Robot(args) => robotd::run(&args, &ext),
        Command::World(args) => worldd::run(&args),
        Command::Certs(args) => certs::run(&args),
        Command::Router(args) => router::run(&args),
        Command::Chaos(args) => chaos::run(&args),
    };
    match result {
        Ok(code) => code,
        // `iibt sim ... | head`: the reader left, nothing more to say
        Err(err)
            if err.chain().any(|e| {
                e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) =>
        {
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("error: {err:#}");
            if err.chain().any(|e| e.is::<BadInput>()) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
