//! What the `iibt` daemons share beyond the command line: the conversions
//! between the engine's types and the wire's (`wire`), and free ports for
//! daemons started together (`ports`).
#![deny(missing_docs)]

pub mod ports;
pub mod wire;
