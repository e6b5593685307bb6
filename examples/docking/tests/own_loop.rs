//! "One robot, your own loop" (docs/EMBEDDING.md, section 4), compiled and
//! run: the example's robots as bare `Robot` state machines, driven by a
//! loop written here over the scenario's own world (`Scenario::world`),
//! with no daemon, no driver and no bus. Each step every robot takes its
//! observation and who is alive, ticks, and hands its intention to the
//! peers that tick after it (the others hear it the step after) and its
//! action to the world, which steps them all at once.

use std::path::Path;

use iibt::bt::Forest;
use iibt::robot::Robot;
use iibt::scenario::Scenario;
use iibt::world::Observation;

fn read(p: &Path) -> Result<(String, String), String> {
    std::fs::read_to_string(p).map(|t| (p.display().to_string(), t)).map_err(|e| format!("{}: {e}", p.display()))
}

#[test]
fn a_loop_of_your_own_docks_both_robots() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (file, text) = read(&dir.join("docking.toml")).unwrap();
    let scenario = Scenario::parse(&text, &file, &mut |m| read(&dir.join(m)).map(|(_, t)| t)).unwrap();
    let (file, text) = read(&dir.join(scenario.trees.iibt.as_deref().unwrap())).unwrap();
    let forest = Forest::parse(&text, &file, &mut |p, _| read(&dir.join(p))).unwrap();
    let ext = iibt_example_docking::extensions().unwrap();

    let n = scenario.robots.len();
    let mut robots: Vec<Robot> = (0..n).map(|i| Robot::with(&scenario, i, &forest, &ext, None).unwrap()).collect();
    let ids: Vec<String> = scenario.robots.iter().map(|r| r.id.clone()).collect();
    let mut world = scenario.world();
    let mut observations: Vec<Observation> = (0..n).map(|i| world.observe(i)).collect();
    for step in 0..scenario.max_steps {
        if robots.iter().all(Robot::is_done) {
            break;
        }
        let mut actions = vec![None; n];
        for i in 0..n {
            let others: Vec<String> = ids.iter().filter(|id| **id != ids[i]).cloned().collect();
            let robot = &mut robots[i];
            robot.handle_alive(&others);
            robot.handle_observation(observations[i].clone());
            robot.tick(step * scenario.tick_ms);
            actions[i] = robot.poll_action();
            if let Some(intention) = robot.poll_intention() {
                for (j, peer) in robots.iter_mut().enumerate() {
                    if j != i {
                        peer.handle_intention(intention.clone());
                    }
                }
            }
        }
        observations = world.step(&actions).0;
    }
    assert!(robots.iter().all(Robot::is_done), "the trees did not finish");
    let ends: Vec<usize> = world.robots().iter().map(|r| r.at).collect();
    assert_eq!(ends, [24, 20], "each robot on its dock");
    assert_eq!(world.violations(), 0);
}
