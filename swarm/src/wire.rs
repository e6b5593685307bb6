//! The edge between the engine's types (`iibt`) and the wire's
//! (`iibt_proto::messages`): what the robot and world daemons publish and
//! read. Conversions from the wire check what they get (a cell outside
//! the map, a robot that is not in the team, an unknown action) and say
//! so; nothing from the network can panic here.

use iibt::node::{DecisionTrace, Intention, Meaning, Outcome, Sparse};
use iibt::world::{Action, Event, Map, Move, Object, Observation, Place, Violation, WorldEvent};
use iibt_proto::messages as wire;

/// Why a message from the wire does not fit this swarm.
#[derive(Clone, Debug, PartialEq, Eq)]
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

/// [`robot_index`], looking at `next` first and moving it past what it
/// found: a list in the team's order (the world's, of every peer) is found
/// in one pass, not one search each (a team's ids are unique).
fn robot_index_from(ids: &[String], id: &str, next: &mut usize, what: &str) -> Result<usize, Mismatch> {
    let k = if ids.get(*next).is_some_and(|r| r == id) { *next } else { robot_index(ids, id, what)? };
    *next = k + 1;
    Ok(k)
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
        parts: i.parts.iter().map(meaning_out).collect(),
        assigned: i.assigned.map(|g| g as u32),
    }
}

/// A peer's intention from the wire; its steps must name one action per
/// factor, its parts (if any) say what each factor's part is for, with
/// cells of a map of `cells` cells.
pub fn intention_in(w: wire::Intention, cells: usize) -> Result<Intention, Mismatch> {
    if let Some(t) = w.steps.iter().position(|s| s.len() != w.factors.len()) {
        return Err(Mismatch(format!(
            "intention of {}: step {t} has {} actions for {} factors",
            w.robot,
            w.steps[t].len(),
            w.factors.len()
        )));
    }
    if !w.parts.is_empty() && w.parts.len() != w.factors.len() {
        return Err(Mismatch(format!(
            "intention of {}: {} parts for {} factors",
            w.robot,
            w.parts.len(),
            w.factors.len()
        )));
    }
    let parts = w.parts.iter().map(|m| meaning_in(m, cells)).collect::<Result<_, _>>()?;
    let assigned = match w.assigned {
        Some(g) if g as usize >= cells => {
            return Err(Mismatch(format!(
                "intention of {}: assigned goal cell {g}, off the map of {cells} cells",
                w.robot
            )))
        }
        g => g.map(|g| g as usize),
    };
    Ok(Intention { robot: w.robot, policy: w.policy, factors: w.factors, steps: w.steps, parts, assigned })
}

/// What a part is for, for the wire.
pub fn meaning_out(m: &Meaning) -> wire::Meaning {
    match m {
        Meaning::Unknown => wire::Meaning::Unknown,
        Meaning::Goal { goal, rank, waits, via } => wire::Meaning::Goal {
            goal: *goal as u32,
            rank: *rank as u32,
            waits: *waits as u32,
            via: via.map(|v| v as u32),
        },
        Meaning::Waypoint { waypoint } => wire::Meaning::Waypoint(*waypoint as u32),
        Meaning::Charger { charger } => wire::Meaning::Charger(*charger as u32),
        Meaning::Aside { cell, hold } => wire::Meaning::Aside { cell: *cell as u32, hold: *hold as u32 },
        Meaning::Wait => wire::Meaning::Wait,
        Meaning::Stop => wire::Meaning::Stop,
    }
}

