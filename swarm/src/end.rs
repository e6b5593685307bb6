//! The world's verdict, checked by those who act on it. A step that says
//! the run finished makes a robot daemon exit and `iibt run` print the
//! result, so each believes it only when it agrees with what it saw: the
//! world ends a run at the step it names (`makespan == tick`), never a step
//! back; it fails a run only at the step limit; it calls a run a success
//! only once every tree is done, without a move after the last step
//! (`world::Driver::advance`), with every robot on a goal of its own for a
//! navigation task (`scenario::verdict`). A step that disagrees is dropped
//! and counted (`Dropped::false_ends`); over mutual TLS only the world's
//! certificate may say one at all (docs/SECURITY.md).

use iibt_proto::messages as wire;

/// What every receiver checks: `f` is `step`'s end, the step limit is
/// `limit` and the last step it saw was `last_tick`.
fn common(step: &wire::Step, f: &wire::Finished, limit: u64, last_tick: Option<u64>) -> Result<(), String> {
    if f.makespan != step.tick {
        return Err(format!(
            "makespan {} at step {}: the world ends a run at the step it names",
            f.makespan, step.tick
        ));
    }
    if let Some(last) = last_tick.filter(|&l| step.tick < l) {
        return Err(format!("an end at step {}, after step {last}", step.tick));
    }
    if !f.success && step.tick < limit {
        return Err(format!("a failed end at step {}, before the step limit {limit}", step.tick));
    }
    Ok(())
}

/// Whether a robot believes `step`'s end: `limit` the scenario's step
/// limit (0: unknown, any failed end is believed), `last_tick` the step of
/// its last observation, `done` whether its own tree is done. `Ok(None)`
/// for a step that does not end the run.
pub fn by_robot(
    step: &wire::Step,
    limit: u64,
    last_tick: Option<u64>,
    done: bool,
) -> Result<Option<wire::Finished>, String> {
    let Some(f) = &step.finished else { return Ok(None) };
    common(step, f, limit, last_tick)?;
    if f.success && !done {
        return Err(format!("success at step {}, but this robot's tree is not done", step.tick));
    }
    Ok(Some(f.clone()))
}

/// What the run's record knows when a step says the run finished.
pub struct Heard<'a> {
    /// The scenario's step limit.
    pub limit: u64,
    /// The last step heard before it.
    pub last: Option<&'a wire::Step>,
    /// The robots whose last report said their tree was not done.
    pub not_done: Vec<&'a str>,
    /// The goals, for a navigation task (every robot ends on one of its
    /// own); `None` for a task that ends otherwise.
    pub goals: Option<&'a [usize]>,
}

/// Whether the run's record (`iibt run`) believes `step`'s end.
pub fn by_record(step: &wire::Step, heard: &Heard) -> Result<(), String> {
    let Some(f) = &step.finished else { return Ok(()) };
    common(step, f, heard.limit, heard.last.map(|s| s.tick))?;
    if !f.success {
        return Ok(());
    }
    if let Some(last) = heard.last {
        if step.tick > last.tick {
            return Err(format!(
                "success at a new step {} (the last was {}): nobody moves at the end",
                step.tick, last.tick
            ));
        }
        if step.robots != last.robots {
            return Err(format!("success at step {} with the robots elsewhere than that step put them", step.tick));
        }
    }
    if !heard.not_done.is_empty() {
        return Err(format!(
            "success at step {}, but {} reported a tree not done",
            step.tick,
            heard.not_done.join(", ")
        ));
    }
    if let Some(goals) = heard.goals {
        let mut on: Vec<u32> = step.robots.iter().map(|(_, c, _)| *c).collect();
        if let Some((id, c, _)) = step.robots.iter().find(|(_, c, _)| !goals.contains(&(*c as usize))) {
            return Err(format!("success at step {}, but {id} is on p{c}, no goal", step.tick));
        }
        on.sort_unstable();
        on.dedup();
        if on.len() != step.robots.len() {
            return Err(format!("success at step {}, but two robots are on one goal", step.tick));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(tick: u64, cells: &[u32], end: Option<(bool, u64)>) -> wire::Step {
        wire::Step {
            tick,
            robots: cells.iter().enumerate().map(|(i, c)| (format!("r{}", i + 1), *c, 100.0)).collect(),
            violations: 0,
            finished: end.map(|(success, makespan)| wire::Finished { success, makespan }),
        }
    }

    #[test]
    fn a_robot_believes_an_end_that_agrees_with_what_it_saw() {
        let ok = step(7, &[1, 2], Some((true, 7)));
        assert_eq!(by_robot(&ok, 80, Some(7), true), Ok(Some(wire::Finished { success: true, makespan: 7 })));
        assert_eq!(by_robot(&step(7, &[1, 2], None), 80, Some(7), false), Ok(None));
        assert!(by_robot(&ok, 80, Some(7), false).unwrap_err().contains("not done"));
        assert!(by_robot(&ok, 80, Some(9), true).unwrap_err().contains("after step 9"));
        assert!(by_robot(&step(7, &[1, 2], Some((true, 2))), 80, Some(7), true).unwrap_err().contains("makespan 2"));
        let early_failure = step(2, &[1, 2], Some((false, 2)));
        assert!(by_robot(&early_failure, 80, Some(2), false).unwrap_err().contains("before the step limit 80"));
        assert!(by_robot(&step(80, &[1, 2], Some((false, 80))), 80, Some(40), false).is_ok(), "after an outage");
        assert!(by_robot(&early_failure, 0, None, false).is_ok(), "no limit known");
    }

    #[test]
    fn the_record_believes_a_success_only_as_the_world_makes_one() {
        let goals = [5usize, 6];
        let last = step(7, &[5, 6], None);
        let heard = |last| Heard { limit: 80, last, not_done: vec![], goals: Some(&goals) };
        assert_eq!(by_record(&step(7, &[5, 6], Some((true, 7))), &heard(Some(&last))), Ok(()));
        let moved = step(7, &[6, 5], Some((true, 7)));
        assert!(by_record(&moved, &heard(Some(&last))).unwrap_err().contains("elsewhere"));
        let new_step = step(8, &[5, 6], Some((true, 8)));
        assert!(by_record(&new_step, &heard(Some(&last))).unwrap_err().contains("nobody moves"));
        let off = step(3, &[1, 6], None);
        assert!(by_record(&step(3, &[1, 6], Some((true, 3))), &heard(Some(&off))).unwrap_err().contains("r1 is on p1"));
        let shared = step(3, &[6, 6], None);
        assert!(by_record(&step(3, &[6, 6], Some((true, 3))), &heard(Some(&shared)))
            .unwrap_err()
            .contains("two robots"));
        let waiting = Heard { limit: 80, last: Some(&last), not_done: vec!["r2"], goals: None };
        assert!(by_record(&step(7, &[5, 6], Some((true, 7))), &waiting).unwrap_err().contains("r2 reported"));
        assert!(by_record(&step(8, &[5, 6], Some((false, 8))), &heard(Some(&last))).unwrap_err().contains("limit"));
    }
}
