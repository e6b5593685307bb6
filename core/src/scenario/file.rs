//! Scenario files (TOML): the map, the team, goals, objects, the event
//! timeline, sensors, planner and inference settings, the trees and the
//! message bus of a run. Validated on load: every error names the file, the
//! line and the key, such as
//! `factory.toml:12:9: robots[1].start: cell 60 is outside the 7x7 grid (cells 0 to 48)`.
//!
//! A cell is written as its index `p = y * width + x` (the paper's p0..p48)
//! or as `[x, y]`. The map is inline `rows`, a MovingAI `file` (read through
//! the caller's callback: the core reads no file), `generate`d, or a `graph`
//! of named stations; on a graph a place is written as its station's name
//! (or index).

use std::collections::HashSet;
use std::fmt;

use serde::Deserialize;
use toml::Spanned;

use crate::infer::Efe;
use crate::scenario::navigation::{together_failure, Arrival};
use crate::world::{generate, Battery, Event, Map, MapStyle, Object, Place, Sensors, Station};

/// A scenario that could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioError {
    /// The file.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// The key, `robots[1].start` (empty for the whole file).
    pub key: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}:{}:{}: {}", self.file, self.line, self.column, self.message)
        } else {
            write!(f, "{}:{}:{}: {}: {}", self.file, self.line, self.column, self.key, self.message)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// A cell as written: `24`, `"p24"`, `[x, y]`, or a station's name.
enum CellFile {
    Index(u64),
    Xy([u64; 2]),
    Name(String),
}

/// What each table of a scenario file is, for errors (docs/SCENARIO_FILE.md).
const FORMS: &[(&str, &str)] = &[
    ("File", "a scenario (docs/SCENARIO_FILE.md)"),
    ("MapFile", "a [map] table with one of rows, file, generate or graph"),
    ("GraphFile", "a table { stations, edges }"),
    ("StationFile", "a station: a name, or a table { name, at = [x, y] }"),
    ("GenerateFile", "a table { style, width, height, density, room, seed }"),
    ("SensorsFile", "a table { own, peer }"),
    ("RobotFile", "a [[robots]] table { id, start, charger, battery, waypoints }"),
    ("BatteryFile", "a table { capacity, level, drain, low, charge }"),
    ("WaypointFile", "a table { cell, preference }"),
    ("ObjectFile", "an [[objects]] table { name, at }"),
    ("EventFile", "an [[events]] table with at_step or when and one event"),
    ("RobotLevel", "a table { robot, level }"),
    ("RobotCell", "a table { robot, cell }"),
    ("ObjectCell", "a table { object, cell }"),
    ("PlannerFile", "a [planner] table { k, max_delay, horizon, interact, team_plan }"),
    ("InferenceFile", "an [inference] table { gamma, efe }"),
    ("TaskFile", "a [task] table { kind, rendezvous, arrive, failure }"),
    ("BusFile", "a [bus] table { delay_steps, drop, partitions }"),
    ("PartitionFile", "a table { from_step, until_step, groups }"),
    ("Trees", "a [trees] table { iibt, traditional }"),
];

/// The forms a cell may take, for every error about one.
const CELL_FORMS: &str = "a cell: an index such as 24, \"p24\", [x, y], or a station's name";

impl CellFile {
    /// Reads `"p24"` (or `"24"`).
    fn from_name(name: &str) -> Option<CellFile> {
        let digits = name.strip_prefix('p').unwrap_or(name);
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        digits.parse().ok().map(CellFile::Index)
    }
}

impl<'de> Deserialize<'de> for CellFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = CellFile;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(CELL_FORMS)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<CellFile, E> {
                Ok(CellFile::Index(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<CellFile, E> {
                u64::try_from(v)
                    .map(CellFile::Index)
                    .map_err(|_| E::custom(format!("{v} is negative, expected {CELL_FORMS}")))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<CellFile, E> {
                Ok(CellFile::from_name(v).unwrap_or_else(|| CellFile::Name(v.to_string())))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<CellFile, A::Error> {
                let bad =
                    || serde::de::Error::custom(format!("expected [x, y] with two whole numbers >= 0 ({CELL_FORMS})"));
                let x: u64 = seq.next_element().map_err(|_| bad())?.ok_or_else(bad)?;
                let y: u64 = seq.next_element().map_err(|_| bad())?.ok_or_else(bad)?;
                if seq.next_element::<toml::Value>()?.is_some() {
                    return Err(bad());
                }
                Ok(CellFile::Xy([x, y]))
            }
        }
        d.deserialize_any(Visitor)
    }
}

type Cell = Spanned<CellFile>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    seed: u64,
    max_steps: Option<Spanned<u64>>,
    tick_ms: Option<Spanned<u64>>,
    map: Spanned<MapFile>,
    #[serde(default)]
    sensors: Option<Spanned<SensorsFile>>,
    goals: Spanned<Vec<Cell>>,
    robots: Spanned<Vec<Spanned<RobotFile>>>,
    #[serde(default)]
    objects: Vec<ObjectFile>,
    #[serde(default)]
    events: Vec<Spanned<EventFile>>,
    #[serde(default)]
    planner: PlannerFile,
    inference: Option<Spanned<InferenceFile>>,
    task: Spanned<TaskFile>,
    #[serde(default)]
    trees: Trees,
    bus: Option<Spanned<BusFile>>,
}

/// Steps before a run gives up, when the file does not say.
const DEFAULT_MAX_STEPS: u64 = 100;
/// Milliseconds per step, when the file does not say.
const DEFAULT_TICK_MS: u64 = 100;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    rows: Option<Vec<String>>,
    file: Option<String>,
    generate: Option<GenerateFile>,
    graph: Option<GraphFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GraphFile {
    stations: Vec<StationFile>,
    /// Pairs of station names, both ways.
    edges: Vec<[String; 2]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum StationFile {
    Name(String),
    Table {
        name: String,
        #[serde(default)]
        at: Option<[usize; 2]>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GenerateFile {
    style: String,
    width: usize,
    height: usize,
    #[serde(default)]
    density: f64,
    #[serde(default = "default_room")]
    room: usize,
    #[serde(default)]
    seed: u64,
}

fn default_room() -> usize {
    4
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsFile {
    own: f64,
    peer: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    id: String,
    start: Cell,
    charger: Option<Cell>,
    #[serde(default)]
    battery: Option<Spanned<BatteryFile>>,
    #[serde(default)]
    waypoints: Vec<WaypointFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BatteryFile {
    capacity: f64,
    level: Option<f64>,
    drain: f64,
    low: f64,
    charge: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WaypointFile {
    cell: Cell,
    #[serde(default = "default_waypoint_preference")]
    preference: f64,
}

fn default_waypoint_preference() -> f64 {
    2.0
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    name: String,
    at: Cell,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EventFile {
    at_step: Option<u64>,
    when: Option<std::collections::BTreeMap<String, Cell>>,
    add_obstacle: Option<Cell>,
    remove_obstacle: Option<Cell>,
    set_battery: Option<RobotLevel>,
    add_waypoint: Option<RobotCell>,
    move_object: Option<ObjectCell>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotLevel {
    robot: String,
    level: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotCell {
    robot: String,
    cell: Cell,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectCell {
    object: String,
    cell: Cell,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct PlannerFile {
    k: Option<usize>,
    max_delay: Option<usize>,
    horizon: Option<usize>,
    interact: Option<Spanned<u64>>,
    team_plan: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct InferenceFile {
    gamma: Option<f64>,
    efe: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    kind: String,
    rendezvous: Option<Cell>,
    arrive: Option<Spanned<String>>,
    failure: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BusFile {
    #[serde(default)]
    delay_steps: u64,
    #[serde(default)]
    drop: f64,
    #[serde(default)]
    partitions: Vec<PartitionFile>,
}

impl Default for BusFile {
    fn default() -> Self {
        BusFile { delay_steps: 0, drop: 0.0, partitions: Vec::new() }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartitionFile {
    from_step: u64,
    until_step: u64,
    groups: Vec<Vec<String>>,
}

/// The behavior trees a scenario runs (paths relative to the scenario).
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trees {
    /// The IIBT tree.
    pub iibt: Option<String>,
    /// The traditional tree doing the same job.
    pub traditional: Option<String>,
}

/// A robot of the scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSpec {
    /// Its id (a key-expression chunk).
    pub id: String,
    /// Its start cell.
    pub start: usize,
    /// Its charger's cell.
    pub charger: Option<usize>,
    /// Its battery.
    pub battery: Battery,
    /// Its waypoints and the preference of each (the paper's l = 2).
    pub waypoints: Vec<(usize, f64)>,
}

impl RobotSpec {
    /// The robot as the world holds it at the start.
    pub fn world_body(&self) -> crate::world::Body {
        crate::world::Body {
            id: self.id.clone(),
            at: self.start,
            battery: self.battery.clone(),
            charger: self.charger,
            holding: None,
            waypoints: self.waypoints.iter().map(|&(c, _)| c).collect(),
        }
    }
}

/// When a timeline event happens.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// Once this many world steps are done, before the robots decide at
    /// this step (0: at the start).
    AtStep(u64),
    /// Once every named robot (by index) stands on its cell.
    When(Vec<(usize, usize)>),
}

/// What a scenario's bus does to messages.
#[derive(Clone, Debug, PartialEq)]
pub struct Bus {
    /// Steps a message takes.
    pub delay_steps: u64,
    /// Probability a message is lost.
    pub drop: f64,
    /// `(from, until, groups of robot indices)`: during those steps only
    /// robots of the same group hear each other.
    pub partitions: Vec<(u64, u64, Vec<Vec<usize>>)>,
}

/// What the robots do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskKind {
    /// Reach goals (section 5).
    Navigation,
    /// Pick and place objects (section 6.2): the first robot fetches the
    /// first object and places it onto the second, which the second robot
    /// fetches and holds at the rendezvous cell (the paper's Goal C).
    Manipulation {
        /// Where the second robot holds its object.
        rendezvous: usize,
    },
}

/// The robots in one robot's joint policy space unless `[planner]
/// interact` says: itself and its three nearest peers.
pub const DEFAULT_INTERACT: usize = 4;

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// Seed of the world's noise and of generated maps.
    pub seed: u64,
    /// Steps before a run gives up.
    pub max_steps: u64,
    /// Milliseconds per step.
    pub tick_ms: u64,
    /// The map.
    pub map: Map,
    /// Sensor accuracies (default the paper's 0.9952 and 0.904).
    pub sensors: Sensors,
    /// Goal cells.
    pub goals: Vec<usize>,
    /// The team.
    pub robots: Vec<RobotSpec>,
    /// Objects.
    pub objects: Vec<Object>,
    /// The timeline.
    pub events: Vec<(Trigger, Event)>,
    /// k shortest paths per goal.
    pub k: usize,
    /// Most waits inserted at the start of a candidate path (default 0: the
    /// robots replan every tick and arrive as early as they can).
    pub max_delay: usize,
    /// Steps of each policy (default: the longest shortest path from a
    /// robot to a goal, recomputed every tick).
    pub horizon: Option<usize>,
    /// The robots in one robot's joint policy space, itself included, at
    /// most: its nearest peers (`robot::local`); the others are reservations.
    pub interact: usize,
    /// In a team larger than `interact`: whether every robot computes the
    /// team's makespan-optimal plan from the starts and keeps to it while
    /// it can (`[planner] team_plan`, default true; robot/team_plan.rs).
    pub team_plan: bool,
    /// gamma.
    pub gamma: f64,
    /// Which G.
    pub efe: Efe,
    /// What the robots do.
    pub task: TaskKind,
    /// Navigation: whether the robots must reach their goals at the same
    /// step (`[task] arrive = "together"`, the paper's section 5.1) or
    /// may arrive one by one (`"any"`, the default).
    pub arrival: Arrival,
    /// The trees.
    pub trees: Trees,
    /// The message bus.
    pub bus: Bus,
}

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn at(&self, span: std::ops::Range<usize>, key: impl Into<String>, message: impl Into<String>) -> ScenarioError {
        let pos = span.start.min(self.text.len());
        let before = &self.text[..pos];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        ScenarioError { file: self.file.to_string(), line, column, key: key.into(), message: message.into() }
    }

    /// A free cell of the map.
    fn cell(&self, grid: &Map, c: &Cell, key: &str) -> Result<usize, ScenarioError> {
        let p = self.on_grid(grid, c, key)?;
        if !grid.is_free(p) {
            let (x, y) = grid.coords(p);
            let what = if grid.is_grid() { format!("cell {p} ({x}, {y})") } else { grid.name(p) };
            return Err(self.at(c.span(), key, format!("{what} is blocked on the map")));
        }
        Ok(p)
    }

    /// A cell of the map, free or not.
    fn on_grid(&self, grid: &Map, c: &Cell, key: &str) -> Result<usize, ScenarioError> {
        let p = match c.get_ref() {
            CellFile::Index(p) => *p as usize,
            CellFile::Xy([x, y]) => {
                if grid.is_grid() && (*x as usize >= grid.width() || *y as usize >= grid.height()) {
                    return Err(self.at(
                        c.span(),
                        key,
                        format!("[{x}, {y}] is outside the {}x{} grid", grid.width(), grid.height()),
                    ));
                }
                match grid.index(*x as usize, *y as usize) {
                    Some(p) => p,
                    None => {
                        return Err(self.at(c.span(), key, format!("no station is drawn at [{x}, {y}] on the map")))
                    }
                }
            }
            CellFile::Name(name) => match grid.named(name) {
                Some(p) => p,
                None if grid.is_grid() => {
                    return Err(self.at(c.span(), key, format!("{name:?} is not {CELL_FORMS} (the map is a grid)")))
                }
                None => {
                    let names: Vec<String> = (0..grid.cells()).map(|p| grid.name(p)).collect();
                    return Err(self.at(
                        c.span(),
                        key,
                        format!("no station {name:?} on the map, expected one of {}", names.join(", ")),
                    ));
                }
            },
        };
        if p >= grid.cells() {
            return Err(self.at(
                c.span(),
                key,
                if grid.is_grid() {
                    format!(
                        "cell {p} is outside the {}x{} grid (cells 0 to {})",
                        grid.width(),
                        grid.height(),
                        grid.cells() - 1
                    )
                } else {
                    format!("station {p} is not on the map (stations 0 to {})", grid.cells() - 1)
                },
            ));
        }
        Ok(p)
    }
}

fn probability(v: f64) -> bool {
    (0.0..=1.0).contains(&v)
}

/// Whether `id` can name a robot in key expressions.
fn is_valid_id(id: &str) -> bool {
    !id.is_empty() && !id.contains(['/', '*', '$', '?', '#', ' '])
}

impl Scenario {
    /// The world at the start of the scenario: its map, robots, objects
    /// and sensors, seeded with its seed. The timeline is not in it: the
    /// simulator and the world daemon run it (`sim::Timeline`), so that an
    /// event lands before the robots decide.
    pub fn world(&self) -> crate::world::World {
        crate::world::World::new(
            self.map.clone(),
            self.robots.iter().map(RobotSpec::world_body).collect(),
            self.objects.clone(),
            Vec::new(),
            self.sensors,
            self.seed,
        )
    }

    /// Parses and validates a scenario's text. `read_map` reads a MovingAI
    /// map named by `map.file` (relative to the scenario file).
    pub fn parse(
        text: &str,
        file: &str,
        read_map: &mut dyn FnMut(&str) -> Result<String, String>,
    ) -> Result<Scenario, ScenarioError> {
        let cx = Ctx { file, text };
        let de = toml::Deserializer::parse(text)
            .map_err(|e| cx.at(e.span().unwrap_or(0..0), "", e.message().to_string()))?;
        let f: File = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string().replace(".$__serde_spanned_private_value", "");
            let key = if key == "." { String::new() } else { key };
            let inner = e.into_inner();
            cx.at(inner.span().unwrap_or(0..0), key, crate::serde_text::plain(inner.message(), FORMS))
        })?;

        let at_least_one = |v: &Option<Spanned<u64>>, key: &str, default: u64, what: &str| match v {
            None => Ok(default),
            Some(s) if *s.get_ref() >= 1 => Ok(*s.get_ref()),
            Some(s) => Err(cx.at(s.span(), key, format!("is 0, expected {what} (at least 1; default {default})"))),
        };
        let max_steps = at_least_one(&f.max_steps, "max_steps", DEFAULT_MAX_STEPS, "the steps a run may take")?;
        let tick_ms = at_least_one(&f.tick_ms, "tick_ms", DEFAULT_TICK_MS, "the milliseconds of a step")?;
        let interact = at_least_one(
            &f.planner.interact,
            "planner.interact",
            DEFAULT_INTERACT as u64,
            "the robots in one robot's joint policy space",
        )? as usize;
        let grid = map(&cx, &f.map, read_map)?;
        let sensors = sensors(&cx, &f.sensors)?;
        let goals = goals(&cx, &grid, &f.goals)?;
        let robots = robots(&cx, &grid, &f.robots)?;
        let objects = objects(&cx, &grid, &f.objects)?;
        let events = events(&cx, &grid, &robots, &objects, &f.events)?;
        let (gamma, efe) = inference(&cx, f.inference)?;
        let task = task(&cx, &grid, &f.task, &f.goals, &goals, &robots, &objects)?;
        let arrival = arrival(&cx, f.task.get_ref(), &task, robots.len())?;
        let bus = bus(&cx, f.bus, &robots)?;
        Ok(Scenario {
            name: f.name,
            description: f.description,
            seed: f.seed,
            max_steps,
            tick_ms,
            map: grid,
            sensors,
            goals,
            robots,
            objects,
            events,
            k: f.planner.k.unwrap_or(2),
            max_delay: f.planner.max_delay.unwrap_or(0),
            horizon: f.planner.horizon,
            interact,
            team_plan: f.planner.team_plan.unwrap_or(true),
            gamma,
            efe,
            task,
            arrival,
            trees: f.trees,
            bus,
        })
    }
}

/// `[map]`: inline rows, a MovingAI file (read through `read_map`) or a
/// generated map.
fn map(
    cx: &Ctx<'_>,
    map_file: &Spanned<MapFile>,
    read_map: &mut dyn FnMut(&str) -> Result<String, String>,
) -> Result<Map, ScenarioError> {
    let map = map_file.get_ref();
    let grid = match (&map.rows, &map.file, &map.generate, &map.graph) {
        (None, None, None, Some(graph)) => station_graph(cx, map_file, graph)?,
        (Some(rows), None, None, None) => {
            let rows: Vec<&str> = rows.iter().map(String::as_str).collect();
            Map::from_rows(&rows).map_err(|e| cx.at(map_file.span(), format!("map.rows[{}]", e.line - 1), e.message))?
        }
        (None, Some(path), None, None) => {
            let text = read_map(path).map_err(|e| cx.at(map_file.span(), "map.file", e))?;
            Map::parse_movingai(&text).map_err(|e| cx.at(map_file.span(), "map.file", format!("{path}: {e}")))?
        }
        (None, None, Some(g), None) => {
            let style = match g.style.as_str() {
                "empty" => MapStyle::Empty,
                "random" if (0.0..0.9).contains(&g.density) => MapStyle::Random(g.density),
                "random" => {
                    return Err(cx.at(
                        map_file.span(),
                        "map.generate.density",
                        format!("{} is not in [0, 0.9)", g.density),
                    ))
                }
                "rooms" if g.room >= 1 => MapStyle::Rooms(g.room),
                other => {
                    return Err(cx.at(
                        map_file.span(),
                        "map.generate.style",
                        format!(
                            "{other:?} (with room >= 1) is not a style, expected \"empty\", \"random\" or \"rooms\""
                        ),
                    ))
                }
            };
            if g.width == 0 || g.height == 0 {
                return Err(cx.at(map_file.span(), "map.generate", "width and height must be at least 1"));
            }
            generate(g.width, g.height, style, g.seed)
        }
        _ => return Err(cx.at(map_file.span(), "map", "give exactly one of rows, file, generate or graph")),
    };
    Ok(grid)
}

/// `[map.graph]`: stations (names, or tables with a name and where to draw
/// it) and edges between them by name.
fn station_graph(cx: &Ctx<'_>, map_file: &Spanned<MapFile>, graph: &GraphFile) -> Result<Map, ScenarioError> {
    let stations: Vec<Station> = graph
        .stations
        .iter()
        .map(|s| match s {
            StationFile::Name(name) => Station { name: name.clone(), at: None },
            StationFile::Table { name, at } => Station { name: name.clone(), at: at.map(|[x, y]| (x, y)) },
        })
        .collect();
    // the names first, so that a name given twice is told as such
    Map::graph(stations.clone(), &[]).map_err(|e| cx.at(map_file.span(), "map.graph", e.message))?;
    let index = |k: usize, end: usize, name: &str| -> Result<usize, ScenarioError> {
        stations.iter().position(|s| s.name == name).ok_or_else(|| {
            let names: Vec<&str> = stations.iter().map(|s| s.name.as_str()).collect();
            cx.at(
                map_file.span(),
                format!("map.graph.edges[{k}][{end}]"),
                format!("no station {name:?}, expected one of {}", names.join(", ")),
            )
        })
    };
    let mut edges = Vec::with_capacity(graph.edges.len());
    for (k, [a, b]) in graph.edges.iter().enumerate() {
        edges.push((index(k, 0, a)?, index(k, 1, b)?));
    }
    let map = Map::graph(stations, &edges).map_err(|e| cx.at(map_file.span(), "map.graph", e.message))?;
    if !map.is_connected() {
        return Err(cx.at(
            map_file.span(),
            "map.graph.edges",
            "the stations are not all connected, expected a path between every two",
        ));
    }
    Ok(map)
}

/// `[sensors]` (default the paper's 0.9952 and 0.904).
fn sensors(cx: &Ctx<'_>, sensors: &Option<Spanned<SensorsFile>>) -> Result<Sensors, ScenarioError> {
    let sensors = match sensors {
        None => Sensors { own: 0.9952, peer: 0.904 },
        Some(s) => {
            let v = s.get_ref();
            if !probability(v.own) || !probability(v.peer) {
                return Err(cx.at(s.span(), "sensors", "own and peer are probabilities, expected values in [0, 1]"));
            }
            Sensors { own: v.own, peer: v.peer }
        }
    };
    Ok(sensors)
}

/// `goals`: one or more cells, all different.
fn goals(cx: &Ctx<'_>, grid: &Map, goals_file: &Spanned<Vec<Cell>>) -> Result<Vec<usize>, ScenarioError> {
    let goals = goals_file
        .get_ref()
        .iter()
        .enumerate()
        .map(|(i, c)| cx.cell(grid, c, &format!("goals[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;
    if goals.is_empty() {
        return Err(cx.at(goals_file.span(), "goals", "is empty, expected one or more goal cells"));
    }
    for (i, g) in goals.iter().enumerate() {
        if let Some(first) = goals[..i].iter().position(|x| x == g) {
            let span = goals_file.get_ref()[i].span();
            return Err(cx.at(span, format!("goals[{i}]"), format!("cell {g} is goals[{first}] already")));
        }
    }
    Ok(goals)
}

/// `[[robots]]`: ids, starts, chargers, batteries, waypoints.
fn robots(
    cx: &Ctx<'_>,
    grid: &Map,
    robots_file: &Spanned<Vec<Spanned<RobotFile>>>,
) -> Result<Vec<RobotSpec>, ScenarioError> {
    let mut robots = Vec::new();
    let mut ids = HashSet::new();
    let mut starts = HashSet::new();
    for (i, r) in robots_file.get_ref().iter().enumerate() {
        let key = format!("robots[{i}]");
        let rf = r.get_ref();
        if !is_valid_id(&rf.id) {
            return Err(cx.at(
                r.span(),
                format!("{key}.id"),
                format!("{:?} cannot name a robot: expected a non-empty id without / * $ ? # or spaces", rf.id),
            ));
        }
        if !ids.insert(rf.id.clone()) {
            let first = robots_file.get_ref().iter().find(|o| o.get_ref().id == rf.id).map(|o| cx.at(o.span(), "", ""));
            let first = first.map(|f| format!(" (first at line {})", f.line)).unwrap_or_default();
            return Err(cx.at(r.span(), format!("{key}.id"), format!("robot {:?} is defined twice{first}", rf.id)));
        }
        let start = cx.cell(grid, &rf.start, &format!("{key}.start"))?;
        if !starts.insert(start) {
            return Err(cx.at(
                rf.start.span(),
                format!("{key}.start"),
                format!("cell {start} is another robot's start"),
            ));
        }
        let charger = rf.charger.as_ref().map(|c| cx.cell(grid, c, &format!("{key}.charger"))).transpose()?;
        let battery = match &rf.battery {
            None => Battery { capacity: 100.0, level: 100.0, drain_per_move: 0.0, low: 0.0, charge_per_step: 0.0 },
            Some(b) => {
                let v = b.get_ref();
                let level = v.level.unwrap_or(v.capacity);
                let all = [
                    ("capacity", v.capacity),
                    ("level", level),
                    ("drain", v.drain),
                    ("low", v.low),
                    ("charge", v.charge),
                ];
                if let Some((field, x)) = all.iter().find(|(_, x)| !x.is_finite() || *x < 0.0) {
                    return Err(cx.at(
                        b.span(),
                        format!("{key}.battery.{field}"),
                        format!("is {x}, expected a finite number >= 0"),
                    ));
                }
                if let Some((field, x)) = [("level", level), ("low", v.low)].into_iter().find(|(_, x)| *x > v.capacity)
                {
                    return Err(cx.at(
                        b.span(),
                        format!("{key}.battery.{field}"),
                        format!("is {x}, more than the capacity {}", v.capacity),
                    ));
                }
                Battery { capacity: v.capacity, level, drain_per_move: v.drain, low: v.low, charge_per_step: v.charge }
            }
        };
        let waypoints = rf
            .waypoints
            .iter()
            .enumerate()
            .map(|(k, w)| Ok((cx.cell(grid, &w.cell, &format!("{key}.waypoints[{k}].cell"))?, w.preference)))
            .collect::<Result<Vec<_>, ScenarioError>>()?;
        robots.push(RobotSpec { id: rf.id.clone(), start, charger, battery, waypoints });
    }
    if robots.is_empty() {
        return Err(cx.at(robots_file.span(), "robots", "is empty, expected one or more robots"));
    }
    Ok(robots)
}

/// `[[objects]]`.
fn objects(cx: &Ctx<'_>, grid: &Map, objects_file: &[ObjectFile]) -> Result<Vec<Object>, ScenarioError> {
    let mut objects = Vec::new();
    for (i, o) in objects_file.iter().enumerate() {
        let at = cx.cell(grid, &o.at, &format!("objects[{i}].at"))?;
        if objects.iter().any(|x: &Object| x.name == o.name) {
            return Err(cx.at(
                o.at.span(),
                format!("objects[{i}].name"),
                format!("object {:?} is defined twice", o.name),
            ));
        }
        objects.push(Object { name: o.name.clone(), at: Place::Cell(at) });
    }

    Ok(objects)
}

/// `[[events]]`: the timeline, each event one trigger and one action.
fn events(
    cx: &Ctx<'_>,
    grid: &Map,
    robots: &[RobotSpec],
    objects: &[Object],
    events_file: &[Spanned<EventFile>],
) -> Result<Vec<(Trigger, Event)>, ScenarioError> {
    let mut events = Vec::new();
    for (i, e) in events_file.iter().enumerate() {
        let key = format!("events[{i}]");
        let ev = e.get_ref();
        let trigger = match (&ev.at_step, &ev.when) {
            (Some(s), None) => Trigger::AtStep(*s),
            (None, Some(when)) => {
                let mut conds = Vec::new();
                for (robot, v) in when {
                    let Some(r) = index_of(robots, robot) else {
                        return Err(cx.at(e.span(), format!("{key}.when.{robot}"), format!("no robot {robot:?}")));
                    };
                    conds.push((r, cx.cell(grid, v, &format!("{key}.when.{robot}"))?));
                }
                if conds.is_empty() {
                    return Err(cx.at(e.span(), format!("{key}.when"), "is empty, expected robot = cell pairs"));
                }
                Trigger::When(conds)
            }
            _ => return Err(cx.at(e.span(), key, "give exactly one of at_step or when")),
        };
        let robot_of = |name: &str, k: &str| {
            index_of(robots, name)
                .ok_or_else(|| cx.at(e.span(), format!("{key}.{k}.robot"), format!("no robot {name:?}")))
        };
        let mut what = Vec::new();
        if let Some(c) = &ev.add_obstacle {
            let cell = cx.cell(grid, c, &format!("{key}.add_obstacle"))?;
            if let Some(r) = robots.iter().find(|r| r.start == cell) {
                return Err(cx.at(
                    c.span(),
                    format!("{key}.add_obstacle"),
                    format!("cell {cell} is {}'s start: a timeline obstacle may not be put where a robot starts (it may still stand there)", r.id),
                ));
            }
            what.push(Event::AddObstacle(cell));
        }
        if let Some(c) = &ev.remove_obstacle {
            // removing an obstacle of the map itself is allowed: only the range matters
            what.push(Event::RemoveObstacle(cx.on_grid(grid, c, &format!("{key}.remove_obstacle"))?));
        }
        if let Some(b) = &ev.set_battery {
            let r = robot_of(&b.robot, "set_battery")?;
            if robots[r].charger.is_none() {
                return Err(cx.at(
                    e.span(),
                    format!("{key}.set_battery.robot"),
                    format!("{} has no charger: a low battery has nowhere to charge", b.robot),
                ));
            }
            let capacity = robots[r].battery.capacity;
            if !b.level.is_finite() || b.level < 0.0 || b.level > capacity {
                return Err(cx.at(
                    e.span(),
                    format!("{key}.set_battery.level"),
                    format!("is {}, expected 0 to {capacity} ({}'s battery capacity)", b.level, b.robot),
                ));
            }
            what.push(Event::SetBattery(r, b.level));
        }
        if let Some(w) = &ev.add_waypoint {
            let r = robot_of(&w.robot, "add_waypoint")?;
            what.push(Event::AddWaypoint(r, cx.cell(grid, &w.cell, &format!("{key}.add_waypoint.cell"))?));
        }
        if let Some(m) = &ev.move_object {
            if !objects.iter().any(|o| o.name == m.object) {
                return Err(cx.at(e.span(), format!("{key}.move_object.object"), format!("no object {:?}", m.object)));
            }
            what.push(Event::MoveObject(m.object.clone(), cx.cell(grid, &m.cell, &format!("{key}.move_object.cell"))?));
        }
        if what.len() != 1 {
            return Err(cx.at(
                e.span(),
                key,
                "give exactly one of add_obstacle, remove_obstacle, set_battery, add_waypoint, move_object",
            ));
        }
        events.push((trigger, what.remove(0)));
    }

    Ok(events)
}

/// `[inference]`: gamma and which G.
fn inference(cx: &Ctx<'_>, inference_file: Option<Spanned<InferenceFile>>) -> Result<(f64, Efe), ScenarioError> {
    let inference_span = inference_file.as_ref().map_or(0..0, |i| i.span());
    let inference = inference_file.map(Spanned::into_inner).unwrap_or_default();
    let gamma = inference.gamma.unwrap_or(1.0);
    if !gamma.is_finite() || gamma < 0.0 {
        return Err(cx.at(inference_span, "inference.gamma", format!("is {gamma}, expected a finite number >= 0")));
    }
    let efe = match inference.efe.as_deref() {
        None | Some("standard") => Efe::Standard,
        Some("risk") => Efe::Risk,
        Some(other) => {
            return Err(cx.at(
                inference_span,
                "inference.efe",
                format!("is {other:?}, expected \"standard\" or \"risk\""),
            ))
        }
    };
    Ok((gamma, efe))
}

/// `[task]`: navigation or manipulation, checked against the team.
fn task(
    cx: &Ctx<'_>,
    grid: &Map,
    spanned: &Spanned<TaskFile>,
    goals_file: &Spanned<Vec<Cell>>,
    goals: &[usize],
    robots: &[RobotSpec],
    objects: &[Object],
) -> Result<TaskKind, ScenarioError> {
    let task = match spanned.get_ref().kind.as_str() {
        "navigation" if goals.len() < robots.len() => {
            return Err(cx.at(
                goals_file.span(),
                "goals",
                format!(
                    "has {} cells for {} robots: navigation needs a different goal for every robot",
                    goals.len(),
                    robots.len()
                ),
            ))
        }
        "navigation" => TaskKind::Navigation,
        "manipulation" => {
            let Some(c) = &spanned.get_ref().rendezvous else {
                return Err(cx.at(
                    spanned.span(),
                    "task.rendezvous",
                    "is missing, expected the cell where the second robot holds its object",
                ));
            };
            let rendezvous = cx.cell(grid, c, "task.rendezvous")?;
            if robots.len() != 2 || objects.len() != 2 {
                return Err(cx.at(
                    spanned.span(),
                    "task.kind",
                    format!(
                        "manipulation needs 2 robots and 2 objects (the first robot places the first object \
                         onto the second), found {} and {}",
                        robots.len(),
                        objects.len()
                    ),
                ));
            }
            if grid.neighbours(rendezvous).next().is_none() {
                return Err(cx.at(c.span(), "task.rendezvous", "has no free neighbour to place from"));
            }
            TaskKind::Manipulation { rendezvous }
        }
        other => {
            return Err(cx.at(
                spanned.span(),
                "task.kind",
                format!("is {other:?}, expected \"navigation\" or \"manipulation\""),
            ))
        }
    };
    Ok(task)
}

/// `[task] arrive` and `failure`: navigation only.
fn arrival(cx: &Ctx<'_>, t: &TaskFile, task: &TaskKind, team: usize) -> Result<Arrival, ScenarioError> {
    let arrive = t.arrive.as_ref();
    if let (Some(a), TaskKind::Manipulation { .. }) = (arrive, task) {
        return Err(cx.at(a.span(), "task.arrive", "is for navigation; a manipulation task says nothing of arrival"));
    }
    let together = match arrive.map(|a| a.get_ref().as_str()) {
        None | Some("any") => false,
        Some("together") => true,
        Some(other) => {
            let span = arrive.map_or(0..0, |a| a.span());
            return Err(cx.at(span, "task.arrive", format!("is {other:?}, expected \"together\" or \"any\"")));
        }
    };
    match (&t.failure, together) {
        (Some(f), false) => {
            Err(cx.at(f.span(), "task.failure", "is C of a failure to arrive together: it needs arrive = \"together\""))
        }
        (Some(f), true) if !f.get_ref().is_finite() || *f.get_ref() > 0.0 => {
            Err(cx.at(f.span(), "task.failure", format!("is {}, expected a number <= 0", f.get_ref())))
        }
        (f, true) => Ok(Arrival::Together { failure: f.as_ref().map_or(together_failure(team), |f| *f.get_ref()) }),
        (None, false) => Ok(Arrival::Any),
    }
}

/// `[bus]`: what `iibt sim`'s bus does to messages.
fn bus(cx: &Ctx<'_>, bus_file: Option<Spanned<BusFile>>, robots: &[RobotSpec]) -> Result<Bus, ScenarioError> {
    let bus_span = bus_file.as_ref().map_or(0..0, |b| b.span());
    let bus = bus_file.map(Spanned::into_inner).unwrap_or_default();
    if !probability(bus.drop) {
        return Err(cx.at(bus_span.clone(), "bus.drop", format!("is {}, expected a probability in [0, 1]", bus.drop)));
    }
    let mut partitions = Vec::new();
    for (i, p) in bus.partitions.iter().enumerate() {
        let groups = p
            .groups
            .iter()
            .map(|g| {
                g.iter()
                    .map(|name| {
                        index_of(robots, name).ok_or_else(|| {
                            cx.at(bus_span.clone(), format!("bus.partitions[{i}].groups"), format!("no robot {name:?}"))
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
            .collect::<Result<Vec<_>, _>>()?;
        if p.until_step < p.from_step {
            return Err(cx.at(bus_span.clone(), format!("bus.partitions[{i}]"), "until_step is before from_step"));
        }
        partitions.push((p.from_step, p.until_step, groups));
    }
    Ok(Bus { delay_steps: bus.delay_steps, drop: bus.drop, partitions })
}

/// The index of the robot named `name`.
fn index_of(robots: &[RobotSpec], name: &str) -> Option<usize> {
    robots.iter().position(|r| r.id == name)
}
