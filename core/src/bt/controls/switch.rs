//! Switch2..Switch6: N cases and N + 1 children; ticks the child of the
//! first `case_k` equal to `variable`, else the last (default) child.
//!
//! Equality as BT.CPP's: the same string, or both integers and equal, or
//! both numbers within a float epsilon. A `variable` that cannot be read
//! (an entry not written yet) selects the default. When the selection
//! changes while a child runs, that child is halted.
//!
//! State: `idx` the running child + 1 (0: none).

use crate::bt::status::Status;
use crate::bt::tree::{NodeId, Tree};
use crate::bt::value::ValueType;

fn same(a: &str, b: &str) -> bool {
    if a == b {
        return true;
    }
    let (a, b) = (a.trim(), b.trim());
    if let (Ok(x), Ok(y)) = (a.parse::<i64>(), b.parse::<i64>()) {
        return x == y;
    }
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => (x - y).abs() <= f32::EPSILON as f64,
        _ => false,
    }
}

pub(crate) fn tick<E>(t: &mut Tree<E>, id: NodeId, env: &mut E, cases: usize) -> Status {
    let n = t.child_count(id);
    if n != cases + 1 {
        return t.fail(id, format!("has {n} children, expected {} ({cases} cases and the default)", cases + 1));
    }
    let mut chosen = cases;
    if let Ok(var) = t.input(id, "variable", ValueType::Str) {
        let var = var.to_string();
        for k in 0..cases {
            if let Ok(case) = t.input(id, &format!("case_{}", k + 1), ValueType::Str) {
                if same(&var, &case.to_string()) {
                    chosen = k;
                    break;
                }
            }
        }
    }
    let running = t.state(id).idx;
    if running != 0 && running - 1 != chosen {
        let old = t.child(id, running - 1);
        t.halt_child(old, env);
    }
    let c = t.child(id, chosen);
    match t.execute(c, env) {
        Status::Skipped => {
            t.state(id).idx = 0;
            Status::Skipped
        }
        Status::Running => {
            t.state(id).idx = chosen + 1;
            Status::Running
        }
        s => {
            t.reset_children(id, env);
            t.state(id).idx = 0;
            s
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn equality() {
        assert!(super::same("2", "2.0"));
        assert!(super::same("foo", "foo"));
        assert!(!super::same("1abc", "1"));
        assert!(!super::same("a", "b"));
    }
}
