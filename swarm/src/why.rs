//! Why a run failed, in words, from what it recorded: the same for
//! `iibt sim`, `iibt run` and the report. For a navigation task, each
//! robot that did not end on a goal: whether a goal left is still within
//! its reach on the map as the obstacles left it (and since which event it
//! is not), or whose cells stand on its way while it stood still, and the
//! robots that wait for each other (a circle of such waits, found as the
//! strongly connected components of who waits for whom); a robot whose
//! daemon stopped reporting; the step limit; refused actions.

use iibt::plan::shortest_path;
use iibt::scenario::{Scenario, TaskKind};
use iibt::world::{Event, Map, WorldEvent};
use pathfinding::directed::strongly_connected_components::strongly_connected_components;

use crate::sim::{arrived, SimResult};

/// The shortest way from `from` to the nearest of `to` on `map`
/// (`plan::shortest_path`, obstacles as walls, robots ignored), cells in
/// order; `None` when none is reachable.
fn way(map: &Map, from: usize, to: &[usize]) -> Option<Vec<usize>> {
    to.iter().filter_map(|&g| shortest_path(map, from, g)).min_by_key(Vec::len)
}

/// The map after the obstacle events up to and including step `upto`
/// (every one with `None`).
fn map_at(s: &Scenario, r: &SimResult, upto: Option<u64>) -> Map {
    let mut map = s.map.clone();
    for (t, e) in &r.events {
        if upto.is_some_and(|u| *t > u) {
            break;
        }
        match e {
            WorldEvent::Applied(Event::AddObstacle(p)) => map.set_blocked(*p, true),
            WorldEvent::Applied(Event::RemoveObstacle(p)) => map.set_blocked(*p, false),
            _ => {}
        }
    }
    map
}

/// What stopped a run that failed, one sentence each (empty for a run
/// that succeeded).
pub fn failed(s: &Scenario, r: &SimResult) -> Vec<String> {
    if r.success {
        return Vec::new();
    }
    let name = |c: usize| s.map.name(c);
    let mut why = Vec::new();
    let end = r.paths.iter().map(Vec::len).max().unwrap_or(1).saturating_sub(1);
    let ends: Vec<usize> = r.paths.iter().map(|p| p.last().copied().unwrap_or(0)).collect();
    // robots whose daemon stopped reporting before the end, not done
    for (i, id) in r.robots.iter().enumerate() {
        if let Some(&(last, done)) = r.reports.get(i) {
            if !done && (last as usize) + 2 < end {
                why.push(format!("{id} reported last at step {last} and did not come back (its daemon stopped)"));
            }
        }
    }
    if matches!(s.task, TaskKind::Navigation) {
        let final_map = map_at(s, r, None);
        let left: Vec<usize> = s.goals.iter().copied().filter(|g| !ends.contains(g)).collect();
        // who stood still waiting for whom (robots whose last cell is on
        // its way), and since which step
        let mut waits_for: Vec<Vec<usize>> = vec![Vec::new(); r.robots.len()];
        let mut still_since = vec![0usize; r.robots.len()];
        for (i, id) in r.robots.iter().enumerate() {
            let at = ends[i];
            if s.goals.contains(&at) && ends.iter().filter(|&&c| c == at).count() == 1 {
                continue;
            }
            let since = arrived(&r.paths[i]);
            match way(&final_map, at, &left) {
                None => {
                    // the obstacle event after which no goal left was in reach
                    let cut = r.events.iter().find_map(|(t, e)| match e {
                        WorldEvent::Applied(Event::AddObstacle(p))
                            if way(&map_at(s, r, Some(*t)), at, &left).is_none() =>
                        {
                            Some((*t, *p))
                        }
                        _ => None,
                    });
                    let goals: Vec<String> = left.iter().map(|&g| name(g)).collect();
                    why.push(match cut {
                        Some((t, _)) => {
                            // every obstacle of that step
                            let closed: Vec<String> = r
                                .events
                                .iter()
                                .filter_map(|(u, e)| match e {
                                    WorldEvent::Applied(Event::AddObstacle(p)) if *u == t => Some(name(*p)),
                                    _ => None,
                                })
                                .collect();
                            let what = if closed.len() == 1 { "an obstacle" } else { "obstacles" };
                            format!(
                                "{id} (at {}) cannot reach a goal left ({}) since step {t}, when {what} closed {}",
                                name(at),
                                goals.join(", "),
                                closed.join(", ")
                            )
                        }
                        None => format!("{id} (at {}) cannot reach a goal left ({})", name(at), goals.join(", ")),
                    });
                }
                Some(nearest) => {
                    // the way to the goal it headed for, where it named one
                    // it can reach (a peer may stand on it), else to the
                    // nearest goal left
                    let path = r
                        .heading
                        .get(i)
                        .copied()
                        .flatten()
                        .filter(|g| s.goals.contains(g))
                        .and_then(|g| shortest_path(&final_map, at, g))
                        .unwrap_or(nearest);
                    let goal = path.last().copied().unwrap_or(at);
                    waits_for[i] = (0..r.robots.len()).filter(|&j| j != i && path.contains(&ends[j])).collect();
                    still_since[i] = since;
                    let blockers: Vec<String> =
                        waits_for[i].iter().map(|&j| format!("{} (at {})", r.robots[j], name(ends[j]))).collect();
                    let waits = if blockers.is_empty() {
                        String::new()
                    } else {
                        format!(", waiting for {} on its way", blockers.join(" and "))
                    };
                    why.push(format!(
                        "{id} stood still at {} from step {since} to the end, {} moves from the goal {}{waits}",
                        name(at),
                        path.len() - 1,
                        name(goal)
                    ));
                }
            }
        }
        why.extend(circles(&r.robots, &waits_for, &still_since));
    }
    if r.makespan >= s.max_steps {
        // the steps a robot that stopped reporting was away (the world
        // allows some more than max_steps for them)
        let away = r
            .reports
            .iter()
            .filter(|(last, done)| !done && (*last as usize) + 2 < end)
            .map(|(last, _)| end - *last as usize)
            .max();
        let lost = away.map(|n| format!(", {n} of them with a robot gone")).unwrap_or_default();
        why.push(format!("the run reached its step limit ({} steps, max_steps){lost}", s.max_steps));
    }
    if r.violations > 0 {
        why.push(format!("the world refused {} action(s) (a success has none)", r.violations));
    }
    if why.is_empty() {
        why.push("the task is not done".into());
    }
    why
}

