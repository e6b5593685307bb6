//! The robot's own leaves, registered beside the IIBT node: the paper's
//! section 6.1 "Battery Enough?" condition and "MoveToCharger" action, and
//! the leaves of the traditional navigation tree (the baseline the IIBT
//! trees are compared with: nearest unclaimed goal, priority by id, one
//! A* step at a time, wait when the next cell is taken).

use crate::bt::{Category, FnLeaf, LeafCtx, PortSpec, Registry, Status, Value, ValueType};
use crate::node::{Intention, Meaning};
use crate::plan::shortest_path;
use crate::world::{Action, Move};

use super::env::RobotEnv;

type Ctx<'a> = LeafCtx<'a, RobotEnv>;

fn status(ok: bool) -> Status {
    if ok {
        Status::Success
    } else {
        Status::Failure
    }
}

/// Every leaf: id, category, ports, description.
fn specs() -> Vec<(&'static str, Category, Vec<PortSpec>, &'static str)> {
    let goal_in = || vec![PortSpec::input("goal", ValueType::Int, "the goal cell")];
    let at_in = || vec![PortSpec::input("at", ValueType::Str, "meet (its rendezvous cell) or object (its object)")];
    vec![
        ("BatteryEnough", Category::Condition, vec![], "the battery is above its low threshold (not away charging)"),
        ("MoveToCharger", Category::Action, vec![], "leaves the team, goes to its charger and charges until full"),
        ("TeamAtGoals", Category::Condition, vec![], "every robot stands on a different goal"),
        ("TeamConnected", Category::Condition, vec![], "every peer is connected and in the team"),
        ("HasWaypoint", Category::Condition, vec![], "a waypoint remains to visit"),
        ("MoveToWaypoint", Category::Action, vec![], "one step towards the first waypoint (waits when taken)"),
        (
            "SelectGoal",
            Category::Action,
            vec![PortSpec::output("goal", ValueType::Int, "the nearest goal no leading peer claims")],
            "picks the nearest goal that no robot before it (by id) claims",
        ),
        ("AwayFromGoal", Category::Condition, goal_in(), "the robot is not on the goal"),
        ("CellFree", Category::Condition, goal_in(), "no robot may stand on the next cell of the path"),
        ("NoReservation", Category::Condition, goal_in(), "no leading peer plans the next cell (or a swap)"),
        ("MoveToGoal", Category::Action, goal_in(), "one step along the A* path, announcing path and goal"),
        ("Wait", Category::Action, vec![], "stays this step, announcing the claim"),
        // section 6.2's conventional nodes
        ("IsReached", Category::Condition, at_in(), "the robot stands on the target"),
        ("MoveTo", Category::Action, at_in(), "one A* step towards the target; SUCCESS there"),
        ("IsHolding", Category::Condition, vec![], "the robot holds its object"),
        ("Pick", Category::Action, vec![], "picks its object up where it stands; SUCCESS once held"),
        ("IsPlaced", Category::Condition, vec![], "the first object is on the second"),
        ("PeerReady", Category::Condition, vec![], "the receiver holds its object at the rendezvous"),
        ("PlaceOnto", Category::Action, vec![], "places its object onto the receiver's; SUCCESS once placed"),
    ]
}

/// Declares the leaves (for tools that count or draw trees).
pub fn declare<E>(registry: &mut Registry<E>) {
    for (id, cat, ports, desc) in specs() {
        registry.declare_needing(
            id,
            cat,
            ports,
            desc,
            "a robot and its world (run the tree with iibt sim or iibt run)",
        );
    }
}

