//! The grid world: the map, robots with batteries, objects, goals and
//! waypoints, events, and `World::step`, deterministic for a seed.

mod grid;
mod step;

pub use grid::{generate, Grid, MapError, MapStyle, Move};
pub use step::{
    Action, Battery, Body, Event, Object, Observation, Place, RestoreError, Sensors, Snapshot, Violation, World,
    WorldEvent,
};
