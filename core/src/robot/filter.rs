//! A Bayes filter over one robot's cell: the belief moves by the robot's
//! last move (or spreads when the move is not known), then weighs the
//! sensor's observation (section 5.1's A: 0.9952 own, 0.904 peer).

use crate::infer::Columns;
use crate::world::{Map, Move};

/// Probability that a robot's move was carried out (the rest: rejected, it
/// stayed).
pub const MOVE_SUCCEEDS: f64 = 0.9;

/// The same in a team with a plan (team_plan.rs), whose robots enter cells
/// being left: the world rejects a move only when it breaks its rules,
/// which the robots' checks keep, so a peer whose announced move the sensor
/// seems to deny (a wrong reading one time in ten) most likely moved. With
/// 0.9 one wrong reading of a peer that had moved put 80% on the cell it
/// left, and the robot behind it waited, off the plan (empty-8-8, 16
/// robots, seed 13).
pub const MOVE_SUCCEEDS_PLANNED: f64 = 0.999;

/// Mass of a known move's prediction spread as if the move were unknown:
/// without it a cell the prediction rules out could never be believed
/// again, however often the sensor reports it (a robot once sure of the
/// wrong cell stayed sure of it for a hundred steps). Small enough that one
/// wrong reading of the own sensor (0.48% spread over the neighbours) does
/// not move the belief; two in a row do.
const SLACK: f64 = 0.001;

/// What is known of a robot's move since the last observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Known {
    /// It executed or announced this move.
    Move(Move),
    /// Nothing: it may have stayed or gone to any free neighbour (a peer
    /// whose intention was lost, or one that left the team to charge).
    Unknown,
}

/// One robot's belief of its cell: the cells it holds (probability above
/// 0) with their probabilities, in the cells' order, and the most probable
/// one. A robot's belief holds a few cells of the map and a robot keeps one
/// per teammate, so neither its size nor the work of moving it grows with
/// the map.
#[derive(Clone, Debug, PartialEq)]
pub struct Filter {
    cells: usize,
    held: Vec<(usize, f64)>,
    best: usize,
}

/// Each cell's shares added up, in the cells' order (a stable sort: a
/// cell's shares keep their order, so the sums do not depend on how they
/// came).
fn summed(mut shares: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    shares.sort_by_key(|&(q, _)| q);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(shares.len());
    for (q, x) in shares {
        match out.last_mut() {
            Some((last, sum)) if *last == q => *sum += x,
            _ => out.push((q, 0.0 + x)),
        }
    }
    out
}

impl Filter {
    /// The belief `p` (one probability per cell).
    pub fn new(p: &[f64]) -> Filter {
        Filter::sorted(p.len(), p.iter().copied().enumerate().collect())
    }

    /// From (cell, probability) in the cells' order, each cell once; the
    /// cells of probability 0 are left out.
    fn sorted(cells: usize, mut held: Vec<(usize, f64)>) -> Filter {
        held.retain(|&(_, x)| x > 0.0);
        let best = held.iter().fold(held.first().copied(), |b, &(s, x)| match b {
            Some((_, y)) if x <= y => b,
            _ => Some((s, x)),
        });
        Filter { cells, held, best: best.map_or(0, |(s, _)| s) }
    }

    /// Certain of `cell`, on a map of `cells` cells.
    pub fn at(cells: usize, cell: usize) -> Filter {
        Filter::from_cells(cells, &[(cell, 1.0)])
    }

    /// The probabilities `given` (cell, probability; cells of the map), 0
    /// elsewhere.
    pub fn from_cells(cells: usize, given: &[(usize, f64)]) -> Filter {
        let mut held: Vec<(usize, f64)> = given.iter().copied().filter(|&(s, _)| s < cells).collect();
        held.sort_by_key(|&(s, _)| s);
        held.dedup_by_key(|&mut (s, _)| s);
        Filter::sorted(cells, held)
    }

    /// The cells of probability above 0 with their probabilities, in the
    /// cells' order.
    pub fn held(&self) -> &[(usize, f64)] {
        &self.held
    }

    /// The cells it gives at least `min`, in the cells' order.
    pub fn cells_from(&self, min: f64) -> Vec<usize> {
        self.held.iter().filter(|&&(_, x)| x >= min).map(|&(s, _)| s).collect()
    }

    /// The probability of `cell`.
    pub fn p(&self, cell: usize) -> f64 {
        self.held.binary_search_by_key(&cell, |&(s, _)| s).map_or(0.0, |i| self.held[i].1)
    }

    /// The most probable cell (the first of equals; 0 when it holds none).
    pub fn best(&self) -> usize {
        self.best
    }

    /// The probability of every cell of the map.
    #[cfg(test)]
    pub fn dense(&self) -> Vec<f64> {
        let mut p = vec![0.0; self.cells];
        for &(s, x) in &self.held {
            p[s] = x;
        }
        p
    }

    /// Where the belief puts the robot once `m` is carried out (a move into
    /// a wall keeps it where it is): the cells a leader's announced move
    /// leaves and takes, for the moves of a follower in the same step. A
    /// leader's move is rejected only if it breaks the world's rules, which
    /// its own checks keep (`RobotEnv::clear`), so a follower may enter the
    /// cell it leaves; [`Filter::track`] counts the rejections the belief
    /// update must allow for.
    pub fn shifted(&self, grid: &Map, m: Move) -> Filter {
        let moved =
            self.held.iter().map(|&(s, p)| (grid.step(s, m).filter(|&q| grid.is_free(q)).unwrap_or(s), p)).collect();
        Filter::sorted(self.cells, summed(moved))
    }

