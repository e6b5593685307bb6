//! Peers' intentions decoded once per process. A report goes to every
//! robot of a process as one shared `wire::Intention` (`team`'s bus,
//! `iibt sim`); decoded by each robot on its own, a team of N robots keeps
//! N^2 copies of the engine's form (a thousand robots on a warehouse: the
//! bulk of their memory). Robots given one [`Decoded`] keep one each.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, Weak};

use iibt::node::Intention;
use iibt_proto::messages as wire;

use crate::wire::{intention_in, Mismatch};

/// What one message decoded to: the message (weakly: while its address is
/// held it is no other's), the map's size it was checked against, the result.
struct Entry {
    message: Weak<wire::Intention>,
    cells: usize,
    decoded: Result<Arc<Intention>, Mismatch>,
}

/// A decoder of intentions that robots of one process share (a clone is
/// the same decoder). Decoding is [`intention_in`]'s: the result is the
/// same whether one robot or many ask, only kept once.
#[derive(Clone, Default)]
pub struct Decoded {
    seen: Arc<Mutex<Memo>>,
}

#[derive(Default)]
struct Memo {
    by_address: HashMap<usize, Entry>,
    /// The memo's size after its last sweep of messages nobody holds.
    swept: usize,
}

impl Decoded {
    /// `w` decoded for a map of `cells` cells ([`intention_in`]), once for
    /// every robot of this decoder that asks while `w` is held.
    pub fn intention(&self, w: &Arc<wire::Intention>, cells: usize) -> Result<Arc<Intention>, Mismatch> {
        let Ok(mut memo) = self.seen.lock() else {
            // a robot that panicked while holding it: decode alone
            return intention_in(wire::Intention::clone(w), cells).map(Arc::new);
        };
        let address = Arc::as_ptr(w) as usize;
        if let Some(e) = memo.by_address.get(&address) {
            if e.cells == cells && e.message.upgrade().is_some_and(|m| Arc::ptr_eq(&m, w)) {
                return e.decoded.clone();
            }
        }
        let decoded = intention_in(wire::Intention::clone(w), cells).map(Arc::new);
        let entry = Entry { message: Arc::downgrade(w), cells, decoded: decoded.clone() };
        memo.by_address.insert(address, entry);
        memo.sweep();
        decoded
    }
}

impl Memo {
    /// Forgets the messages nobody holds any more, each time the memo has
    /// doubled since the last sweep (amortised: a constant per message).
    fn sweep(&mut self) {
        if self.by_address.len() <= 2 * self.swept.max(64) {
            return;
        }
        self.by_address.retain(|_, e| e.message.strong_count() > 0);
        self.swept = self.by_address.len();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(robot: &str, tick: u64) -> Arc<wire::Intention> {
        Arc::new(wire::Intention {
            robot: robot.into(),
            tick,
            policy: "p".into(),
            factors: vec![robot.into()],
            steps: vec![vec!["up".into()], vec!["wait".into()]],
            top: vec![],
            goal: None,
            parts: vec![],
            assigned: Some(3),
        })
    }

    #[test]
    fn robots_sharing_a_decoder_share_one_intention_per_message() {
        let d = Decoded::default();
        let w = message("r2", 4);
        let (a, b) = (d.intention(&w, 49).unwrap(), d.clone().intention(&w, 49).unwrap());
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(*a, intention_in(wire::Intention::clone(&w), 49).unwrap());
        // an equal message that is another is decoded again
        let other = message("r2", 4);
        assert!(!Arc::ptr_eq(&a, &d.intention(&other, 49).unwrap()));
        // and a map of another size checks again
        assert!(d.intention(&w, 3).unwrap_err().0.contains("assigned goal cell 3"));
    }

    #[test]
    fn the_memo_forgets_messages_nobody_holds() {
        let d = Decoded::default();
        let kept = message("r1", 0);
        d.intention(&kept, 49).unwrap();
        for t in 1..1000 {
            d.intention(&message("r2", t), 49).unwrap();
        }
        let memo = d.seen.lock().unwrap();
        assert!(memo.by_address.len() <= 2 * memo.swept.max(64) + 1, "{} kept", memo.by_address.len());
        assert!(memo.by_address.contains_key(&(Arc::as_ptr(&kept) as usize)));
    }
}
