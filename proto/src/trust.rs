//! What a receiver checks of every message and reply before it acts on it,
//! whatever carried it: that the body's sender may speak on the key it came
//! on ([`check_speaker`]), and that it is newer than what that sender said
//! there before ([`Freshness`]). Over mutual TLS the access rules bind a key
//! to a certificate (docs/SECURITY.md); these checks bind the body to the
//! key, so that no member passes for another in what it says, and a
//! captured message sent again is dropped. Without TLS they hold a
//! careless or buggy sender to its keys, not an attacker: plain mode
//! trusts its network.

use std::collections::HashMap;

use crate::messages::*;

/// Who may say a message: the world, one robot, or anyone (`ctl`'s
/// commands, which the access rules confine to `ctl-admin`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Speaker<'a> {
    /// Only the world: `iibt/<swarm>/world/...`, sender `world`.
    World,
    /// Only this robot: `iibt/<swarm>/robot/<id>/...`, sender `<id>`.
    Robot(&'a str),
    /// Anyone on `iibt/<swarm>/world/cmd`.
    Anyone,
}

/// A message body, and who it speaks for.
pub trait Said {
    /// Who may say it.
    fn speaker(&self) -> Speaker<'_>;
}

macro_rules! said_by_robot {
    ($($t:ty),*) => {$(
        impl Said for $t {
            fn speaker(&self) -> Speaker<'_> {
                Speaker::Robot(&self.robot)
            }
        }
    )*};
}
said_by_robot!(Intention, Summary, Ticked, ActionRequest, RobotState);

macro_rules! said_by_world {
    ($($t:ty),*) => {$(
        impl Said for $t {
            fn speaker(&self) -> Speaker<'_> {
                Speaker::World
            }
        }
    )*};
}
said_by_world!(Observation, WorldEvent, Step, WorldState, CommandReply);

impl Said for Command {
    fn speaker(&self) -> Speaker<'_> {
        Speaker::Anyone
    }
}

/// Whether `body`, from `sender`, may arrive on `key`
/// (`iibt/<swarm>/<kind>/<name>/...`): a robot's message (or reply) only
/// on its own `robot/<id>/...` and from itself, a world's only on
/// `world/...` and from `world`, a command only on `world/cmd`. Why not,
/// in words.
pub fn check_speaker<T: Said>(key: &str, sender: &str, body: &T) -> Result<(), String> {
    let mut chunks = key.split('/').skip(2);
    let (kind, name) = (chunks.next().unwrap_or(""), chunks.next().unwrap_or(""));
    match body.speaker() {
        Speaker::Robot(id) if kind != "robot" => Err(format!("a message of robot {id:?} on a key that is no robot's")),
        Speaker::Robot(id) if name != id => Err(format!("a message of {id:?} on robot {name:?}'s key")),
        Speaker::Robot(id) if sender != id => Err(format!("a message of {id:?} in an envelope from {sender:?}")),
        Speaker::World if kind != "world" => Err(format!("a world's message on {kind}/{name}, not the world's key")),
        Speaker::World if sender != "world" => Err(format!("a world's message from {sender:?}, not the world")),
        Speaker::Anyone if (kind, name) != ("world", "cmd") => Err("a command on another key than world/cmd".into()),
        _ => Ok(()),
    }
}

/// The sessions of each sender on each key and the last seq accepted of
/// each; a message is fresh when its session is one of them and its seq
/// higher than the last, or its session newer than all of them (a
/// restarted sender: its session is its start time,
/// [`crate::Envelope::session`]). A message of an older session it does
/// not know is a replay, or its host's clock went back across a restart,
/// which this check cannot tell apart: it is dropped either way (and
/// counted). A session later than the receiver's clock by more than
/// [`Freshness::SKEW_US`] cannot be a start time and is dropped, so that
/// one forged session far ahead cannot shut a sender's restarts out for
/// good; the few sessions kept per sender let a sender's current session
/// go on after someone forged a later one.
#[derive(Debug, Default)]
pub struct Freshness {
    last: HashMap<(String, String), Sessions>,
    accepted: u64,
}

#[derive(Clone, Debug)]
struct Sessions {
    /// (session, last seq), oldest first, at most `Freshness::SESSIONS`.
    seen: Vec<(u64, u64)>,
    /// `Freshness::accepted` when it was last updated, for eviction.
    at: u64,
}

impl Freshness {
    /// The number of (key, sender) pairs kept; past it the one heard from
    /// least recently is forgotten (a flood of made-up senders must not
    /// grow a daemon without bound).
    pub const KEEP: usize = 1 << 16;
    /// Sessions kept per key and sender.
    pub const SESSIONS: usize = 4;
    /// How far a session may be ahead of the receiver's clock
    /// (microseconds): clocks of the swarm's hosts may differ by this much.
    pub const SKEW_US: u64 = 10 * 60 * 1_000_000;

    /// Nothing accepted yet.
    pub fn new() -> Freshness {
        Freshness::default()
    }

