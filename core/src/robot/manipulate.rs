//! The manipulation tasks of section 6.2 as a robot builds them: two
//! robots, states loc, hold, place, free each, actions moveTo, pick, place,
//! idle, and the paper's 16 joint policies pi_k = (a_R1, a_R2), k = 4i + j.
//! The first robot (the placer) fetches the first object and places it onto
//! the second, which the second robot (the receiver) fetches and holds at
//! the rendezvous (the paper's Goal C).
//!
//! Three IIBT tasks: `hold` (IsHolding(obj): go to the object and pick it),
//! `place` (IsPlaced(Bottle, Plate), the placer: place once the receiver
//! holds its object at the rendezvous, else wait in s_free) and `deliver`
//! (IsMovingWith(Bottle, Plate), the receiver: bring the object to the
//! rendezvous and hold it there until the other is placed on it).
//! Preconditions are the paper's "Action specifications" table; f_L raises
//! the outcome that meets one by max(C) + 1 (l_loc, l_hold, l_place) and
//! lowers `place` while the peer is not ready. pi_stop (this robot idles)
//! is offered once the task's goal is observed.

use std::sync::Arc;

use crate::infer::{Efe, Error, FactorSpec, ModalitySpec, Model, Normalize, Policy, Table, Tensor};
use crate::node::{Amount, Literal, Predicate, Rule, TaskModel};
use crate::world::{Object, Place};

/// State indices.
pub const LOC: usize = 0;
/// Holding its object.
pub const HOLD: usize = 1;
/// The placement done.
pub const PLACE: usize = 2;
/// Idle, task-free.
pub const FREE: usize = 3;
/// Action names, in index order.
pub const ACTIONS: [&str; 4] = ["moveTo", "pick", "place", "idle"];
const IDLE: usize = 3;

/// Probability that moveTo, pick or place reaches its state in one step
/// (the paper gives no B; with 0.97 and gamma 1.06 the paper's first two
/// decisions come out at P = 0.255 and 0.204, as in
/// scenarios/models/manipulation-stage1.json).
pub const SUCCESS: f64 = 0.97;

/// What a robot of a manipulation scenario knows of the task.
#[derive(Clone, Debug)]
pub struct Manip {
    /// 0: the placer, 1: the receiver (factor order is scenario order).
    pub role: usize,
    /// The robots' world indices.
    pub world: [usize; 2],
    /// [the placer's object, the receiver's object].
    pub objects: [String; 2],
    /// Where each robot meets: a free neighbour of the rendezvous for the
    /// placer, the rendezvous for the receiver.
    pub meet: [usize; 2],
    /// The task model's A, B, D.
    pub model: Arc<Model>,
}

/// The model: one factor per robot (named by its id), A the paper's
/// 0.9 / 0.025 matrix normalised per column, B moving to the action's state
/// with probability [`SUCCESS`], D mostly free (0.85; 0.05 on each other
/// state, so that a task entered late believes what it observes: a D all
/// on free would keep the belief there against any observation).
pub fn model(ids: &[String; 2]) -> Result<Model, Error> {
    let states: Vec<String> = ["loc", "hold", "place", "free"].iter().map(|s| s.to_string()).collect();
    let b: Vec<(String, Table)> = ACTIONS
        .iter()
        .enumerate()
        .map(|(a, name)| {
            let mut t = Tensor::filled(vec![4, 4], 0.0);
            for s in 0..4 {
                if a == IDLE || s == a {
                    t.set(s, s, 1.0);
                } else {
                    t.set(a, s, SUCCESS);
                    t.set(s, s, 1.0 - SUCCESS);
                }
            }
            (name.to_string(), t.into())
        })
        .collect();
    let mut a = Tensor::filled(vec![4, 4], 0.025 / 0.975);
    for s in 0..4 {
        a.set(s, s, 0.9 / 0.975);
    }
    let factors = ids
        .iter()
        .map(|id| FactorSpec {
            name: id.clone(),
            states: states.clone(),
            d: Some(vec![0.05, 0.05, 0.05, 0.85]),
            b: b.clone(),
        })
        .collect();
    let modalities = ids
        .iter()
        .map(|id| ModalitySpec { name: format!("o_{id}"), factors: vec![id.clone()], a: a.clone().into() })
        .collect();
    Model::new(factors, modalities, Normalize::Reject)
}

/// The 16 joint policies, `pi{4i+j} (a_i,a_j)`, those whose own action is
/// in `own` only.
fn policies(role: usize, own: &[usize]) -> Vec<Policy> {
    (0..16)
        .filter(|k| own.contains(&if role == 0 { k / 4 } else { k % 4 }))
        .map(|k| Policy {
            name: format!("pi{k} ({},{})", ACTIONS[k / 4], ACTIONS[k % 4]),
            steps: vec![vec![k / 4, k % 4]],
            parts: Vec::new(),
        })
        .collect()
}

/// Where the robot's object lies now, if on a cell.
pub fn lying(objects: &[Object], name: &str) -> Option<usize> {
    objects.iter().find(|o| o.name == name).and_then(|o| if let Place::Cell(c) = o.at { Some(c) } else { None })
}

/// Whether robot (world index) `w` holds the object `name`.
pub fn holds(objects: &[Object], name: &str, w: usize) -> bool {
    objects.iter().any(|o| o.name == name && o.at == Place::Held(w))
}

impl Manip {
    /// Whether the placer's object is on the receiver's.
    pub fn placed(&self, objects: &[Object]) -> bool {
        objects.iter().any(|o| o.name == self.objects[0] && o.at == Place::On(self.objects[1].clone()))
    }

