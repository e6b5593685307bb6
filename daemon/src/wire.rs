//! The edge between the engine's types (`iibt`) and the wire's
//! (`iibt_proto::messages`): what the robot and world daemons publish and
//! read. Conversions from the wire check what they get (a cell outside
//! the map, a robot that is not in the team, an unknown action) and say
//! so; nothing from the network can panic here.

use iibt::node::Intention;
use iibt::world::{Action, Move, Object, Observation, Place};
use iibt_proto::messages as wire;

/// Why a message from the wire does not fit this swarm.
#[derive(Debug, PartialEq, Eq)]
pub struct Mismatch(pub String);

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Mismatch {}

fn cell(c: u32, cells: usize, what: &str) -> Result<usize, Mismatch> {
    let c = c as usize;
    if c < cells {
        Ok(c)
    } else {
        Err(Mismatch(format!("{what}: cell {c} is not on the map of {cells} cells")))
    }
}

fn robot_index(ids: &[String], id: &str, what: &str) -> Result<usize, Mismatch> {
    ids.iter().position(|r| r == id).ok_or_else(|| Mismatch(format!("{what}: no robot {id:?} in this swarm")))
}

/// A robot's intention for the wire, decided for world step `tick`, with
/// the largest Q of its decision and its goal.
pub fn intention_out(i: &Intention, tick: u64, top: Vec<(String, f64)>, goal: Option<usize>) -> wire::Intention {
    wire::Intention {
        robot: i.robot.clone(),
        tick,
        policy: i.policy.clone(),
        factors: i.factors.clone(),
        steps: i.steps.clone(),
        top,
        goal: goal.map(|g| g as u32),
    }
}

/// A peer's intention from the wire; its steps must name one action per
/// factor.
pub fn intention_in(w: wire::Intention) -> Result<Intention, Mismatch> {
    if let Some(t) = w.steps.iter().position(|s| s.len() != w.factors.len()) {
        return Err(Mismatch(format!(
            "intention of {}: step {t} has {} actions for {} factors",
            w.robot,
            w.steps[t].len(),
            w.factors.len()
        )));
    }
    Ok(Intention { robot: w.robot, policy: w.policy, factors: w.factors, steps: w.steps })
}

/// An action for the wire.
pub fn action_out(a: &Action) -> wire::Action {
    match a {
        Action::Move(m) => wire::Action::Move(m.name().to_string()),
        Action::Pick(o) => wire::Action::Pick(o.clone()),
        Action::Place => wire::Action::Place,
        Action::PlaceOn(o) => wire::Action::PlaceOn(o.clone()),
        Action::Charge => wire::Action::Charge,
    }
}

/// An action from the wire.
pub fn action_in(a: wire::Action) -> Result<Action, Mismatch> {
    Ok(match a {
        wire::Action::Move(m) => Action::Move(
            Move::from_name(&m)
                .ok_or_else(|| Mismatch(format!("action: {m:?} is not up, down, left, right or wait")))?,
        ),
        wire::Action::Pick(o) => Action::Pick(o),
        wire::Action::Place => Action::Place,
        wire::Action::PlaceOn(o) => Action::PlaceOn(o),
        wire::Action::Charge => Action::Charge,
    })
}

fn place_out(p: &Place, ids: &[String]) -> wire::Place {
    match p {
        Place::Cell(c) => wire::Place::Cell(*c as u32),
        Place::Held(i) => wire::Place::Held(ids.get(*i).cloned().unwrap_or_else(|| format!("robot {i}"))),
        Place::On(o) => wire::Place::On(o.clone()),
    }
}

fn place_in(p: wire::Place, ids: &[String], cells: usize) -> Result<Place, Mismatch> {
    Ok(match p {
        wire::Place::Cell(c) => Place::Cell(cell(c, cells, "object")?),
        wire::Place::Held(id) => Place::Held(robot_index(ids, &id, "object")?),
        wire::Place::On(o) => Place::On(o),
    })
}

/// The world's observation of one robot for the wire (robots by id; its
/// own waypoints under the empty id).
pub fn observation_out(o: &Observation, ids: &[String]) -> wire::Observation {
    let id = |i: usize| ids.get(i).cloned().unwrap_or_else(|| format!("robot {i}"));
    wire::Observation {
        tick: o.step,
        own: o.own as u32,
        peers: o.peers.iter().map(|&(j, c)| (id(j), c as u32)).collect(),
        obstacles: o.obstacles.iter().map(|&c| c as u32).collect(),
        battery: o.battery,
        holding: o.holding.clone(),
        objects: o.objects.iter().map(|x| (x.name.clone(), place_out(&x.at, ids))).collect(),
        waypoints: o
            .peer_waypoints
            .iter()
            .map(|(j, w)| (id(*j), w.iter().map(|&c| c as u32).collect()))
            .chain(std::iter::once((String::new(), o.waypoints.iter().map(|&c| c as u32).collect())))
            .collect(),
    }
}

