//! What a robot of a large team (more robots than `[planner] interact`)
//! adds to the navigation task of section 5.1, in the spirit of PIBT's
//! pushes (Okumura et al., AIJ 2022): a pull towards its goal, the paths
//! behind a robot that moves away, and the asides it carries on
//! (docs/COORDINATION.md, "the bottleneck assignment and PIBT's push").

use super::navigate::{announced, padded, PlanCache};
use crate::meaning::Meaning;
use crate::node::Intention;
use crate::plan::Candidate;
use crate::world::Map;

/// How much less a robot of a large team prefers a cell for each move it
/// lies from the nearest goal it may choose ([`pull`]).
const PULL: f64 = 0.5;

/// Lowers `row` (a robot's position preferences) by [`PULL`] per move
/// from the nearest of `options` on `grid`. With preferences for the goal
/// cells alone, a step towards a goal that is not reached within the
/// horizon is worth nothing, and a robot whose way leads through a door a
/// parked robot stands in weighs its own arrival, one step at the end of
/// the horizon, against the parked robot's steps away from its goal, and
/// both wait for good; a robot pulled towards its goal at every step is
/// worth letting by (as PIBT moves each robot towards its goal at each
/// step, the one further from it first).
pub(super) fn pull(cache: &mut PlanCache, grid: &Map, row: &mut [f64], options: &[usize]) {
    let mut near = vec![u32::MAX; row.len()];
    for &g in options {
        cache.distances_to(grid, g).min_into(&mut near);
    }
    for (x, &d) in row.iter_mut().zip(&near) {
        if d != u32::MAX {
            *x -= PULL * f64::from(d);
        }
    }
}

/// Moves of the longest aside in a large team: two cells out, the
/// longest hold, two back (`navigate::asides`).
pub(super) const ASIDE_SPAN: usize = 2 + (5 - 1) + 2;

/// For each of `list`'s paths whose first move enters a cell a robot of
/// `team_at` stands on now: the same path one step later, added before the
/// wait (which stays last). No first move into a robot's cell is safe
/// (`RobotEnv::occupied`), so in a crowd a robot whose way out leads
/// through a peer otherwise has no candidate in which that peer steps away
/// and it follows, and both wait for good (a chain of robots moves one
/// step apart, as PIBT's pushes do).
pub(super) fn behind(grid: &Map, list: &mut Vec<Candidate>, team_at: &[usize], horizon: usize) {
    let wait = list.iter().position(|c| c.meaning.is_wait()).map(|w| list.remove(w));
    let mut later = Vec::new();
    for c in list.iter() {
        let (Some(&from), Some(&next)) = (c.cells.first(), c.cells.get(1)) else { continue };
        if next == from || !team_at.contains(&next) {
            continue;
        }
        let meaning = match c.meaning {
            Meaning::Goal { goal, rank, waits, via } => Meaning::Goal { goal, rank, waits: waits + 1, via },
            ref m => m.clone(),
        };
        let cells: Vec<usize> = std::iter::once(from).chain(c.cells.iter().copied()).collect();
        let later_one = padded(grid, format!("{} behind", c.name), meaning, cells, horizon);
        if !list.iter().chain(&later).any(|o| o.moves == later_one.moves) {
            later.push(later_one);
        }
    }
    list.extend(later);
    list.extend(wait);
}

/// The rest of an aside a robot of the space started (its latest plan,
/// this robot's own or a follower's announced one, if an aside it has not
/// finished), as a candidate from `at`: deciding afresh at every step, a
/// robot half way out of a door has no aside left (it is on no goal) and
/// steps back in, and the door never clears.
pub(super) fn under_way(grid: &Map, at: usize, plan: Option<(&Intention, usize)>, horizon: usize) -> Option<Candidate> {
    let (i, age) = plan?;
    if !matches!(i.own_part()?, Meaning::Aside { .. }) || age >= i.steps.len() {
        return None;
    }
    let mut c = announced(grid, at, i, age, horizon)?;
    c.name = c.name.replace(" (announced)", " (under way)");
    Some(c)
}
