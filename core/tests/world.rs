//! The grid world: conflicts rejected and counted, batteries, the timeline,
//! objects, seeded sensor noise, and the benchmark's own map files.

use std::path::Path;

use iibt::world::{Action, Battery, Body, Event, Map, Move, Object, Place, Sensors, Violation, World, WorldEvent};

fn robot(id: &str, at: usize) -> Body {
    Body {
        id: id.into(),
        at,
        battery: Battery { capacity: 100.0, level: 100.0, drain_per_move: 10.0, low: 30.0, charge_per_step: 50.0 },
        charger: Some(13),
        holding: None,
        waypoints: Vec::new(),
    }
}

const EXACT: Sensors = Sensors { own: 1.0, peer: 1.0 };

fn world(robots: Vec<Body>) -> World {
    World::new(Map::empty(7, 7), robots, Vec::new(), Vec::new(), EXACT, 1)
}

fn mv(m: Move) -> Option<Action> {
    Some(Action::Move(m))
}

fn cells(w: &World) -> Vec<usize> {
    w.robots().iter().map(|r| r.at).collect()
}

#[test]
fn vertex_and_edge_conflicts_are_rejected_and_counted() {
    // two robots into p2 from p1 and p3
    let mut w = world(vec![robot("a", 1), robot("b", 3)]);
    let (_, ev) = w.step(&[mv(Move::Right), mv(Move::Left)]);
    assert_eq!(cells(&w), [1, 3]);
    assert_eq!(w.violations(), 2);
    assert!(ev.contains(&WorldEvent::Rejected(0, Violation::Vertex)));
    // a swap
    let mut w = world(vec![robot("a", 1), robot("b", 2)]);
    w.step(&[mv(Move::Right), mv(Move::Left)]);
    assert_eq!((cells(&w), w.violations()), (vec![1, 2], 2));
    // into a robot that stays
    let mut w = world(vec![robot("a", 1), robot("b", 2)]);
    w.step(&[mv(Move::Right), None]);
    assert_eq!((cells(&w), w.violations()), (vec![1, 2], 1));
    // following is fine: b leaves p2 as a enters it
    let mut w = world(vec![robot("a", 1), robot("b", 2)]);
    w.step(&[mv(Move::Right), mv(Move::Right)]);
    assert_eq!((cells(&w), w.violations()), (vec![2, 3], 0));
    // a chain that collapses: c is blocked, so b cannot leave, so a cannot enter
    let mut w = world(vec![robot("a", 1), robot("b", 2), robot("c", 3)]);
    w.step(&[mv(Move::Right), mv(Move::Right), mv(Move::Up)]);
    assert_eq!((cells(&w), w.violations()), (vec![1, 2, 3], 3));
}

#[test]
fn off_grid_and_obstacles_are_rejected() {
    let mut w = world(vec![robot("a", 0)]);
    w.apply(Event::AddObstacle(1));
    let (_, ev) = w.step(&[mv(Move::Up)]);
    assert_eq!(ev, [WorldEvent::Rejected(0, Violation::OffGrid)]);
    let (_, ev) = w.step(&[mv(Move::Right)]);
    assert_eq!(ev, [WorldEvent::Rejected(0, Violation::Obstacle)]);
    assert_eq!(cells(&w), [0]);
    w.apply(Event::RemoveObstacle(1));
    w.step(&[mv(Move::Right)]);
    assert_eq!(cells(&w), [1]);
}

#[test]
fn batteries_drain_on_moves_and_charge_at_the_charger() {
    let mut w = world(vec![robot("a", 6)]);
    let mut low = None;
    for k in 0..7 {
        let (_, ev) = w.step(&[mv(Move::Down)]);
        if ev.contains(&WorldEvent::BatteryLow(0)) {
            low = Some(k);
        }
    }
    assert_eq!(w.robots()[0].at, 48, "six moves down, then off the grid");
    assert_eq!(w.robots()[0].battery.level, 40.0);
    assert_eq!(low, None);
    let (obs, ev) = w.step(&[mv(Move::Left)]);
    assert!(ev.contains(&WorldEvent::BatteryLow(0)), "30 is the low threshold");
    assert_eq!(obs[0].battery, 30.0);
    let (obs, ev) = w.step(&[mv(Move::Left)]);
    assert!(!ev.contains(&WorldEvent::BatteryLow(0)), "reported once");
    assert_eq!(obs[0].battery, 20.0);
    assert_eq!(w.step(&[Some(Action::Charge)]).1, [WorldEvent::Rejected(0, Violation::Invalid)], "not at its charger");
    let mut w = world(vec![robot("a", 13)]);
    w.apply(Event::SetBattery(0, 10.0));
    w.step(&[Some(Action::Charge)]);
    w.step(&[Some(Action::Charge)]);
    assert_eq!(w.robots()[0].battery.level, 100.0);
}

#[test]
fn timeline_events_apply_before_their_step() {
    let timeline = vec![(2, Event::AddObstacle(30)), (3, Event::AddWaypoint(0, 29)), (3, Event::SetBattery(0, 25.0))];
    let mut w = World::new(Map::empty(7, 7), vec![robot("a", 28)], Vec::new(), timeline, EXACT, 1);
    w.step(&[mv(Move::Right)]);
    let (obs, ev) = w.step(&[mv(Move::Right)]);
    assert_eq!(ev, [WorldEvent::Applied(Event::AddObstacle(30)), WorldEvent::Rejected(0, Violation::Obstacle)]);
    assert_eq!(obs[0].obstacles, [30]);
    let (obs, ev) = w.step(&[None]);
    assert!(ev.contains(&WorldEvent::BatteryLow(0)));
    assert!(ev.contains(&WorldEvent::Waypoint(0, 29)), "standing on a waypoint visits it: {ev:?}");
    assert!(obs[0].waypoints.is_empty());
}

