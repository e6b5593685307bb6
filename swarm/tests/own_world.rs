//! Another simulator as the world: a world written from the wire contract
//! alone (docs/WORLD_PROTOCOL.md), without `iibt::world` or the world
//! machine, drives the robots' own machines over a station graph. What it
//! knows: its roadmap, where each robot stands, the moves' names
//! (`to_<station>`, `wait`), and the lockstep (an observation of step t to
//! every robot, their action requests of step t, then the step).

use std::collections::BTreeMap;
use std::path::Path;

use iibt::bt::Forest;
use iibt::robot::{Robot, DEFAULT_TREE};
use iibt::scenario::Scenario;
use iibt_proto::messages as wire;
use iibt_swarm::robot::{Driver, Outputs};

fn stations() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/stations.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    Scenario::parse(&text, &path.display().to_string(), &mut |p| Err(format!("no map {p}"))).unwrap()
}

/// The world of this test: a roadmap and where the robots are.
struct Roadmap {
    edges: Vec<(u32, u32)>,
    closed: Vec<u32>,
    at: BTreeMap<String, u32>,
}

impl Roadmap {
    fn observation(&self, tick: u64, id: &str) -> wire::Observation {
        wire::Observation {
            tick,
            own: self.at[id],
            peers: self.at.iter().filter(|(p, _)| *p != id).map(|(p, &c)| (p.clone(), c)).collect(),
            obstacles: self.closed.clone(),
            battery: 100.0,
            holding: None,
            objects: vec![],
            waypoints: vec![],
        }
    }

    /// Carries out one step's moves; returns the rejected ones.
    fn step(&mut self, actions: &BTreeMap<String, Option<wire::Action>>) -> usize {
        let mut next = self.at.clone();
        let mut rejected = 0;
        for (id, action) in actions {
            let from = self.at[id];
            let to = match action {
                Some(wire::Action::Move(m)) if m == "wait" => from,
                Some(wire::Action::Move(m)) => match m.strip_prefix("to_").and_then(|s| s.parse::<u32>().ok()) {
                    Some(q) if q == from || self.edges.iter().any(|&e| e == (from, q) || e == (q, from)) => q,
                    _ => {
                        rejected += 1;
                        from
                    }
                },
                _ => from,
            };
            if self.closed.contains(&to) && to != from {
                rejected += 1;
                continue;
            }
            next.insert(id.clone(), to);
        }
        let mut cells: Vec<u32> = next.values().copied().collect();
        cells.sort_unstable();
        cells.dedup();
        assert_eq!(cells.len(), next.len(), "two robots on one station: {next:?}");
        self.at = next;
        rejected
    }
}

#[test]
fn a_world_written_from_the_wire_contract_drives_the_robots_on_a_roadmap() {
    let s = stations();
    let forest = Forest::parse(DEFAULT_TREE, "default.xml", &mut |p, _| Err(format!("no {p}"))).unwrap();
    let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
    let mut robots: Vec<Driver> = (0..ids.len())
        .map(|i| Driver::new(Robot::new(&s, i, &forest).unwrap(), ids.clone(), s.map.cells(), s.tick_ms))
        .collect();
    for r in &mut robots {
        r.on_world_alive(true);
        for id in &ids {
            r.on_alive(id, true);
        }
    }
    let edges = s.map.edges().into_iter().map(|(a, b)| (a as u32, b as u32)).collect();
    let at = s.robots.iter().map(|r| (r.id.clone(), r.start as u32)).collect();
    let mut world = Roadmap { edges, closed: vec![], at };
    let aisle = s.map.named("aisle_2").unwrap() as u32;
    let (mut rejected, mut done_at) = (0, None);
    for tick in 0..s.max_steps {
        if tick == 2 {
            world.closed.push(aisle); // the aisle closes, as the world says
        }
        // the observations, then whatever the robots say, delivered to
        // every other robot, until the step's requests are in
        let mut queue: Vec<(usize, Outputs)> =
            (0..robots.len()).map(|i| (i, robots[i].on_observation(world.observation(tick, &ids[i])))).collect();
        let mut requests: BTreeMap<String, wire::ActionRequest> = BTreeMap::new();
        while let Some((from, out)) = queue.pop() {
            for to in (0..robots.len()).filter(|&j| j != from) {
                // a peer gets the report of the tick, the intention in it
                if let Some(t) = out.ticked() {
                    let o = robots[to].on_ticked(t);
                    queue.push((to, o));
                }
            }
            if let Some(a) = out.action {
                assert_eq!(a.tick, tick, "a request for the step asked");
                requests.insert(a.robot.clone(), a);
            }
        }
        assert_eq!(requests.len(), ids.len(), "step {tick}: every robot answered");
        if requests.values().all(|r| r.done) {
            done_at = Some(tick);
            break;
        }
        let actions = requests.into_iter().map(|(id, r)| (id, r.action)).collect();
        rejected += world.step(&actions);
    }
    assert_eq!(rejected, 0, "no move the roadmap does not have");
    assert!(done_at.is_some_and(|t| t <= 12), "every tree done: {done_at:?} at {:?}", world.at);
    let mut on: Vec<u32> = world.at.values().copied().collect();
    on.sort_unstable();
    assert_eq!(on, s.goals.iter().map(|&g| g as u32).collect::<Vec<_>>(), "one robot on every shelf");
}