/// Registers the leaves on a robot's registry.
pub fn register(registry: &mut Registry<RobotEnv>) {
    for (id, cat, ports, desc) in specs() {
        let run: fn(&mut Ctx<'_>) -> Status = match id {
            "BatteryEnough" => battery_enough,
            "MoveToCharger" => move_to_charger,
            "TeamAtGoals" => |c| status(c.env().team_at_goals()),
            "TeamConnected" => |c| {
                let e = c.env();
                status(e.alive.len() + 1 >= e.order.len())
            },
            "HasWaypoint" => |c| status(!c.env().waypoints().is_empty()),
            "MoveToWaypoint" => move_to_waypoint,
            "SelectGoal" => select_goal,
            "AwayFromGoal" => |c| match goal(c) {
                Ok(g) => status(c.env().here() != g),
                Err(e) => fail(c, e),
            },
            "CellFree" => |c| next_check(c, |e, next| !e.occupied(next)),
            "NoReservation" => |c| next_check(c, |e, next| !e.reserved(next)),
            "MoveToGoal" => move_to_goal,
            "IsReached" => |c| match target(c) {
                Ok(t) => status(t == Some(c.env().here())),
                Err(e) => fail(c, e),
            },
            "MoveTo" => move_to,
            "IsHolding" => |c| status(c.env().holding_own()),
            "Pick" => |c| manipulate(c, |e| e.holding_own(), Action::Pick),
            "IsPlaced" => |c| status(c.env().placed()),
            "PeerReady" => |c| status(c.env().peer_ready()),
            "PlaceOnto" => |c| manipulate(c, |e| e.placed(), |_| Action::PlaceOn(String::new())),
            _ => wait,
        };
        registry.register(id, cat, ports, desc, move || Box::new(FnLeaf(run)));
    }
}

fn fail(ctx: &mut Ctx<'_>, message: String) -> Status {
    ctx.log(message);
    Status::Failure
}

/// "Battery Enough?": false from the observation that the level is at or
/// below the low threshold until the charger has filled it (the robot is
/// then away, detached from the team).
fn battery_enough(ctx: &mut Ctx<'_>) -> Status {
    let p = ctx.env().power();
    if p.charger.is_some() && p.level <= p.low {
        p.charging = true;
    }
    status(!p.charging)
}

/// MoveToCharger: RUNNING while it walks to its charger (around the peers,
/// who wait for it) and charges there; SUCCESS once full.
fn move_to_charger(ctx: &mut Ctx<'_>) -> Status {
    let env = ctx.env();
    let Some(charger) = env.power.charger else {
        return fail(ctx, "MoveToCharger: this robot has no charger".into());
    };
    if env.power.level >= env.power.capacity {
        env.power.charging = false;
        return Status::Success;
    }
    env.power.charging = true;
    env.out_intention = None;
    if env.here() == charger {
        env.act(Action::Charge);
    } else {
        // the team waits for it: it goes around them, and waits where it
        // cannot (a robot on its way never moves out of it)
        let m = env.step_towards(charger).filter(|&m| env.free_move(m)).unwrap_or(Move::Wait);
        env.act(Action::Move(m));
    }
    Status::Running
}

fn move_to_waypoint(ctx: &mut Ctx<'_>) -> Status {
    let env = ctx.env();
    let Some(&(w, _)) = env.waypoints().first() else { return Status::Failure };
    let m = env.step_towards(w).filter(|&m| env.free_move(m)).unwrap_or(Move::Wait);
    env.act(Action::Move(m));
    env.announce_path(format!("waypoint {}", env.map.name(w)), Meaning::Waypoint { waypoint: w }, w);
    Status::Running
}

fn select_goal(ctx: &mut Ctx<'_>) -> Status {
    let env = ctx.env();
    let me = env.order[0].clone();
    let claim_of = |i: &Intention| i.own_part().and_then(Meaning::goal);
    let at = env.estimates();
    // the goals of the robots before it, and the goals a peer already
    // holds (standing on the goal it claims, or done there)
    let mut claimed: Vec<usize> = env
        .intentions
        .values()
        .map(|(i, _)| &**i)
        .filter(|i| i.robot < me && env.alive.contains(&i.robot))
        .filter_map(claim_of)
        .collect();
    for (k, id) in env.order.iter().enumerate().skip(1) {
        let holds = env.stopped.contains(id) || env.intentions.get(id).and_then(|(i, _)| claim_of(i)) == Some(at[k]);
        if holds && env.goals.contains(&at[k]) {
            claimed.push(at[k]);
        }
    }
    let here = env.here();
    // keep the goal chosen before while no leader claims it (no flapping
    // between goals at equal distance)
    let kept = env.claim.filter(|g| !claimed.contains(g)).and_then(|g| {
        let p = shortest_path(&env.map, here, g)?;
        Some((p.len(), g))
    });
    let best = kept.or_else(|| {
        env.goals
            .iter()
            .filter(|g| !claimed.contains(g))
            .filter_map(|&g| shortest_path(&env.map, here, g).map(|p| (p.len(), g)))
            .min()
    });
    match best {
        Some((_, g)) => {
            env.claim = Some(g);
            match ctx.output("goal", Value::Int(g as i64)) {
                Ok(()) => Status::Success,
                Err(e) => fail(ctx, format!("SelectGoal: {e}")),
            }
        }
        None => {
            env.claim = None;
            Status::Failure
        }
    }
}