    /// The observed state of robot `k` (factor order) standing on `cell`,
    /// as the task names it.
    pub fn state(&self, task: &str, k: usize, cell: usize, objects: &[Object]) -> usize {
        let holding = holds(objects, &self.objects[k], self.world[k]);
        if task == "hold" {
            if holding {
                HOLD
            } else if lying(objects, &self.objects[k]) == Some(cell) {
                LOC
            } else {
                FREE
            }
        } else if self.placed(objects) {
            PLACE
        } else if holding && cell == self.meet[k] {
            LOC
        } else if holding {
            HOLD
        } else {
            FREE
        }
    }

    /// The names of the tasks [`Manip::task`] gives this robot's role.
    pub fn task_names(&self) -> &'static [&'static str] {
        if self.role == 0 {
            &["hold", "place"]
        } else {
            &["hold", "deliver"]
        }
    }

    /// The task named `name`, with this robot's goal observed or not.
    pub fn task(&self, name: &str, done: bool, gamma: f64, efe: Efe) -> Option<TaskModel> {
        let me = self.role;
        let lit = Literal::parse;
        let belief = |s: usize| Predicate::Belief { factor: me, states: vec![s], threshold: 0.5 };
        let (own_c, own_actions, prec, predicates): (Vec<f64>, Vec<usize>, Vec<Vec<Literal>>, _) = match name {
            "hold" => (
                vec![0.0, 1.0, 0.0, 0.0],
                vec![0, 1, 2, 3],
                vec![
                    vec![lit("!IsReached")],
                    vec![lit("IsReached"), lit("!IsHolding")],
                    vec![lit("IsReached"), lit("IsHolding"), lit("!IsPlaced")],
                    vec![],
                ],
                vec![
                    ("IsReached".to_string(), belief(LOC)),
                    ("IsHolding".to_string(), belief(HOLD)),
                    ("IsPlaced".to_string(), belief(PLACE)),
                ],
            ),
            "place" if me == 0 => (
                vec![0.0, 0.0, 1.0, 0.0],
                vec![0, 1, 2, 3],
                vec![
                    vec![lit("!IsReached")],
                    vec![lit("!IsHolding")],
                    vec![lit("IsReached"), lit("IsHolding"), lit("!IsPlaced"), lit("PeerReady")],
                    vec![],
                ],
                vec![
                    ("IsReached".to_string(), belief(LOC)),
                    ("IsHolding".to_string(), Predicate::External),
                    ("IsPlaced".to_string(), belief(PLACE)),
                    ("PeerReady".to_string(), Predicate::External),
                ],
            ),
            // the receiver neither picks nor puts down its object here
            "deliver" if me == 1 => (
                vec![1.0, 0.0, 2.0, 0.0],
                vec![0, 3],
                vec![vec![lit("!IsReached")], vec![lit("Never")], vec![lit("Never")], vec![]],
                vec![
                    ("IsReached".to_string(), belief(LOC)),
                    ("IsPlaced".to_string(), belief(PLACE)),
                    // never true: the receiver's pick and place are not
                    // available here, also when a peer's intention proposes them
                    ("Never".to_string(), Predicate::External),
                ],
            ),
            _ => return None,
        };
        let policies = policies(me, &own_actions);
        // pi_stop: this robot idles (and its peer too, as far as it knows)
        let stop = policies.iter().position(|p| p.steps[0] == [IDLE, IDLE])?;
        let mut c = vec![vec![0.0, 0.0, 0.0, 1.0]; 2];
        c[me] = own_c;
        let mut all_prec = vec![vec![Vec::new(); 4]; 2];
        all_prec[me] = prec;
        let rules = vec![
            Rule { literal: lit("IsReached"), modality: me, outcome: LOC, amount: Amount::AboveMax },
            Rule { literal: lit("IsHolding"), modality: me, outcome: HOLD, amount: Amount::AboveMax },
            Rule { literal: lit("IsPlaced"), modality: me, outcome: PLACE, amount: Amount::AboveMax },
            Rule { literal: lit("PeerReady"), modality: me, outcome: PLACE, amount: Amount::BelowMax },
        ];
        let mut unknown = vec![Some(IDLE); 2];
        unknown[me] = None;
        Some(TaskModel {
            model: self.model.clone(),
            own_factor: me,
            c,
            policies,
            prec: all_prec,
            predicates,
            rules,
            stop: done.then_some(stop),
            stop_prec: vec![],
            wait: stop,
            unknown_action: unknown,
            intention_prior: 1.0,
            follow_leader: false,
            prune: true,
            underway: Some(IDLE),
            fresh_after_halt: false,
            e: vec![],
            gamma,
            efe,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::infer::Inputs;

    #[test]
    fn the_first_decision_is_the_papers_pi3() {
        let ids = ["r1".to_string(), "r2".to_string()];
        let m = Manip {
            role: 0,
            world: [0, 1],
            objects: ["bottle".into(), "plate".into()],
            meet: [37, 38],
            model: Arc::new(model(&ids).unwrap()),
        };
        let t = m.task("hold", false, 1.06, Efe::Standard).unwrap();
        t.check().unwrap();
        // C after l_loc: [2, 1, 0, 0]
        let mut c = t.c.clone();
        c[0][LOC] += 2.0;
        let d = Inputs {
            beliefs: vec![vec![0.0, 0.0, 0.0, 1.0]; 2],
            c,
            observations: vec![None; 2],
            policies: t.policies.clone(),
            e: vec![],
            gamma: 1.06,
            efe: Efe::Standard,
        };
        let r = t.model.infer_policies(&d).unwrap();
        assert_eq!(t.policies[r.map].name, "pi3 (moveTo,idle)");
        assert!((r.q[r.map] - 0.255).abs() < 0.001, "P = {} (paper: 0.255)", r.q[r.map]);
    }
}
