//! What the `iibt` daemons share beyond the command line: the conversions
//! between the engine's types and the wire's (`wire`).
#![deny(missing_docs)]

pub mod wire;