/// An observation from the wire on a map of `cells` cells, robots by
/// index in `ids`. The wire names the robot's own waypoints under the
/// empty id.
pub fn observation_in(w: wire::Observation, ids: &[String], cells: usize) -> Result<Observation, Mismatch> {
    let mut peers = Vec::with_capacity(w.peers.len());
    for (id, c) in w.peers {
        peers.push((robot_index(ids, &id, "observation")?, cell(c, cells, "observation")?));
    }
    let cells_of = |v: Vec<u32>| v.into_iter().map(|c| cell(c, cells, "observation")).collect::<Result<Vec<_>, _>>();
    let mut own_waypoints = Vec::new();
    let mut peer_waypoints = Vec::new();
    for (id, v) in w.waypoints {
        if id.is_empty() {
            own_waypoints = cells_of(v)?;
        } else {
            peer_waypoints.push((robot_index(ids, &id, "observation")?, cells_of(v)?));
        }
    }
    let mut objects = Vec::with_capacity(w.objects.len());
    for (name, p) in w.objects {
        objects.push(Object { at: place_in(p, ids, cells)?, name });
    }
    Ok(Observation {
        step: w.tick,
        own: cell(w.own, cells, "observation")?,
        peers,
        obstacles: cells_of(w.obstacles)?,
        battery: w.battery,
        holding: w.holding,
        waypoints: own_waypoints,
        objects,
        peer_waypoints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> Vec<String> {
        vec!["r1".into(), "r2".into()]
    }

    #[test]
    fn observations_and_actions_cross_the_wire_unchanged() {
        let o = Observation {
            step: 4,
            own: 29,
            peers: vec![(1, 8)],
            obstacles: vec![30],
            battery: 15.0,
            holding: Some("bottle".into()),
            waypoints: vec![4],
            objects: vec![
                Object { name: "bottle".into(), at: Place::Held(0) },
                Object { name: "plate".into(), at: Place::Cell(12) },
            ],
            peer_waypoints: vec![(1, vec![35])],
        };
        let back = observation_in(observation_out(&o, &ids()), &ids(), 49).unwrap();
        assert_eq!(back, o);
        for a in
            [Action::Move(Move::Left), Action::Pick("plate".into()), Action::PlaceOn("plate".into()), Action::Charge]
        {
            assert_eq!(action_in(action_out(&a)).unwrap(), a);
        }
        let i = Intention {
            robot: "r1".into(),
            policy: "p".into(),
            factors: vec!["r1".into(), "r2".into()],
            steps: vec![vec!["up".into(), "wait".into()]],
        };
        let w = intention_out(&i, 3, vec![("p".into(), 0.9)], Some(24));
        assert_eq!((w.tick, w.goal), (3, Some(24)));
        assert_eq!(intention_in(w).unwrap(), i);
    }

    #[test]
    fn what_does_not_fit_the_swarm_is_named() {
        let mut w = observation_out(
            &Observation {
                step: 1,
                own: 0,
                peers: vec![(1, 2)],
                obstacles: vec![],
                battery: 1.0,
                holding: None,
                waypoints: vec![],
                objects: vec![],
                peer_waypoints: vec![],
            },
            &ids(),
        );
        w.own = 99;
        assert_eq!(
            observation_in(w.clone(), &ids(), 49).unwrap_err().0,
            "observation: cell 99 is not on the map of 49 cells"
        );
        w.own = 0;
        w.peers = vec![("r9".into(), 2)];
        assert!(observation_in(w, &ids(), 49).unwrap_err().0.contains("no robot \"r9\""));
        assert!(action_in(wire::Action::Move("fly".into())).unwrap_err().0.contains("\"fly\""));
        let bad = wire::Intention {
            robot: "r2".into(),
            tick: 0,
            policy: "x".into(),
            factors: vec!["r1".into(), "r2".into()],
            steps: vec![vec!["up".into()]],
            top: vec![],
            goal: None,
        };
        assert!(intention_in(bad).unwrap_err().0.contains("step 0 has 1 actions for 2 factors"));
    }
}
