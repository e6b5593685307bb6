//! `iibt chaos` end to end: one seeded run with a kill and a partition
//! over real daemons (hosts in network namespaces, where the machine can
//! make them; `.ci/run` requires them and runs the whole suite), its table,
//! and bad flags.

use std::process::{Command, Output};

fn iibt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iibt")).args(args).output().unwrap()
}

#[test]
fn one_run_with_a_kill_and_a_partition_holds_every_invariant() {
    let required = std::env::var("IIBT_REQUIRE_NETNS").is_ok_and(|v| v == "1");
    let dir = std::env::temp_dir().join(format!("iibt-chaos-test-{}", std::process::id()));
    let dir = dir.to_str().unwrap().to_string();
    // run 1 of seed 1: r1 killed, r1's link down (plan::second_kind)
    let mut args = vec!["chaos", "--runs", "7", "--only", "1", "--dir", &dir];
    if required {
        args.push("--require-netns");
    }
    let out = iibt(&args);
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stderr.contains("run   1: kill r"), "{stderr}");
    assert!(stdout.contains("runs that held every invariant: 1 of 1"), "{stdout}");
    assert!(stdout.contains("| kill | 1 | 0 |"), "{stdout}");
    if stderr.contains("on network namespaces") {
        assert!(stdout.contains("| partition | 1 | 0 |"), "{stdout}");
    } else {
        assert!(!required);
        assert!(stdout.contains("| partition | 0 | 1 |"), "skipped on loopback: {stdout}");
        eprintln!("network namespaces not available: the partition was skipped");
    }
    for row in ["0 vertex conflicts | 1 | 0", "0 edge (swap) conflicts | 1 | 0", "no daemon panicked | 1 | 0"] {
        assert!(stdout.contains(row), "{row}: {stdout}");
    }
    assert!(!std::path::Path::new(&dir).exists(), "a run that held leaves nothing behind");
}

#[test]
fn a_run_the_suite_does_not_have_and_a_team_of_one_exit_2() {
    let out = iibt(&["chaos", "--runs", "3", "--only", "3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--only 3: the suite has runs 0 to 2"));
    let solo = std::env::temp_dir().join(format!("iibt-chaos-solo-{}.toml", std::process::id()));
    std::fs::write(
        &solo,
        "name = \"solo\"\ngoals = [3]\n[map]\nrows = [\"....\"]\n[[robots]]\nid = \"r1\"\nstart = 0\n[task]\nkind = \"navigation\"\n",
    )
    .unwrap();
    let out = iibt(&["chaos", "--scenario", solo.to_str().unwrap()]);
    let _ = std::fs::remove_file(&solo);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least 2 robots"));
}
