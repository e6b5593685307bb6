//! Scenario files: the shipped ones load, bad ones name file, line and key.

use std::path::Path;

use iibt::scenario::navigation::{together_failure, Arrival};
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
    let examples = std::fs::read_dir(dir.join("examples")).unwrap();
    for entry in std::fs::read_dir(&dir).unwrap().chain(examples) {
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
                // at_step = 11: after 11 moves, before the robots decide at step 11
                assert!(s.events.contains(&(Trigger::AtStep(11), Event::AddObstacle(31))));
            }
            if s.name == "conflict-obstacle" {
                assert_eq!(s.events, [(Trigger::When(vec![(0, 29)]), Event::AddObstacle(30))]);
            }
            // the paper's navigation scenarios arrive together
            let together = ["two-robot-goals", "conflict-obstacle", "factory"].contains(&s.name.as_str());
            let want =
                if together { Arrival::Together { failure: together_failure(s.robots.len()) } } else { Arrival::Any };
            assert_eq!(s.arrival, want, "{}", s.name);
            if s.name == "manipulation" {
                assert_eq!(s.task, TaskKind::Manipulation { rendezvous: 38 });
                assert_eq!(s.objects.len(), 2);
            }
        }
    }
    names.sort();
    assert_eq!(
        names,
        ["conflict-obstacle", "corridor", "crowd-16", "factory", "manipulation", "stations", "two-robot-goals"]
    );
}

const GOOD: &str = r#"name = "t"
goals = [4, "p6"]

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
    assert_eq!(s.interact, 4, "a robot and its 3 nearest peers");
    assert_eq!(s.goals, [4, 6]);
    assert_eq!(s.robots[1].start, 8);
    assert_eq!((s.sensors.own, s.sensors.peer), (0.9952, 0.904));
    assert_eq!((s.k, s.max_delay, s.gamma, s.max_steps, s.tick_ms), (2, 0, 1.0, 100, 100));
    assert_eq!(s.arrival, Arrival::Any);
    let together =
        parse(&GOOD.replace("kind = \"navigation\"", "kind = \"navigation\"\narrive = \"together\"")).unwrap();
    assert_eq!(together.arrival, Arrival::Together { failure: -2.0 }, "-2 (robots - 1) for two");
    let own = GOOD.replace("kind = \"navigation\"", "kind = \"navigation\"\narrive = \"together\"\nfailure = -5.5");
    assert_eq!(parse(&own).unwrap().arrival, Arrival::Together { failure: -5.5 });
    assert_eq!(together_failure(3), -4.0);
}

#[test]
fn errors_name_line_and_key() {
    expect(&GOOD.replace("start = 0", "start = 9"), 9, "robots[0].start", "outside the 3x3 grid (cells 0 to 8)");
    expect(&GOOD.replace("start = 0", "start = 5"), 9, "robots[0].start", "blocked on the map");
    expect(&GOOD.replace("start = 0", "strat = 0"), 9, "robots[0].strat", "unknown field `strat`");
    expect(&GOOD.replace("id = \"b\"", "id = \"a\""), 11, "robots[1].id", "defined twice");
    expect(&GOOD.replace("id = \"b\"", "id = \"b/c\""), 11, "robots[1].id", "cannot name a robot");
    expect(&GOOD.replace("start = [2, 2]", "start = 0"), 13, "robots[1].start", "another robot's start");
    expect(&GOOD.replace("[4, \"p6\"]", "[4, [3, 1]]"), 2, "goals[1]", "outside the 3x3 grid");
    expect(
        &GOOD.replace("kind = \"navigation\"", "kind = \"dance\""),
        15,
        "task.kind",
        "expected \"navigation\" or \"manipulation\"",
    );
    expect(&GOOD.replace("name = \"t\"", "name = t"), 1, "", "");
    let task = |extra: &str| GOOD.replace("kind = \"navigation\"", &format!("kind = \"navigation\"\n{extra}"));
    expect(&task("arrive = \"soon\""), 17, "task.arrive", "expected \"together\" or \"any\"");
    expect(&task("failure = -1.0"), 17, "task.failure", "it needs arrive = \"together\"");
    expect(&task("arrive = \"together\"\nfailure = 1.0"), 18, "task.failure", "expected a number <= 0");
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
    expect(&both, 4, "map", "exactly one of rows, file, generate or graph");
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
    assert!(!s.map.is_free(5));
    let generated = GOOD
        .replace("rows = [\"...\", \"..@\", \"...\"]", "generate = { style = \"empty\", width = 4, height = 3 }")
        .replace("goals = [4, \"p6\"]", "goals = [5, 6]");
    assert_eq!(parse(&generated).unwrap().map.width(), 4);
}

