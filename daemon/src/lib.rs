//! What the `iibt` command shares with its tests beyond the command line:
//! free ports for daemons started together (`ports`). The protocol the
//! daemons drive is the `iibt-swarm` crate.
#![deny(missing_docs)]

pub mod ports;
