//! A Bayes filter over one robot's cell: the belief moves by the robot's
//! last move (or spreads when the move is not known), then weighs the
//! sensor's observation (section 5.1's A: 0.9952 own, 0.904 peer).

use crate::infer::Tensor;
use crate::world::{Map, Move};

/// Probability that a robot's move was carried out (the rest: rejected, it
/// stayed).
const MOVE_SUCCEEDS: f64 = 0.9;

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

/// The prediction of `belief` after `known`, then the posterior given the
/// cell the sensor `a` reported (`None`: the prediction alone). The work
/// is over the cells the belief holds and their neighbours (a robot's
/// belief holds a few cells of the map), the sums in the cells' order.
pub fn track(grid: &Map, a: &Tensor, belief: &[f64], known: Known, observed: Option<usize>) -> Vec<f64> {
    let mut prior = vec![0.0; grid.cells()];
    let mut held: Vec<usize> = Vec::new();
    let mut add = |prior: &mut [f64], q: usize, x: f64| {
        if prior[q] == 0.0 {
            held.push(q);
        }
        prior[q] += x;
    };
    for (s, &p) in belief.iter().enumerate() {
        if p == 0.0 {
            continue;
        }
        let spread = match known {
            Known::Move(m) => {
                let to = grid.step(s, m).filter(|&q| grid.is_free(q)).unwrap_or(s);
                add(&mut prior, to, (1.0 - SLACK) * MOVE_SUCCEEDS * p);
                add(&mut prior, s, (1.0 - SLACK) * (1.0 - MOVE_SUCCEEDS) * p);
                SLACK * p
            }
            Known::Unknown => p,
        };
        let near: Vec<usize> = grid.neighbours(s).collect();
        let share = spread / (near.len() + 1) as f64;
        add(&mut prior, s, share);
        for q in near {
            add(&mut prior, q, share);
        }
    }
    let Some(o) = observed else { return prior };
    held.sort_unstable();
    held.dedup();
    let mut post = vec![0.0; grid.cells()];
    for &s in &held {
        post[s] = prior[s] * a.at(o, s);
    }
    // (the cells outside `held` are 0 and add nothing to the sum)
    let mut z: f64 = held.iter().map(|&s| post[s]).sum();
    if z <= 0.0 {
        // the observation contradicts the prediction: start from it
        post = (0..grid.cells()).map(|s| a.at(o, s)).collect();
        z = post.iter().sum();
        post.iter_mut().for_each(|x| *x /= z);
        return post;
    }
    held.iter().for_each(|&s| post[s] /= z);
    post
}

/// The most probable cell (the first of equals).
pub fn argmax(p: &[f64]) -> usize {
    (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::navigation::position_likelihood;

    #[test]
    fn a_known_move_is_followed_and_an_unknown_one_is_found_by_the_sensor() {
        let g = Map::empty(5, 5);
        let a = position_likelihood(&g, 0.904);
        let mut b = vec![0.0; 25];
        b[12] = 1.0;
        let moved = track(&g, &a, &b, Known::Move(Move::Right), Some(13));
        assert_eq!(argmax(&moved), 13);
        // without the move, a stay-put prior would keep it on 12 against
        // the sensor; the spread prior lets the sensor find it on 13
        let unknown = track(&g, &a, &b, Known::Unknown, Some(13));
        assert_eq!(argmax(&unknown), 13);
        assert!((unknown.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let stayed = track(&g, &a, &b, Known::Move(Move::Wait), Some(13));
        assert_eq!(argmax(&stayed), 12, "a robot known to wait is not moved by one noisy reading");
        // one wrong reading of the own sensor does not move a robot known
        // to stand still, but a wrong belief gives way to readings that
        // keep contradicting it
        let own = position_likelihood(&g, 0.9952);
        let once = track(&g, &own, &b, Known::Move(Move::Wait), Some(13));
        assert_eq!(argmax(&once), 12);
        let mut wrong = b.clone();
        for _ in 0..3 {
            wrong = track(&g, &a, &wrong, Known::Move(Move::Wait), Some(7));
        }
        assert_eq!(argmax(&wrong), 7, "three readings of p7 win over certainty of p12");
    }
}