    /// Accepts the message `seq` of `sender`'s `session` on `key` if it is
    /// fresh, at `now_us` by the receiver's clock (microseconds since the
    /// Unix epoch), and remembers it; why not, in words.
    pub fn check(&mut self, key: &str, sender: &str, session: u64, seq: u64, now_us: u64) -> Result<(), String> {
        if session > now_us.saturating_add(Self::SKEW_US) {
            return Err(format!("a session of {sender:?} that starts {} s from now", (session - now_us) / 1_000_000));
        }
        self.accepted += 1;
        let at = self.accepted;
        let slot = (key.to_string(), sender.to_string());
        if let Some(known) = self.last.get_mut(&slot) {
            known.at = at;
            if let Some(last) = known.seen.iter_mut().find(|(s, _)| *s == session) {
                if seq <= last.1 {
                    return Err(format!("seq {seq} of {sender:?}, not after {}: replayed or duplicated", last.1));
                }
                last.1 = seq;
                return Ok(());
            }
            let newest = known.seen.last().map_or(0, |(s, _)| *s);
            if session < newest {
                return Err(format!(
                    "a message of an older session of {sender:?} ({session} < {newest}): replayed, \
                     or its clock went back across a restart"
                ));
            }
            known.seen.push((session, seq));
            if known.seen.len() > Self::SESSIONS {
                known.seen.remove(0);
            }
            return Ok(());
        }
        if self.last.len() >= Self::KEEP {
            if let Some(oldest) = self.last.iter().min_by_key(|(_, l)| l.at).map(|(k, _)| k.clone()) {
                self.last.remove(&oldest);
            }
        }
        self.last.insert(slot, Sessions { seen: vec![(session, seq)], at });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ticked(robot: &str) -> Ticked {
        Ticked {
            robot: robot.into(),
            tick: 0,
            announced: false,
            status: NodeStatus::Running,
            charging: false,
            intention: None,
        }
    }

    #[test]
    fn a_body_speaks_only_on_its_own_key_and_from_itself() {
        let k = "iibt/s/robot/r1/ticked";
        assert_eq!(check_speaker(k, "r1", &ticked("r1")), Ok(()));
        assert!(check_speaker(k, "r1", &ticked("r2")).unwrap_err().contains("of \"r2\" on robot \"r1\"'s key"));
        assert!(check_speaker(k, "r2", &ticked("r1")).unwrap_err().contains("envelope from \"r2\""));
        assert!(check_speaker("iibt/s/world/step", "r1", &ticked("r1")).is_err());
        let step = Step { tick: 1, robots: vec![], violations: 0, finished: None };
        assert_eq!(check_speaker("iibt/s/world/step", "world", &step), Ok(()));
        assert!(check_speaker("iibt/s/world/step", "r2", &step).unwrap_err().contains("from \"r2\", not the world"));
        assert!(check_speaker("iibt/s/robot/world/step", "world", &step).is_err());
        let reply: CommandReply = Err("no".into());
        assert_eq!(check_speaker("iibt/s/world/cmd", "world", &reply), Ok(()), "the world answers a command");
        assert_eq!(check_speaker("iibt/s/world/cmd", "ctl-7", &Command::Pause), Ok(()));
        assert!(check_speaker("iibt/s/world/step", "ctl-7", &Command::Pause).is_err());
    }

    #[test]
    fn only_newer_messages_are_fresh() {
        let mut f = Freshness::new();
        let now = 1_000_000_000;
        let k = "iibt/s/robot/r1/ticked";
        assert_eq!(f.check(k, "r1", 100, 1, now), Ok(()));
        assert_eq!(f.check(k, "r1", 100, 2, now), Ok(()));
        assert!(f.check(k, "r1", 100, 2, now).unwrap_err().contains("replayed or duplicated"));
        assert!(f.check(k, "r1", 100, 1, now).is_err());
        // another key of the same sender has a sequence of its own
        assert_eq!(f.check("iibt/s/robot/r1/summary", "r1", 100, 1, now), Ok(()));
        // a restarted sender: a newer session, its seq from 1 again
        assert_eq!(f.check(k, "r1", 200, 1, now), Ok(()));
        assert!(f.check(k, "r1", 100, 2, now).unwrap_err().contains("replayed"), "the old session's seq");
        assert!(f.check(k, "r1", 150, 9, now).unwrap_err().contains("older session"));
        assert_eq!(f.check(k, "r1", 200, 2, now), Ok(()));
    }

    #[test]
    fn a_forged_later_session_shuts_nobody_out() {
        let mut f = Freshness::new();
        let now = 1_000_000_000_000;
        let k = "iibt/s/world/step";
        assert_eq!(f.check(k, "world", now - 5, 1, now), Ok(()));
        let far = now + Freshness::SKEW_US + 1;
        assert!(f.check(k, "world", far, 1, now).unwrap_err().contains("from now"));
        assert_eq!(f.check(k, "world", now + 60_000_000, 1, now), Ok(()), "within the skew: a later session");
        // the world's own session goes on
        assert_eq!(f.check(k, "world", now - 5, 2, now), Ok(()));
        // and once the clock passed the forged one, a restarted world is heard
        let later = now + 61_000_000;
        assert_eq!(f.check(k, "world", later, 1, later), Ok(()));
    }

    #[test]
    fn a_flood_of_senders_is_bounded() {
        let mut f = Freshness::new();
        for i in 0..Freshness::KEEP + 10 {
            f.check("iibt/s/world/cmd", &format!("ctl-{i}"), 1, 1, 10).unwrap();
        }
        assert_eq!(f.last.len(), Freshness::KEEP);
        // the newest are kept: a replay of one of them is still seen
        assert!(f.check("iibt/s/world/cmd", &format!("ctl-{}", Freshness::KEEP + 9), 1, 1, 10).is_err());
    }
}
