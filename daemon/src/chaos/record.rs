//! What an outside observer saw of one chaos run (`iibt ctl watch --json`
//! lines, each with the time it arrived), and the invariants checked on
//! it. No I/O: the lines come in, the verdicts go out.

use std::collections::BTreeMap;

use serde_json::Value;

/// The world's steps and the robots' intentions as they were seen.
#[derive(Default, Debug)]
pub struct Record {
    /// Every robot's cell after `tick` steps (the last report of the tick:
    /// a world carried on from its state file may repeat one).
    pub cells: BTreeMap<u64, BTreeMap<String, u32>>,
    /// When each tick was first seen, milliseconds since the run's start.
    pub seen_at: BTreeMap<u64, u64>,
    /// What each robot said it does at a tick (its own first action), the
    /// last it said before the step that followed was seen.
    pub actions: BTreeMap<(String, u64), String>,
    /// How the run ended: success, makespan.
    pub finished: Option<(bool, u64)>,
    /// Lines that were not what `ctl watch --json` writes.
    pub odd_lines: u64,
}

/// What broke in a run.
#[derive(Default, Debug, Clone, PartialEq)]
pub struct Breaches {
    /// Two robots on one cell after a step: `(tick, a, b)`.
    pub vertex: Vec<(u64, String, String)>,
    /// Two robots that swapped cells in one step: `(tick, a, b)`.
    pub edge: Vec<(u64, String, String)>,
    /// A robot that moved in the step its tree said it waits: `(tick, robot)`.
    pub moved_while_waiting: Vec<(u64, String)>,
}

impl Record {
    /// Takes one line of `iibt ctl watch --json` that arrived at `ms`.
    pub fn take(&mut self, line: &str, ms: u64) {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            self.odd_lines += 1;
            return;
        };
        match v["kind"].as_str() {
            Some("step") => {
                let Some(tick) = v["tick"].as_u64() else {
                    self.odd_lines += 1;
                    return;
                };
                let cells: BTreeMap<String, u32> = v["robots"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(|r| Some((r[0].as_str()?.to_string(), u32::try_from(r[1].as_u64()?).ok()?)))
                    .collect();
                self.cells.insert(tick, cells);
                self.seen_at.entry(tick).or_insert(ms);
                if let Some(f) = v["finished"].as_object() {
                    let success = f.get("success").and_then(Value::as_bool).unwrap_or(false);
                    self.finished = Some((success, f.get("makespan").and_then(Value::as_u64).unwrap_or(tick)));
                }
            }
            Some("intention") => {
                let (Some(robot), Some(tick)) = (v["robot"].as_str(), v["tick"].as_u64()) else {
                    self.odd_lines += 1;
                    return;
                };
                // what it said once the step it was for was done does not count
                if self.seen_at.contains_key(&(tick + 1)) {
                    return;
                }
                if let Some(a) = v["action"].as_str() {
                    self.actions.insert((robot.to_string(), tick), a.to_string());
                }
            }
            Some(_) => {}
            None => self.odd_lines += 1,
        }
    }

    /// The rules of the swarm, checked on what was seen: no two robots on
    /// a cell, no two robots swapping cells, and no robot moving in a step
    /// its own tree said it waits (`wait`, pi_wait's action).
    pub fn breaches(&self) -> Breaches {
        let mut b = Breaches::default();
        for (&t, cells) in &self.cells {
            let list: Vec<(&String, &u32)> = cells.iter().collect();
            for (i, (a, ca)) in list.iter().enumerate() {
                for (bid, cb) in &list[i + 1..] {
                    if ca == cb {
                        b.vertex.push((t, a.to_string(), bid.to_string()));
                    }
                }
            }
            let Some(next) = self.cells.get(&(t + 1)) else { continue };
            for (i, (a, ca)) in list.iter().enumerate() {
                let Some(na) = next.get(*a) else { continue };
                for (bid, cb) in &list[i + 1..] {
                    let Some(nb) = next.get(*bid) else { continue };
                    if ca != cb && na == *cb && nb == *ca {
                        b.edge.push((t + 1, a.to_string(), bid.to_string()));
                    }
                }
                let waits = self.actions.get(&(a.to_string(), t)).is_some_and(|x| x == "wait");
                if waits && na != *ca {
                    b.moved_while_waiting.push((t, a.to_string()));
                }
            }
        }
        b
    }

