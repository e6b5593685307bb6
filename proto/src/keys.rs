//! Key expressions, one swarm per prefix (`iibt/<swarm>/...`), so that two
//! swarms share a Zenoh network without seeing each other.

/// `iibt/<swarm>/alive/<robot>`: a robot's liveliness token.
pub fn alive(swarm: &str, robot: &str) -> String {
    format!("iibt/{swarm}/alive/{robot}")
}

/// `iibt/<swarm>/alive/*`: every liveliness token of the swarm.
pub fn alive_all(swarm: &str) -> String {
    format!("iibt/{swarm}/alive/*")
}

/// `iibt/<swarm>/world/alive`: the world daemon's liveliness token (apart
/// from the robots' tokens, so that no robot id can clash with it).
pub fn world_alive(swarm: &str) -> String {
    format!("iibt/{swarm}/world/alive")
}

/// The topics a robot publishes or serves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotTopic {
    /// Its chosen policy.
    Intention,
    /// Its joint-observation summary (for the run's record).
    Summary,
    /// What its peers need of the summary (`messages::Ticked`).
    Ticked,
    /// Its action request to the world.
    Action,
    /// Its state queryable.
    State,
}

impl RobotTopic {
    fn as_str(self) -> &'static str {
        match self {
            RobotTopic::Intention => "intention",
            RobotTopic::Summary => "summary",
            RobotTopic::Ticked => "ticked",
            RobotTopic::Action => "action",
            RobotTopic::State => "state",
        }
    }
}

/// `iibt/<swarm>/robot/<id>/<topic>`; `id` may be `*`.
pub fn robot(swarm: &str, id: &str, topic: RobotTopic) -> String {
    format!("iibt/{swarm}/robot/{id}/{}", topic.as_str())
}

/// `iibt/<swarm>/world/obs/<robot>`: the world's observation for one robot.
pub fn world_observation(swarm: &str, robot: &str) -> String {
    format!("iibt/{swarm}/world/obs/{robot}")
}

/// `iibt/<swarm>/world/<topic>` for `event`, `step`, `state` and `cmd`.
pub fn world(swarm: &str, topic: &str) -> String {
    format!("iibt/{swarm}/world/{topic}")
}

/// Whether `name` can stand as one chunk of a key expression: non-empty,
/// and none of `/ * $ ? #`.
pub fn is_valid_chunk(name: &str) -> bool {
    !name.is_empty() && !name.contains(['/', '*', '$', '?', '#'])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_scheme() {
        assert_eq!(alive("lab", "r1"), "iibt/lab/alive/r1");
        assert_eq!(robot("lab", "r2", RobotTopic::Intention), "iibt/lab/robot/r2/intention");
        assert_eq!(world_observation("lab", "r1"), "iibt/lab/world/obs/r1");
        assert_eq!(world("lab", "cmd"), "iibt/lab/world/cmd");
        assert!(is_valid_chunk("r1") && !is_valid_chunk("a/b") && !is_valid_chunk(""));
    }
}
