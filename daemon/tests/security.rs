//! The swarm over mutual TLS with access control (docs/SECURITY.md): the
//! certificates and configurations of `iibt certs`, daemons on `tls/`
//! endpoints. A daemon with a certificate from another CA hears nothing and
//! is heard by no one; a robot's certificate publishing on another robot's
//! key or on the world's is denied by every daemon and the run goes on;
//! `ctl` reads and cannot command, `ctl-admin` commands.

mod swarm;

use std::process::Command;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use iibt_proto::keys::{self, RobotTopic};
use iibt_proto::messages as wire;
use serde_json::Value;
use swarm::*;

fn json(out: &std::process::Output) -> Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("not JSON ({e}): {}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
    })
}

/// Counts what a session hears from the others on the whole swarm.
async fn listener(s: &zenoh::Session, swarm: &str) -> (zenoh::pubsub::Subscriber<()>, Arc<AtomicU64>) {
    listen_on(s, &format!("iibt/{swarm}/**")).await
}

/// Counts what a session hears from the others on `key`.
async fn listen_on(s: &zenoh::Session, key: &str) -> (zenoh::pubsub::Subscriber<()>, Arc<AtomicU64>) {
    let heard = Arc::new(AtomicU64::new(0));
    let h = heard.clone();
    let sub = s
        .declare_subscriber(key.to_string())
        .allowed_origin(zenoh::sample::Locality::Remote)
        .callback(move |_| {
            h.fetch_add(1, Ordering::Relaxed);
        })
        .await
        .unwrap();
    (sub, heard)
}

async fn burst(s: &zenoh::Session, key: &str) {
    let block = zenoh::qos::CongestionControl::Block;
    for bytes in [vec![0xffu8; 9], b"forged".to_vec(), envelope(wire::Command::Pause)] {
        s.put(key, bytes).congestion_control(block).await.unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn outsiders_and_forgers_are_shut_out_and_the_run_goes_on() {
    let _one = ONE_AT_A_TIME.lock().await;
    let (sw, admin) = Swarm::start_secure_watched("factory.toml", &["r1", "r2", "r3"], 300).await;
    let certs = sw.certs.clone().unwrap();
    let name = sw.name.clone();

    // another CA's certificate, even under a member's name: nothing either way
    let foreign = sw.dir.join("foreign");
    make_certs(&sw.scenario, &name, &foreign);
    let outsider = sw.session_with(&foreign.join("r2.json5")).await;
    let (_o, outsider_heard) = listener(&outsider, &name).await;
    burst(&outsider, &keys::robot(&name, "r1", RobotTopic::Ticked)).await;
    burst(&outsider, &keys::world(&name, "step")).await;

    // r2's own certificate, on r1's key and on the world's: denied
    // (it may subscribe to the world's steps, not to the whole swarm)
    let insider = sw.session_with(&certs.join("r2.json5")).await;
    let (_i, insider_heard) = listen_on(&insider, &keys::world(&name, "step")).await;
    burst(&insider, &keys::robot(&name, "r1", RobotTopic::Intention)).await;
    burst(&insider, &keys::robot(&name, "r1", RobotTopic::Ticked)).await;
    burst(&insider, &keys::world(&name, "step")).await;
    burst(&insider, &keys::world(&name, "event")).await;
    burst(&insider, &keys::world_observation(&name, "r3")).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let counts = |s: Option<wire::RobotState>| s.map(|s| s.dropped.total());
    let before = (
        counts(robot_state(&admin, &name, "r1").await),
        counts(robot_state(&admin, &name, "r3").await),
        world_state(&admin, &name).await.map(|w| w.dropped.total()),
    );
    assert_eq!(before, (Some(0), Some(0), Some(0)), "a forged message got through\n{}", sw.logs());
    assert_eq!(outsider_heard.load(Ordering::Relaxed), 0, "the outsider heard the swarm");
    assert!(insider_heard.load(Ordering::Relaxed) > 0, "a member hears the swarm");

    // the same session on r2's own key is let through (and dropped as
    // garbage by the robots that decode it): the denial above is the rule's
    burst(&insider, &keys::robot(&name, "r2", RobotTopic::Ticked)).await;
    let through = wait_for(Duration::from_secs(5), || async {
        robot_state(&admin, &name, "r3").await.filter(|s| s.dropped.total() > 0)
    })
    .await;
    assert!(through.is_some(), "r2's messages on its own key did not arrive\n{}", sw.logs());

    // ctl reads and cannot command; ctl-admin commands
    let status = sw.ctl_as(&certs.join("ctl.json5"), &["status", "--json"]);
    assert!(status.status.success(), "ctl status: {}", String::from_utf8_lossy(&status.stderr));
    let denied = sw.ctl_as(&certs.join("ctl.json5"), &["pause"]);
    assert!(!denied.status.success(), "a read-only ctl paused the world");
    let w = world_state(&admin, &name).await.unwrap();
    assert!(!w.paused, "a read-only ctl paused the world");
    let paused = sw.ctl_as(&certs.join("ctl-admin.json5"), &["pause"]);
    assert!(paused.status.success(), "ctl-admin pause: {}", String::from_utf8_lossy(&paused.stderr));
    assert!(world_state(&admin, &name).await.unwrap().paused);
    let resumed = sw.ctl_as(&certs.join("ctl-admin.json5"), &["resume"]);
    assert!(resumed.status.success(), "ctl-admin resume: {}", String::from_utf8_lossy(&resumed.stderr));
    // a ctl of another CA reads nothing
    let stranger = sw.ctl_as(&foreign.join("ctl.json5"), &["status"]);
    assert!(!stranger.status.success(), "a ctl of another CA read the swarm");

    succeeded(&admin, &sw, Duration::from_secs(60)).await;
    for s in [outsider, insider, admin] {
        s.close().await.unwrap();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn iibt_run_secure_ends_every_paper_scenario_as_the_simulator_says() {
    let _one = ONE_AT_A_TIME.lock().await;
    for name in ["two-robot-goals.toml", "conflict-obstacle.toml", "factory.toml", "manipulation.toml"] {
        let file = scenario(name);
        let sim = Command::new(bin()).arg("sim").arg(&file).arg("--json").output().unwrap();
        let logs = std::env::temp_dir().join(format!("iibt-secure-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&logs);
        let run = Command::new(bin())
            .arg("run")
            .arg(&file)
            .arg("--logs")
            .arg(&logs)
            .args([
                "--json",
                "--secure",
                "--port",
                "0",
                "--period-ms",
                "30",
                "--swarm",
                &format!("tls{}", std::process::id()),
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "iibt run --secure {name}: {stderr}");
        // a run of honest daemons refuses nothing and is denied nothing
        assert!(!stderr.contains("refused") && !stderr.contains("denied"), "{name}: {stderr}");
        for log in
            std::fs::read_dir(&logs).unwrap().flatten().filter(|f| f.path().extension().is_some_and(|e| e == "log"))
        {
            let text = std::fs::read_to_string(log.path()).unwrap();
            assert!(!text.contains("denied") && !text.contains("dropped"), "{name}: {}: {text}", log.path().display());
        }
        let _ = std::fs::remove_dir_all(&logs);
        let (sim, run) = (json(&sim), json(&run));
        for k in ["success", "makespan", "violations", "robots", "decisions", "messages"] {
            assert_eq!(run[k], sim[k], "{name}: {k} differs between iibt run --secure and iibt sim");
        }
    }
}