/// The robots that wait for each other: every circle of waits (a
/// strongly connected component of two or more robots of `waits_for`), as
/// "r1 and r2 wait for each other from step 3: r1 for r2, r2 for r1", the
/// step being the last of theirs to stand still.
fn circles(robots: &[String], waits_for: &[Vec<usize>], since: &[usize]) -> Vec<String> {
    let all: Vec<usize> = (0..robots.len()).collect();
    let mut out = Vec::new();
    for mut c in strongly_connected_components(&all, |&i| waits_for[i].clone()) {
        if c.len() < 2 {
            continue;
        }
        c.sort_unstable();
        let names: Vec<&str> = c.iter().map(|&i| robots[i].as_str()).collect();
        let who = match names.split_last() {
            Some((last, rest)) if rest.len() > 1 => format!("{}, and {last}", rest.join(", ")),
            Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
            None => continue,
        };
        let from = c.iter().map(|&i| since[i]).max().unwrap_or(0);
        let each: Vec<String> = c
            .iter()
            .map(|&i| {
                let on: Vec<&str> =
                    waits_for[i].iter().filter(|j| c.contains(j)).map(|&j| robots[j].as_str()).collect();
                format!("{} for {}", robots[i], on.join(" and "))
            })
            .collect();
        out.push(format!("{who} wait for each other from step {from}: {}", each.join(", ")));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_that_stopped_reporting_and_the_limit_are_said() {
        let (s, forest) = crate::scenarios::load("two-robot-goals.toml");
        let mut r = crate::sim::run(&s, &forest).unwrap();
        assert_eq!(failed(&s, &r), Vec::<String>::new(), "a success says nothing");
        // as iibt run records a run whose r2 daemon died at step 2 for good
        r.success = false;
        r.makespan = s.max_steps;
        r.reports[1] = (2, false);
        let stuck = r.paths[1][2];
        r.paths[1] = [&r.paths[1][..=2], &vec![stuck; s.max_steps as usize - 2]].concat();
        let home = *r.paths[0].last().unwrap();
        r.paths[0].resize(s.max_steps as usize + 1, home);
        let why = failed(&s, &r);
        assert!(why[0].starts_with("r2 reported last at step 2 and did not come back"), "{why:?}");
        assert!(
            why.iter().any(|w| w.starts_with("r2 stood still at p2") && w.contains("moves from the goal")),
            "{why:?}"
        );
        assert!(
            why.iter().any(|w| w.contains("step limit (30 steps, max_steps), 28 of them with a robot gone")),
            "{why:?}"
        );
    }

    /// Two robots of the traditional tree, each standing on the other's
    /// only way (r1 in the corridor's mouth heads for the pocket at
    /// [0, 1] behind r2, r2 for the corridor's far end behind r1): each
    /// waits for the other until the step limit, and the run says so.
    #[test]
    fn robots_waiting_for_each_other_are_said() {
        let text = r#"
name = "mouth"
seed = 1
max_steps = 12
goals = [[5, 0], [0, 1]]
[map]
rows = ["......", ".@@@@@"]
[[robots]]
id = "r1"
start = [1, 0]
[[robots]]
id = "r2"
start = [0, 0]
[task]
kind = "navigation"
"#;
        let s = Scenario::parse(text, "mouth.toml", &mut |m| Err(format!("no {m}"))).unwrap();
        let tree =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/trees/navigation-traditional.xml");
        let xml = std::fs::read_to_string(&tree).unwrap();
        let forest =
            iibt::bt::Forest::parse(&xml, "navigation-traditional.xml", &mut |p, _| Err(format!("no {p}"))).unwrap();
        let r = crate::sim::run(&s, &forest).unwrap();
        assert!(!r.success, "the traditional tree has no way out of this");
        let why = failed(&s, &r);
        assert!(why.iter().any(|w| w == "r1 and r2 wait for each other from step 0: r1 for r2, r2 for r1"), "{why:?}");
        assert!(
            why.iter()
                .any(|w| w.starts_with("r1 stood still at p1 from step 0") && w.contains("waiting for r2 (at p0)")),
            "{why:?}"
        );
        assert!(why.iter().any(|w| w.contains("step limit (12 steps")), "{why:?}");
    }

    #[test]
    fn a_circle_of_three_and_a_robot_waiting_on_it() {
        let robots: Vec<String> = ["r1", "r2", "r3", "r4"].map(String::from).to_vec();
        // r1 -> r2 -> r3 -> r1, and r4 waits for r1 alone
        let waits = vec![vec![1], vec![2], vec![0], vec![0]];
        let said = circles(&robots, &waits, &[2, 5, 3, 9]);
        assert_eq!(
            said,
            vec!["r1, r2, and r3 wait for each other from step 5: r1 for r2, r2 for r3, r3 for r1".to_string()]
        );
        assert!(
            circles(&robots, &[vec![1], vec![], vec![], vec![]], &[0; 4]).is_empty(),
            "a wait one way is no circle"
        );
    }
}