    /// The prediction of the belief after `known`, then the posterior given
    /// the cell the sensor `a` reported (`None`: the prediction alone). The
    /// work is over the cells the belief holds and their neighbours; each
    /// cell's sum adds its shares in the order the held cells give them,
    /// and the sums run in the cells' order, as over the whole map.
    pub fn track(&self, grid: &Map, a: &Columns, known: Known, observed: Option<usize>) -> Filter {
        self.track_with(grid, a, known, observed, MOVE_SUCCEEDS)
    }

    /// [`Filter::track`] with `succeeds` the probability that a known move
    /// was carried out.
    pub fn track_with(&self, grid: &Map, a: &Columns, known: Known, observed: Option<usize>, succeeds: f64) -> Filter {
        let mut shares: Vec<(usize, f64)> = Vec::with_capacity(self.held.len() * 7);
        for &(s, p) in &self.held {
            let spread = match known {
                Known::Move(m) => {
                    let to = grid.step(s, m).filter(|&q| grid.is_free(q)).unwrap_or(s);
                    shares.push((to, (1.0 - SLACK) * succeeds * p));
                    shares.push((s, (1.0 - SLACK) * (1.0 - succeeds) * p));
                    SLACK * p
                }
                Known::Unknown => p,
            };
            let share = spread / (grid.neighbours(s).count() + 1) as f64;
            shares.push((s, share));
            shares.extend(grid.neighbours(s).map(|q| (q, share)));
        }
        let prior = summed(shares);
        let Some(o) = observed else { return Filter::sorted(grid.cells(), prior) };
        let mut post: Vec<(usize, f64)> = prior.into_iter().map(|(s, x)| (s, x * a.at(o, s))).collect();
        let z: f64 = post.iter().map(|&(_, x)| x).sum();
        if z <= 0.0 {
            // the observation contradicts the prediction: start from it
            let mut post: Vec<(usize, f64)> =
                (0..grid.cells()).map(|s| (s, a.at(o, s))).filter(|&(_, x)| x > 0.0).collect();
            let z: f64 = post.iter().map(|&(_, x)| x).sum();
            post.iter_mut().for_each(|(_, x)| *x /= z);
            return Filter::sorted(grid.cells(), post);
        }
        post.iter_mut().for_each(|(_, x)| *x /= z);
        Filter::sorted(grid.cells(), post)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::navigation::position_likelihood;

    /// The most probable cell over every cell (the first of equals).
    fn argmax(p: &[f64]) -> usize {
        (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b })
    }

    #[test]
    fn a_known_move_is_followed_and_an_unknown_one_is_found_by_the_sensor() {
        let g = Map::empty(5, 5);
        let a = position_likelihood(&g, 0.904);
        let b = Filter::at(25, 12);
        let moved = b.track(&g, &a, Known::Move(Move::Right), Some(13));
        assert_eq!(moved.best(), 13);
        // without the move, a stay-put prior would keep it on 12 against
        // the sensor; the spread prior lets the sensor find it on 13
        let unknown = b.track(&g, &a, Known::Unknown, Some(13));
        assert_eq!(unknown.best(), 13);
        assert!((unknown.held().iter().map(|&(_, x)| x).sum::<f64>() - 1.0).abs() < 1e-12);
        let stayed = b.track(&g, &a, Known::Move(Move::Wait), Some(13));
        assert_eq!(stayed.best(), 12, "a robot known to wait is not moved by one noisy reading");
        // one wrong reading of the own sensor does not move a robot known
        // to stand still, but a wrong belief gives way to readings that
        // keep contradicting it
        let own = position_likelihood(&g, 0.9952);
        let once = b.track(&g, &own, Known::Move(Move::Wait), Some(13));
        assert_eq!(once.best(), 12);
        let mut wrong = b.clone();
        for _ in 0..3 {
            wrong = wrong.track(&g, &a, Known::Move(Move::Wait), Some(7));
        }
        assert_eq!(wrong.best(), 7, "three readings of p7 win over certainty of p12");
    }

    #[test]
    fn the_held_cells_and_the_best_are_those_of_the_probabilities() {
        let g = Map::empty(5, 5);
        let a = position_likelihood(&g, 0.904);
        let mut b = Filter::from_cells(25, &[(6, 0.5), (12, 0.5)]);
        assert_eq!(b.best(), 6, "the first of equals");
        for (known, seen) in [(Known::Unknown, Some(13)), (Known::Move(Move::Up), None), (Known::Unknown, Some(24))] {
            b = b.track(&g, &a, known, seen);
            let p = b.dense();
            let held: Vec<(usize, f64)> = (0..25).filter(|&s| p[s] > 0.0).map(|s| (s, p[s])).collect();
            assert_eq!(b.held(), &held[..]);
            assert!((0..25).all(|s| b.p(s) == p[s]));
            assert_eq!(b.best(), argmax(&p));
            assert_eq!(b, Filter::new(&p));
        }
    }
}