/// What a part is for, from the wire: its cells on a map of `cells`.
pub fn meaning_in(m: &wire::Meaning, cells: usize) -> Result<Meaning, Mismatch> {
    let cell = |c: u32| {
        let c = c as usize;
        if c < cells {
            Ok(c)
        } else {
            Err(Mismatch(format!("a policy's part names cell {c}, off the map of {cells} cells")))
        }
    };
    Ok(match m {
        wire::Meaning::Unknown => Meaning::Unknown,
        wire::Meaning::Goal { goal, rank, waits, via } => Meaning::Goal {
            goal: cell(*goal)?,
            rank: *rank as usize,
            waits: *waits as usize,
            via: via.map(cell).transpose()?,
        },
        wire::Meaning::Waypoint(w) => Meaning::Waypoint { waypoint: cell(*w)? },
        wire::Meaning::Charger(c) => Meaning::Charger { charger: cell(*c)? },
        wire::Meaning::Aside { cell: c, hold } => Meaning::Aside { cell: cell(*c)?, hold: *hold as usize },
        wire::Meaning::Wait => Meaning::Wait,
        wire::Meaning::Stop => Meaning::Stop,
    })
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
    let mut next = 0;
    for (id, c) in w.peers {
        peers.push((robot_index_from(ids, &id, &mut next, "observation")?, cell(c, cells, "observation")?));
    }
    let cells_of = |v: Vec<u32>| v.into_iter().map(|c| cell(c, cells, "observation")).collect::<Result<Vec<_>, _>>();
    let mut own_waypoints = Vec::new();
    let mut peer_waypoints = Vec::new();
    let mut next = 0;
    for (id, v) in w.waypoints {
        if id.is_empty() {
            own_waypoints = cells_of(v)?;
        } else {
            peer_waypoints.push((robot_index_from(ids, &id, &mut next, "observation")?, cells_of(v)?));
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

/// A world event for the wire, robots named by `ids`, places by `map`.
pub fn event_out(e: &WorldEvent, tick: u64, ids: &[String], map: &Map) -> wire::WorldEvent {
    let id = |i: usize| ids.get(i).cloned().unwrap_or_else(|| format!("robot {i}"));
    let kind = match e {
        WorldEvent::Applied(Event::AddObstacle(p)) => wire::EventKind::ObstacleAdded(*p as u32),
        WorldEvent::Applied(Event::RemoveObstacle(p)) => wire::EventKind::ObstacleRemoved(*p as u32),
        WorldEvent::Applied(Event::SetBattery(i, level)) => {
            wire::EventKind::BatterySet { robot: id(*i), level: *level }
        }
        WorldEvent::Applied(Event::AddWaypoint(i, p)) => {
            wire::EventKind::WaypointAdded { robot: id(*i), cell: *p as u32 }
        }
        WorldEvent::Applied(Event::MoveObject(o, p)) => {
            wire::EventKind::ObjectMoved { object: o.clone(), cell: *p as u32 }
        }
        WorldEvent::Rejected(i, v) => wire::EventKind::Rejected { robot: id(*i), why: format!("{v:?}") },
        WorldEvent::BatteryLow(i) => wire::EventKind::BatteryLow(id(*i)),
        WorldEvent::Waypoint(i, p) => wire::EventKind::WaypointReached { robot: id(*i), cell: *p as u32 },
    };
    wire::WorldEvent { tick, text: e.describe(ids, map), kind }
}

/// A world event from the wire (`None`: pause and resume, which are not
/// the world's own events).
pub fn event_in(w: &wire::WorldEvent, ids: &[String], cells: usize) -> Result<Option<WorldEvent>, Mismatch> {
    let r = |id: &str| robot_index(ids, id, "event");
    let c = |p: u32| cell(p, cells, "event");
    Ok(Some(match &w.kind {
        wire::EventKind::ObstacleAdded(p) => WorldEvent::Applied(Event::AddObstacle(c(*p)?)),
        wire::EventKind::ObstacleRemoved(p) => WorldEvent::Applied(Event::RemoveObstacle(c(*p)?)),
        wire::EventKind::BatterySet { robot, level } => WorldEvent::Applied(Event::SetBattery(r(robot)?, *level)),
        wire::EventKind::WaypointAdded { robot, cell: p } => WorldEvent::Applied(Event::AddWaypoint(r(robot)?, c(*p)?)),
        wire::EventKind::ObjectMoved { object, cell: p } => {
            WorldEvent::Applied(Event::MoveObject(object.clone(), c(*p)?))
        }
        wire::EventKind::Rejected { robot, why } => {
            let v = match why.as_str() {
                "OffGrid" => Violation::OffGrid,
                "Obstacle" => Violation::Obstacle,
                "Vertex" => Violation::Vertex,
                "Edge" => Violation::Edge,
                "Invalid" => Violation::Invalid,
                other => return Err(Mismatch(format!("event: {other:?} is not a violation"))),
            };
            WorldEvent::Rejected(r(robot)?, v)
        }
        wire::EventKind::BatteryLow(robot) => WorldEvent::BatteryLow(r(robot)?),
        wire::EventKind::WaypointReached { robot, cell: p } => WorldEvent::Waypoint(r(robot)?, c(*p)?),
        wire::EventKind::Paused | wire::EventKind::Resumed => return Ok(None),
    }))
}

/// A sparse vector for the wire: its [`wire::Decision::ENTRIES`] largest
/// entries where it has more, in index order.
/// (A node's own traces keep no more already, `node::TRACE_ENTRIES`.)
pub fn sparse(v: &Sparse) -> wire::Sparse {
    let entries = if v.entries.len() > wire::Decision::ENTRIES {
        let mut kept = v.clone();
        kept.keep_largest(wire::Decision::ENTRIES);
        kept.entries
    } else {
        v.entries.clone()
    };
    wire::Sparse { len: v.len as u32, entries: entries.into_iter().map(|(k, x)| (k as u32, x)).collect() }
}

fn sparse_in(s: &wire::Sparse, max_len: usize) -> Sparse {
    // no longer than a modality can be: a bad message gets no more
    let len = (s.len as usize).min(max_len);
    let entries = s.entries.iter().map(|&(k, x)| (k as usize, x)).filter(|&(k, x)| k < len && x != 0.0).collect();
    Sparse { len, entries }
}

/// A decision trace for the wire: the `TOP` most probable candidates (the
/// chosen one among them) in their own order, C and L sparse.
pub fn decision_out(t: &DecisionTrace) -> wire::Decision {
    let qs: Vec<f64> = (0..t.candidates.len()).map(|k| t.q.get(k).copied().unwrap_or(0.0)).collect();
    let mut by_q: Vec<usize> = (0..t.candidates.len()).collect();
    by_q.sort_by(|&a, &b| qs[b].total_cmp(&qs[a]));
    let chosen = t.candidates.iter().position(|c| *c == t.chosen);
    let mut keep: Vec<usize> = by_q.into_iter().take(wire::Decision::TOP).collect();
    if let Some(c) = chosen.filter(|c| !keep.contains(c)) {
        keep.pop();
        keep.push(c);
    }
    // in the candidates' own order, as the report draws them
    keep.sort_unstable();
    let q: Vec<(String, f64)> = keep.iter().map(|&k| (t.candidates[k].clone(), qs[k])).collect();
    let p = chosen.map_or(0.0, |c| qs[c]);
    wire::Decision {
        node: t.task.clone(),
        policy: t.chosen.clone(),
        p,
        outcome: match t.outcome {
            Outcome::Execute => wire::Outcome::Execute,
            Outcome::Wait => wire::Outcome::Wait,
            Outcome::Stop => wire::Outcome::Stop,
            Outcome::Timeout => wire::Outcome::Timeout,
            Outcome::Hold => wire::Outcome::Hold,
        },
        top: q,
        candidates: t.candidates.len() as u32,
        rounds: t.rounds as u32,
        holds: t.holds.clone(),
        c: t.c.iter().map(sparse).collect(),
        l: t.l.iter().map(sparse).collect(),
        f: t.f,
        own: meaning_out(&t.own),
    }
}

/// A decision trace from the wire, at `at_ms`: its candidates are the
/// ones the wire carries; C and L of at most `max_len` outcomes per
/// modality (a modality of a map has at most its cells).
pub fn decision_in(d: &wire::Decision, at_ms: u64, max_len: usize) -> DecisionTrace {
    let expand = |v: &[wire::Sparse]| v.iter().map(|s| sparse_in(s, max_len)).collect();
    DecisionTrace {
        task: d.node.clone(),
        at_ms,
        c: expand(&d.c),
        l: expand(&d.l),
        holds: d.holds.clone(),
        candidates: d.top.iter().map(|(c, _)| c.clone()).collect(),
        q: d.top.iter().map(|(_, q)| *q).collect(),
        chosen: d.policy.clone(),
        rounds: d.rounds as usize,
        f: d.f,
        // a part naming a cell off the map is reported as not said
        own: meaning_in(&d.own, max_len).unwrap_or_default(),
        outcome: match d.outcome {
            wire::Outcome::Execute => Outcome::Execute,
            wire::Outcome::Wait => Outcome::Wait,
            wire::Outcome::Stop => Outcome::Stop,
            wire::Outcome::Timeout => Outcome::Timeout,
            wire::Outcome::Hold => Outcome::Hold,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids() -> Vec<String> {
        vec!["r1".into(), "r2".into()]
    }

    #[test]
    fn peers_are_found_in_any_order() {
        let ids: Vec<String> = ["r1", "r2", "r3", "r4"].map(String::from).to_vec();
        let o = |peers: &[&str]| wire::Observation {
            tick: 0,
            own: 0,
            peers: peers.iter().map(|p| (p.to_string(), 1)).collect(),
            obstacles: vec![],
            battery: 100.0,
            holding: None,
            objects: vec![],
            waypoints: peers.iter().map(|p| (p.to_string(), vec![2])).collect(),
        };
        for (peers, want) in [(&["r2", "r3", "r4"][..], vec![1, 2, 3]), (&["r4", "r1", "r3"], vec![3, 0, 2])] {
            let got = observation_in(o(peers), &ids, 9).unwrap();
            assert_eq!(got.peers.iter().map(|p| p.0).collect::<Vec<_>>(), want);
            assert_eq!(got.peer_waypoints.iter().map(|p| p.0).collect::<Vec<_>>(), want);
        }
        assert!(observation_in(o(&["r2", "r9"]), &ids, 9).unwrap_err().0.contains("no robot \"r9\""));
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
            parts: vec![Meaning::Goal { goal: 24, rank: 1, waits: 2, via: Some(3) }, Meaning::Wait],
            assigned: Some(31),
        };
        let w = intention_out(&i, 3, vec![("p".into(), 0.9)], Some(24));
        assert_eq!((w.tick, w.goal, w.assigned), (3, Some(24), Some(31)));
        assert_eq!(intention_in(w.clone(), 49).unwrap(), i);
        let off = wire::Intention { parts: vec![wire::Meaning::Waypoint(49), wire::Meaning::Wait], ..w.clone() };
        assert!(intention_in(off, 49).unwrap_err().0.contains("cell 49, off the map"));
        let astray = wire::Intention { assigned: Some(49), ..w.clone() };
        assert!(intention_in(astray, 49).unwrap_err().0.contains("assigned goal cell 49, off the map"));
        let short = wire::Intention { parts: vec![wire::Meaning::Wait], ..w };
        assert!(intention_in(short, 49).unwrap_err().0.contains("1 parts for 2 factors"));
    }

    #[test]
    fn events_and_decisions_cross_the_wire() {
        let events = [
            WorldEvent::Applied(Event::AddObstacle(30)),
            WorldEvent::Applied(Event::SetBattery(1, 15.0)),
            WorldEvent::Rejected(0, Violation::Vertex),
            WorldEvent::Waypoint(1, 4),
            WorldEvent::BatteryLow(0),
        ];
        for e in events {
            let w = event_out(&e, 3, &ids(), &Map::empty(7, 7));
            assert_eq!(w.text, e.describe(&ids(), &Map::empty(7, 7)));
            assert_eq!(event_in(&w, &ids(), 49).unwrap(), Some(e));
        }
        let t = DecisionTrace {
            task: "navigate".into(),
            at_ms: 300,
            c: vec![Sparse::from_dense(&[0.0, 1.0, 0.0])],
            l: vec![Sparse::from_dense(&[0.0; 3])],
            holds: vec!["at_goal".into()],
            candidates: (0..30).map(|k| format!("pi{k}")).collect(),
            q: (0..30).map(|k| if k == 29 { 0.0001 } else { 1.0 / 30.0 }).collect(),
            chosen: "pi29".into(),
            own: Meaning::Goal { goal: 24, rank: 0, waits: 1, via: None },
            rounds: 1,
            f: 1.25,
            outcome: Outcome::Execute,
        };
        let w = decision_out(&t);
        assert_eq!((w.top.len(), w.candidates), (wire::Decision::TOP, 30));
        assert!(w.top.iter().any(|(c, _)| c == "pi29"), "the chosen one is kept");
        let back = decision_in(&w, 300, 49);
        assert_eq!((back.c, back.l, back.chosen, back.holds, back.own), (t.c, t.l, t.chosen, t.holds, t.own));
    }

    #[test]
    fn a_modality_of_a_large_map_keeps_its_most_preferred_entries() {
        // C over the warehouse's 38756 cells: the pull towards a goal
        let n = 38_756;
        let c = Sparse { len: n, entries: (0..n).map(|k| (k, -((k as f64 - 500.0).abs()))).collect() };
        let w = sparse(&c);
        assert_eq!((w.len, w.entries.len()), (n as u32, wire::Decision::ENTRIES));
        assert_eq!(wire::Decision::ENTRIES, iibt::node::TRACE_ENTRIES, "a node's trace fits a message");
        assert!(w.entries.windows(2).all(|p| p[0].0 < p[1].0), "in index order");
        let least = w.entries.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
        let dropped = c.entries.iter().filter(|e| !w.entries.iter().any(|k| k.0 as usize == e.0)).map(|e| e.1);
        assert!(dropped.fold(f64::NEG_INFINITY, f64::max) <= least, "the largest kept");
        assert!(w.entries.iter().any(|e| e.0 == 500));
        assert!(postcard::to_allocvec(&w).unwrap().len() < 16 * 1024, "fits a message");
        let small = Sparse { len: 49, entries: vec![(3, 1.0), (24, -2.0)] };
        assert_eq!(sparse(&small).entries, vec![(3, 1.0), (24, -2.0)], "a small one whole");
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
            parts: vec![],
            assigned: None,
        };
        assert!(intention_in(bad, 49).unwrap_err().0.contains("step 0 has 1 actions for 2 factors"));
    }
}