#[test]
fn a_cell_is_an_index_a_name_or_x_y_and_nothing_else() {
    let s =
        parse(&GOOD.replace("start = 0", "start = \"p0\"").replace("goals = [4, \"p6\"]", "goals = [\"p4\", [0, 2]]"))
            .unwrap();
    assert_eq!((s.robots[0].start, s.goals.as_slice()), (0, [4, 6].as_slice()));
    let forms = "a cell: an index such as 24, \"p24\", [x, y], or a station's name";
    expect(&GOOD.replace("start = 0", "start = -1"), 9, "robots[0].start", forms);
    expect(&GOOD.replace("start = 0", "start = \"q4\""), 9, "robots[0].start", forms);
    expect(&GOOD.replace("start = 0", "start = \"p\""), 9, "robots[0].start", forms);
    expect(&GOOD.replace("start = 0", "start = 1.5"), 9, "robots[0].start", forms);
    expect(&GOOD.replace("start = 0", "start = [1]"), 9, "robots[0].start", "expected [x, y]");
    expect(&GOOD.replace("start = 0", "start = [1, 2, 3]"), 9, "robots[0].start", "expected [x, y]");
    // no type of ours in a message
    for bad in ["start = -1", "start = [1]", "start = { x = 1 }"] {
        let e = parse(&GOOD.replace("start = 0", bad)).unwrap_err();
        assert!(!e.message.contains("CellFile") && !e.message.contains("untagged"), "{e}");
    }
    let e =
        parse(&GOOD.replace("[task]\nkind = \"navigation\"", "").replace("name = \"t\"\n", "name = \"t\"\ntask = 3\n"))
            .unwrap_err();
    assert!(e.message.contains("a [task] table") && !e.message.contains("TaskFile"), "{e}");
}

#[test]
fn what_could_not_run_is_refused_at_load() {
    expect(&GOOD.replace("goals = [4, \"p6\"]", "goals = [4]"), 2, "goals", "has 1 cells for 2 robots");
    expect(&GOOD.replace("goals = [4, \"p6\"]", "goals = [4, [1, 1]]"), 2, "goals[1]", "cell 4 is goals[0] already");
    expect(&GOOD.replace("name = \"t\"\n", "name = \"t\"\nmax_steps = 0\n"), 2, "max_steps", "is 0");
    expect(&GOOD.replace("name = \"t\"\n", "name = \"t\"\ntick_ms = 0\n"), 2, "tick_ms", "is 0");
    let planner = format!("{GOOD}[planner]\ninteract = 0\n");
    let line = planner.lines().count();
    expect(&planner, line, "planner.interact", "is 0, expected the robots in one robot's joint policy space");
    let with_event = |body: &str| format!("{GOOD}\n[[events]]\n{body}\n");
    expect(&with_event("at_step = 3\nadd_obstacle = 8"), 20, "events[0].add_obstacle", "cell 8 is b's start");
    expect(&with_event("when = { a = 1 }\nadd_obstacle = \"p0\""), 20, "events[0].add_obstacle", "a's start");
    expect(
        &with_event("at_step = 1\nset_battery = { robot = \"a\", level = 3.0 }"),
        18,
        "events[0].set_battery.robot",
        "a has no charger",
    );
    let charged = GOOD.replace(
        "start = 0",
        "start = 0\ncharger = 1\nbattery = { capacity = 50.0, drain = 1.0, low = 10.0, charge = 5.0 }",
    );
    let with = |body: &str| format!("{charged}\n[[events]]\n{body}\n");
    assert!(parse(&with("at_step = 1\nset_battery = { robot = \"a\", level = 3.0 }")).is_ok());
    expect(
        &with("at_step = 1\nset_battery = { robot = \"a\", level = 70.0 }"),
        20,
        "events[0].set_battery.level",
        "expected 0 to 50",
    );
    // a "when" takes the cell forms too
    let s = parse(&with_event("when = { a = \"p1\", b = [1, 2] }\nadd_obstacle = 3")).unwrap();
    assert_eq!(s.events[0].0, Trigger::When(vec![(0, 1), (1, 7)]));
    // removing an obstacle of the map itself is allowed, in every form
    assert!(parse(&with_event("at_step = 2\nremove_obstacle = [2, 1]")).is_ok());
}

const GRAPH: &str = r#"name = "g"
goals = ["shelf", "bay"]

[map.graph]
stations = ["dock", { name = "hall", at = [1, 0] }, "shelf", "bay"]
edges = [["dock", "hall"], ["hall", "shelf"], ["hall", "bay"]]

[[robots]]
id = "a"
start = "dock"

[[robots]]
id = "b"
start = 2

[task]
kind = "navigation"
"#;

#[test]
fn a_graph_of_stations_is_a_map() {
    let s = parse(GRAPH).unwrap_or_else(|e| panic!("{e}"));
    assert!(!s.map.is_grid());
    assert_eq!((s.map.cells(), s.goals.as_slice()), (4, [2, 3].as_slice()));
    assert_eq!((s.robots[0].start, s.robots[1].start), (0, 2));
    assert_eq!(s.map.neighbours(1).collect::<Vec<_>>(), vec![0, 2, 3]);
    assert_eq!(s.map.coords(1), (1, 0));
    expect(&GRAPH.replace("start = \"dock\"", "start = \"attic\""), 10, "robots[0].start", "no station \"attic\"");
    expect(&GRAPH.replace("[\"hall\", \"bay\"]", "[\"hall\", \"roof\"]"), 4, "map.graph.edges[2][1]", "roof");
    expect(&GRAPH.replace(", [\"hall\", \"bay\"]", ""), 4, "map.graph.edges", "not all connected");
    expect(&GRAPH.replace("\"bay\"]\nedges", "\"dock\"]\nedges"), 4, "map.graph", "already station 0");
    expect(&GRAPH.replace("start = 2", "start = [5, 5]"), 14, "robots[1].start", "no station is drawn at [5, 5]");
}
