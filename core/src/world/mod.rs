//! The grid world: the map, robots with batteries, objects, goals and
//! waypoints, events, and `World::step`, deterministic for a seed.

mod map;
mod step;

pub use map::{generate, Map, MapError, MapStyle, Move, Neighbours, Station};
pub use step::{
    Action, Battery, Body, Event, Object, Observation, Place, RestoreError, Sensors, Snapshot, Violation, World,
    WorldEvent,
};
