//! Scenario files: the shipped ones load, bad ones name file, line and key.

use std::path::Path;

use iibt::scenario::{Scenario, ScenarioError, TaskKind, Trigger};
use iibt::world::Event;

fn no_map(path: &str) -> Result<String, String> {
    Err(format!("no map {path} in this test"))
}

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, "s.toml", &mut no_map)
}

#[test]
fn the_shipped_scenarios_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            let s = Scenario::parse(&text, &path.display().to_string(), &mut no_map).unwrap_or_else(|e| panic!("{e}"));
            names.push(s.name.clone());
            if s.name == "factory" {
                assert_eq!(s.robots.iter().map(|r| r.start).collect::<Vec<_>>(), [2, 28, 45]);
                assert_eq!(s.robots.iter().map(|r| r.charger).collect::<Vec<_>>(), [Some(13), Some(27), Some(41)]);
                assert_eq!(s.robots[0].waypoints, [(4, 2.0)]);
                assert_eq!(s.goals, [24, 26, 32]);
                assert!(s.events.contains(&(Trigger::When(vec![(0, 4)]), Event::SetBattery(0, 15.0))));
                assert!(s.events.contains(&(Trigger::AtStep(12), Event::AddObstacle(31))));
            }
            if s.name == "conflict-obstacle" {
                assert_eq!(s.events, [(Trigger::When(vec![(0, 29)]), Event::AddObstacle(30))]);
            }
            if s.name == "manipulation" {
                assert_eq!(s.task, TaskKind::Manipulation { rendezvous: 38 });
                assert_eq!(s.objects.len(), 2);
            }
        }
    }
    names.sort();
    assert_eq!(names, ["conflict-obstacle", "factory", "manipulation", "two-robot-goals"]);
}

const GOOD: &str = r#"name = "t"
goals = [4, [1, 1]]

[map]
rows = ["...", "..@", "..."]

[[robots]]
id = "a"
start = 0

[[robots]]
id = "b"
start = [2, 2]

[task]
kind = "navigation"
"#;

fn expect(text: &str, line: usize, key: &str, part: &str) {
    let e = parse(text).expect_err("a bad scenario");
    assert_eq!((e.line, e.key.as_str()), (line, key), "{e}");
    assert!(e.message.contains(part), "{e}");
    assert!(e.to_string().starts_with(&format!("s.toml:{line}:")), "{e}");
}

#[test]
fn a_good_scenario_and_its_defaults() {
    let s = parse(GOOD).unwrap();
    assert_eq!(s.goals, [4, 4]);
    assert_eq!(s.robots[1].start, 8);
    assert_eq!((s.sensors.own, s.sensors.peer), (0.9952, 0.904));
    assert_eq!((s.k, s.max_delay, s.gamma, s.max_steps, s.tick_ms), (2, 0, 1.0, 100, 100));
}

#[test]
fn errors_name_line_and_key() {
    expect(&GOOD.replace("start = 0", "start = 9"), 9, "robots[0].start", "outside the 3x3 grid (cells 0 to 8)");
    expect(&GOOD.replace("start = 0", "start = 5"), 9, "robots[0].start", "blocked on the map");
    expect(&GOOD.replace("start = 0", "strat = 0"), 9, "robots[0].strat", "unknown field `strat`");
    expect(&GOOD.replace("id = \"b\"", "id = \"a\""), 11, "robots[1].id", "defined twice");
    expect(&GOOD.replace("id = \"b\"", "id = \"b/c\""), 11, "robots[1].id", "cannot name a robot");
    expect(&GOOD.replace("start = [2, 2]", "start = 0"), 13, "robots[1].start", "another robot's start");
    expect(&GOOD.replace("[4, [1, 1]]", "[4, [3, 1]]"), 2, "goals[1]", "outside the 3x3 grid");
    expect(
        &GOOD.replace("kind = \"navigation\"", "kind = \"dance\""),
        15,
        "task.kind",
        "expected \"navigation\" or \"manipulation\"",
    );
    expect(&GOOD.replace("name = \"t\"", "name = t"), 1, "", "");
    let with_event = |body: &str| format!("{GOOD}\n[[events]]\n{body}\n");
    expect(
        &with_event("at_step = 3\nadd_obstacle = 2\nremove_obstacle = 2"),
        18,
        "events[0]",
        "exactly one of add_obstacle",
    );
    expect(&with_event("when = { c = 2 }\nadd_obstacle = 2"), 18, "events[0].when.c", "no robot \"c\"");
    expect(&with_event("add_obstacle = 2"), 18, "events[0]", "exactly one of at_step or when");
    expect(
        &with_event("at_step = 1\nset_battery = { robot = \"z\", level = 3.0 }"),
        18,
        "events[0].set_battery.robot",
        "no robot",
    );
    let both = GOOD.replace("rows = [", "file = \"x.map\"\nrows = [");
    expect(&both, 4, "map", "exactly one of rows, file or generate");
    let missing_map = GOOD.replace("rows = [\"...\", \"..@\", \"...\"]", "file = \"x.map\"");
    expect(&missing_map, 4, "map.file", "no map x.map");
}

#[test]
fn maps_from_files_and_generators() {
    let text = GOOD.replace("rows = [\"...\", \"..@\", \"...\"]", "file = \"tiny.map\"");
    let mut read = |p: &str| {
        assert_eq!(p, "tiny.map");
        Ok("type octile\nheight 3\nwidth 3\nmap\n...\n..@\n...\n".to_string())
    };
    let s = Scenario::parse(&text, "s.toml", &mut read).unwrap();
    assert!(!s.grid.is_free(5));
    let generated = GOOD
        .replace("rows = [\"...\", \"..@\", \"...\"]", "generate = { style = \"empty\", width = 4, height = 3 }")
        .replace("goals = [4, [1, 1]]", "goals = [5]");
    assert_eq!(parse(&generated).unwrap().grid.width(), 4);
}