    /// The first step seen after `ms` in which some robot changed cells:
    /// how long after `ms` it came (none: no robot moved after it).
    pub fn progress_after(&self, ms: u64) -> Option<u64> {
        self.seen_at.iter().filter(|(_, &at)| at >= ms).find_map(|(t, &at)| {
            let now = self.cells.get(t)?;
            let before = self.cells.get(&t.checked_sub(1)?)?;
            (now != before).then_some(at - ms)
        })
    }

    /// Steps whose robots' cells before and after were both seen, and of
    /// those robot-steps how many its tree said it waits: what the
    /// breaches were checked on.
    pub fn checked(&self) -> (usize, usize) {
        let mut steps = 0;
        let mut waits = 0;
        for (t, cells) in &self.cells {
            if self.cells.contains_key(&(t + 1)) {
                steps += 1;
                waits += cells
                    .keys()
                    .filter(|r| self.actions.get(&(r.to_string(), *t)).is_some_and(|a| a == "wait"))
                    .count();
            }
        }
        (steps, waits)
    }

    /// Steps first seen between `from` and `to` (milliseconds).
    pub fn steps_between(&self, from: u64, to: u64) -> usize {
        self.seen_at.values().filter(|&&at| at >= from && at < to).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(tick: u64, cells: &[(&str, u32)]) -> String {
        let robots: Vec<Value> = cells.iter().map(|(r, c)| serde_json::json!([r, c])).collect();
        serde_json::json!({"kind": "step", "tick": tick, "robots": robots, "finished": null}).to_string()
    }

    fn intention(robot: &str, tick: u64, action: &str) -> String {
        serde_json::json!({"kind": "intention", "robot": robot, "tick": tick, "policy": "x", "action": action})
            .to_string()
    }

    #[test]
    fn a_clean_run_breaks_nothing_and_shows_its_progress() {
        let mut r = Record::default();
        r.take(&step(1, &[("r1", 1), ("r2", 5)]), 100);
        r.take(&intention("r1", 1, "wait"), 110);
        r.take(&intention("r2", 1, "left"), 120);
        r.take(&step(2, &[("r1", 1), ("r2", 4)]), 200);
        r.take(&step(3, &[("r1", 1), ("r2", 4)]), 300);
        r.take(&step(4, &[("r1", 2), ("r2", 4)]), 400);
        assert_eq!(r.breaches(), Breaches::default());
        assert_eq!(r.progress_after(150), Some(50));
        assert_eq!(r.progress_after(250), Some(150));
        assert_eq!(r.progress_after(450), None);
        assert_eq!(r.steps_between(100, 300), 2);
        assert_eq!(r.checked(), (3, 1));
    }

    #[test]
    fn shared_cells_swaps_and_moves_while_waiting_are_found() {
        let mut r = Record::default();
        r.take(&step(1, &[("r1", 1), ("r2", 2), ("r3", 7)]), 0);
        r.take(&intention("r3", 1, "wait"), 1);
        r.take(&step(2, &[("r1", 2), ("r2", 1), ("r3", 8)]), 2);
        r.take(&step(3, &[("r1", 8), ("r2", 1), ("r3", 8)]), 3);
        let b = r.breaches();
        assert_eq!(b.edge, vec![(2, "r1".to_string(), "r2".to_string())]);
        assert_eq!(b.moved_while_waiting, vec![(1, "r3".to_string())]);
        assert_eq!(b.vertex, vec![(3, "r1".to_string(), "r3".to_string())]);
        assert_eq!(b.vertex.len() + b.edge.len() + b.moved_while_waiting.len(), 3);
    }

    #[test]
    fn an_intention_after_its_step_is_ignored_and_the_end_is_read() {
        let mut r = Record::default();
        r.take(&step(1, &[("r1", 1)]), 0);
        r.take(&step(2, &[("r1", 2)]), 1);
        r.take(&intention("r1", 1, "wait"), 2);
        r.take("not json", 3);
        r.take(r#"{"kind":"step","tick":3,"robots":[["r1",2]],"finished":{"success":true,"makespan":3}}"#, 4);
        assert!(r.breaches().moved_while_waiting.is_empty());
        assert_eq!(r.finished, Some((true, 3)));
        assert_eq!(r.odd_lines, 1);
    }
}
