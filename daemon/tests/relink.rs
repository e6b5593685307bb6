//! A peer whose token is up but that never says anything (a link broken on
//! one side only, as the chaos suite found after a restart and a freeze):
//! the robot opens its Zenoh session again after three waits for it
//! (`iibt_swarm::robot::RELINK_AFTER`), and is back on the new session,
//! alive to the world and answering, stepping on.

mod swarm;

use std::time::Duration;

use iibt_proto::keys;
use swarm::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_robot_that_hears_nothing_from_a_peer_it_sees_alive_opens_its_session_again() {
    let _one = ONE_AT_A_TIME.lock().await;
    // only r1 runs; the test's own session holds r2's token and says nothing
    let sw = Swarm::start("two-robot-goals.toml", &["r1"], 100);
    let s = sw.session().await;
    let token = s.liveliness().declare_token(keys::alive(&sw.name, "r2")).await.unwrap();
    let log = || {
        let mut text = String::new();
        for e in std::fs::read_dir(&sw.dir).unwrap().flatten() {
            if e.file_name().to_string_lossy().starts_with("r1-") {
                text += &std::fs::read_to_string(e.path()).unwrap_or_default();
            }
        }
        text
    };
    // the world waits 3 s for r2's request each step, r1 1 s for r2's plan
    let relinked =
        wait_for(Duration::from_secs(40), || async { log().contains("opening the session again").then_some(()) }).await;
    assert!(relinked.is_some(), "r1 never opened its session again\n{}", sw.logs());
    let tick = world_state(&s, &sw.name).await.map(|w| w.tick).unwrap_or(0);
    // back: the world counts it alive, it answers, and the steps go on
    let back = wait_for(Duration::from_secs(20), || async {
        let w = world_state(&s, &sw.name).await?;
        let r1 = robot_state(&s, &sw.name, "r1").await?;
        (w.alive.contains(&"r1".to_string()) && w.tick > tick + 1 && r1.alive.contains(&"r2".to_string()))
            .then_some(w.tick)
    })
    .await;
    assert!(back.is_some(), "r1 did not come back on its new session\n{}", sw.logs());
    drop(token);
    s.close().await.unwrap();
}