fn goal(ctx: &mut Ctx<'_>) -> Result<usize, String> {
    let g = ctx.input_i64("goal")?;
    let cells = ctx.env().map.cells();
    usize::try_from(g).ok().filter(|&g| g < cells).ok_or_else(|| format!("goal {g} is not a cell of the map"))
}

/// A check on the next cell of the path to the `goal` port.
fn next_check(ctx: &mut Ctx<'_>, ok: impl Fn(&RobotEnv, usize) -> bool) -> Status {
    let g = match goal(ctx) {
        Ok(g) => g,
        Err(e) => return fail(ctx, e),
    };
    let env = ctx.env();
    let here = env.here();
    match env.step_towards(g).and_then(|m| env.map.step(here, m)) {
        Some(next) => status(ok(env, next)),
        None => Status::Failure,
    }
}

fn move_to_goal(ctx: &mut Ctx<'_>) -> Status {
    let g = match goal(ctx) {
        Ok(g) => g,
        Err(e) => return fail(ctx, e),
    };
    let env = ctx.env();
    // the tree's conditions checked the next cell from the most probable
    // place; the move must also be safe from the others the filter allows
    let m = env.step_towards(g).filter(|&m| env.safe_everywhere(m)).unwrap_or(Move::Wait);
    env.act(Action::Move(m));
    env.announce_path(format!("goal {}", env.map.name(g)), Meaning::Goal { goal: g, rank: 0, waits: 0, via: None }, g);
    Status::Running
}

fn wait(ctx: &mut Ctx<'_>) -> Status {
    let env = ctx.env();
    env.act(Action::Move(Move::Wait));
    let me = env.order[0].clone();
    // waiting, it still claims its goal (for the robots after it)
    let (name, part) = match env.claim {
        Some(g) => (format!("goal {} wait", env.map.name(g)), Meaning::Goal { goal: g, rank: 0, waits: 1, via: None }),
        None => ("wait".to_string(), Meaning::Wait),
    };
    env.announce(Intention {
        robot: me.clone(),
        policy: name,
        factors: vec![me],
        steps: vec![vec!["wait".into()]],
        parts: vec![part],
        assigned: None,
    });
    Status::Running
}

fn target(ctx: &mut Ctx<'_>) -> Result<Option<usize>, String> {
    let at = ctx.input_str("at")?;
    ctx.env().target(&at)
}

fn move_to(ctx: &mut Ctx<'_>) -> Status {
    let to = match target(ctx) {
        Ok(Some(t)) => t,
        Ok(None) => return fail(ctx, "MoveTo: the target is not on a cell now".into()),
        Err(e) => return fail(ctx, e),
    };
    let env = ctx.env();
    if env.here() == to {
        return Status::Success;
    }
    let m = env.step_towards(to).filter(|&m| env.free_move(m)).unwrap_or(Move::Wait);
    env.act(Action::Move(m));
    Status::Running
}

/// Pick or PlaceOnto: SUCCESS once `done` holds, else the action (built
/// from this robot's object for Pick, the receiver's for PlaceOnto).
fn manipulate(ctx: &mut Ctx<'_>, done: fn(&RobotEnv) -> bool, action: fn(String) -> Action) -> Status {
    let env = ctx.env();
    if done(env) {
        return Status::Success;
    }
    let Some(m) = env.manip.as_ref() else {
        return fail(ctx, "this scenario has no manipulation task".into());
    };
    let a = match action(m.objects[m.role].clone()) {
        Action::PlaceOn(_) => Action::PlaceOn(m.objects[1].clone()),
        other => other,
    };
    env.act(a);
    Status::Running
}