#[test]
fn objects_are_picked_carried_and_placed() {
    let objects = vec![Object { name: "bottle".into(), at: Place::Cell(1) }];
    let mut w = World::new(Map::empty(7, 7), vec![robot("a", 0)], objects, Vec::new(), EXACT, 1);
    assert_eq!(w.step(&[Some(Action::Pick("bottle".into()))]).1, [WorldEvent::Rejected(0, Violation::Invalid)]);
    w.step(&[mv(Move::Right)]);
    w.step(&[Some(Action::Pick("bottle".into()))]);
    assert_eq!(w.robots()[0].holding.as_deref(), Some("bottle"));
    w.step(&[mv(Move::Down)]);
    w.step(&[Some(Action::Place)]);
    assert_eq!(w.objects()[0].at, Place::Cell(8));
    assert!(w.robots()[0].holding.is_none());
}

#[test]
fn sensor_noise_has_the_scenario_accuracy_and_is_seeded() {
    let sensors = Sensors { own: 0.9952, peer: 0.904 };
    let run = |seed| {
        let mut w =
            World::new(Map::empty(7, 7), vec![robot("a", 24), robot("b", 10)], Vec::new(), Vec::new(), sensors, seed);
        let (mut own_ok, mut peer_ok) = (0, 0);
        let n = 20_000;
        for _ in 0..n {
            let (obs, _) = w.step(&[None, None]);
            own_ok += (obs[0].own == 24) as usize;
            peer_ok += (obs[0].peers[0].1 == 10) as usize;
            let wrong = obs[0].peers[0].1;
            assert!(wrong == 10 || [3, 9, 11, 17].contains(&wrong), "noise reports a neighbour");
        }
        (own_ok as f64 / n as f64, peer_ok as f64 / n as f64)
    };
    let (own, peer) = run(3);
    assert!((own - 0.9952).abs() < 0.003, "{own}");
    assert!((peer - 0.904).abs() < 0.01, "{peer}");
    assert_eq!(run(3), (own, peer), "the same seed, the same noise");
}

#[test]
fn the_benchmark_maps_parse() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/maps");
    if !dir.exists() {
        eprintln!("SKIPPED: {} is absent (the MovingAI maps live in the steering repo's shared/)", dir.display());
        return;
    }
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "map") {
            let text = std::fs::read_to_string(&path).unwrap();
            let g = Map::parse_movingai(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            let dims: Vec<usize> = name.split('-').filter_map(|s| s.parse().ok()).take(2).collect();
            if name.starts_with("empty")
                || name.starts_with("random")
                || name.starts_with("room")
                || name.starts_with("maze")
            {
                assert_eq!((g.width(), g.height()), (dims[0], dims[1]), "{name}");
            }
            n += 1;
        }
    }
    assert!(n >= 8, "found {n} maps");
}

#[test]
fn events_are_told_in_words_with_robot_ids() {
    let robots = ["r1".to_string(), "r2".to_string()];
    assert_eq!(WorldEvent::BatteryLow(1).describe(&robots, &Map::empty(7, 7)), "r2's battery is low");
    assert_eq!(
        WorldEvent::Applied(Event::AddObstacle(30)).describe(&robots, &Map::empty(7, 7)),
        "obstacle added at p30"
    );
    assert_eq!(
        WorldEvent::Rejected(7, Violation::Vertex).describe(&robots, &Map::empty(7, 7)),
        "robot 7's action rejected: Vertex"
    );
}

#[test]
fn a_timeline_obstacle_waits_for_the_robot_standing_on_its_cell() {
    let text = "name = \"t\"\ngoals = [3]\n[map]\nrows = [\"....\"]\n[[robots]]\nid = \"a\"\nstart = 0\n\
                [[events]]\nat_step = 1\nadd_obstacle = 1\n[task]\nkind = \"navigation\"\n";
    let s = iibt::scenario::Scenario::parse(text, "t.toml", &mut |_| Err("no map".into())).unwrap();
    let mut w = s.world();
    let mut timeline = iibt::scenario::Timeline::new(&s);
    let mut record = Vec::new();
    assert!(timeline.fire(&s, &mut w, 0, &mut record).is_empty());
    w.step(&[mv(Move::Right)]);
    // due at step 1, but robot a stands on p1: it waits (and a, waiting
    // there, breaks no rule)
    assert!(timeline.fire(&s, &mut w, 1, &mut record).is_empty(), "{record:?}");
    w.step(&[None]);
    assert!(timeline.fire(&s, &mut w, 2, &mut record).is_empty());
    assert_eq!(w.violations(), 0);
    w.step(&[mv(Move::Right)]);
    let fired = timeline.fire(&s, &mut w, 3, &mut record);
    assert_eq!(fired, [WorldEvent::Applied(Event::AddObstacle(1))]);
    assert_eq!(record, [(3, WorldEvent::Applied(Event::AddObstacle(1)))], "reported at the step it lands");
    // once only
    w.step(&[None]);
    assert!(timeline.fire(&s, &mut w, 4, &mut record).is_empty());
}
