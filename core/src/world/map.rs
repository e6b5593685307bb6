//! The map: the places robots stand on and the moves between them. A grid
//! (cells `p = y * width + x`, (0, 0) the top-left corner, the paper's
//! p0..p48 on its 7x7 grid, 4-connected moves) read from a MovingAI `.map`
//! file or inline rows or generated in the benchmark's styles; or a graph of
//! named stations (a roadmap: docks, shelves, junctions), whose moves go
//! along its edges. Every move takes one world step. The planners, the
//! navigation model (section 5.1's B over positions), the filters and
//! `World::step` see only places, neighbours and moves, so they are the same
//! on both.

use std::borrow::Cow;
use std::fmt;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A map that could not be read: the 1-based line and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MapError {
    /// 1-based line of the map text.
    pub line: usize,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for MapError {}

/// The places robots stand on, free or blocked, and how they connect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Map {
    blocked: Vec<bool>,
    layout: Layout,
}

/// How a map's places connect.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Layout {
    /// A `width` x `height` grid, 4-connected.
    Grid { width: usize, height: usize },
    /// A graph of stations.
    Graph(Graph),
}

/// A graph of named stations: the edges (both ways), and where each
/// station is drawn (integer layout coordinates, for pictures only).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Graph {
    names: Vec<String>,
    at: Vec<(usize, usize)>,
    /// Each station's neighbours, ascending.
    adjacent: Vec<Vec<usize>>,
}

/// A station of a graph map, as [`Map::graph`] takes it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Station {
    /// Its name, unique in the map.
    pub name: String,
    /// Where it is drawn, `(x, y)`; `None`: placed in rows by its index.
    pub at: Option<(usize, usize)>,
}

/// A move: on a grid one of the four directions or a wait; on a graph a
/// move to an adjacent station or a wait.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Move {
    /// y - 1.
    Up,
    /// y + 1.
    Down,
    /// x - 1.
    Left,
    /// x + 1.
    Right,
    /// Stay.
    Wait,
    /// To the station of this index (graph maps).
    To(usize),
}

impl Move {
    /// The grid's five, in this order.
    pub const ALL: [Move; 5] = [Move::Up, Move::Down, Move::Left, Move::Right, Move::Wait];

    /// The action name used in models, policies and on the wire: `up`,
    /// `down`, `left`, `right`, `wait`, or `to_<station index>`.
    pub fn name(self) -> Cow<'static, str> {
        match self {
            Move::Up => "up".into(),
            Move::Down => "down".into(),
            Move::Left => "left".into(),
            Move::Right => "right".into(),
            Move::Wait => "wait".into(),
            Move::To(p) => format!("to_{p}").into(),
        }
    }

    /// The move of that name.
    pub fn from_name(name: &str) -> Option<Move> {
        if let Some(p) = name.strip_prefix("to_") {
            return p.parse().ok().map(Move::To);
        }
        Move::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// MovingAI passable characters.
fn passable(c: char) -> Option<bool> {
    match c {
        '.' | 'G' | 'S' => Some(true),
        '@' | 'O' | 'T' | 'W' => Some(false),
        _ => None,
    }
}

impl Map {
    /// An empty grid.
    pub fn empty(width: usize, height: usize) -> Map {
        Map { blocked: vec![false; width * height], layout: Layout::Grid { width, height } }
    }

    /// A graph of stations and edges between them (by index, both ways).
    /// Errors name the station or edge by its index.
    pub fn graph(stations: Vec<Station>, edges: &[(usize, usize)]) -> Result<Map, MapError> {
        let n = stations.len();
        if n == 0 {
            return Err(MapError { line: 1, message: "the graph has no stations".into() });
        }
        let mut names: Vec<String> = Vec::with_capacity(n);
        for (i, s) in stations.iter().enumerate() {
            let digits = s.name.strip_prefix('p').unwrap_or(&s.name);
            let like_an_index = !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit());
            if s.name.is_empty() || s.name.starts_with("to_") || like_an_index {
                return Err(MapError {
                    line: 1,
                    message: format!(
                        "stations[{i}]: the name {:?} is empty, reads as a place's index (12, p12) or starts \
                         with to_, expected a name like dock or shelf_a",
                        s.name
                    ),
                });
            }
            if let Some(j) = names.iter().position(|m| *m == s.name) {
                return Err(MapError {
                    line: 1,
                    message: format!("stations[{i}]: the name {:?} is already station {j}'s", s.name),
                });
            }
            names.push(s.name.clone());
        }
        let mut adjacent = vec![Vec::new(); n];
        for (k, &(a, b)) in edges.iter().enumerate() {
            if a >= n || b >= n || a == b {
                return Err(MapError {
                    line: 1,
                    message: format!("edges[{k}]: ({a}, {b}) is not an edge between two of the {n} stations"),
                });
            }
            adjacent[a].push(b);
            adjacent[b].push(a);
        }
        for a in &mut adjacent {
            a.sort_unstable();
            a.dedup();
        }
        let cols = (n as f64).sqrt().ceil() as usize;
        let at = stations.iter().enumerate().map(|(i, s)| s.at.unwrap_or((i % cols, i / cols))).collect();
        Ok(Map { blocked: vec![false; n], layout: Layout::Graph(Graph { names, at, adjacent }) })
    }

    /// From rows of MovingAI characters (`.` free, `@` blocked), the first
    /// row the top.
    pub fn from_rows(rows: &[&str]) -> Result<Map, MapError> {
        let height = rows.len();
        let width = rows.first().map_or(0, |r| r.chars().count());
        if width == 0 || height == 0 {
            return Err(MapError { line: 1, message: "the map is empty, expected rows of . and @".into() });
        }
        let mut blocked = Vec::with_capacity(width * height);
        for (y, row) in rows.iter().enumerate() {
            let n = row.chars().count();
            if n != width {
                return Err(MapError { line: y + 1, message: format!("row {y} has {n} cells, expected {width}") });
            }
            for (x, c) in row.chars().enumerate() {
                match passable(c) {
                    Some(p) => blocked.push(!p),
                    None => {
                        return Err(MapError {
                            line: y + 1,
                            message: format!(
                                "cell ({x}, {y}) is {c:?}, expected one of . G S (free) @ O T W (blocked)"
                            ),
                        })
                    }
                }
            }
        }
        Ok(Map { blocked, layout: Layout::Grid { width, height } })
    }

    /// A MovingAI `.map` file: `type octile`, `height H`, `width W`, `map`,
    /// then H rows of W characters.
    pub fn parse_movingai(text: &str) -> Result<Map, MapError> {
        let lines: Vec<&str> = text.lines().collect();
        let header = |k: usize, key: &str| -> Result<&str, MapError> {
            let line = lines.get(k).map(|l| l.trim()).unwrap_or("");
            line.strip_prefix(key)
                .map(str::trim)
                .ok_or_else(|| MapError { line: k + 1, message: format!("expected `{key} ...`, found {line:?}") })
        };
        header(0, "type")?;
        let number = |k: usize, key: &str| -> Result<usize, MapError> {
            let v = header(k, key)?;
            v.parse().map_err(|_| MapError { line: k + 1, message: format!("{key} is {v:?}, expected a whole number") })
        };
        let height = number(1, "height")?;
        let width = number(2, "width")?;
        if lines.get(3).map(|l| l.trim()) != Some("map") {
            return Err(MapError { line: 4, message: "expected the line `map`".into() });
        }
        let rows: Vec<&str> = lines.iter().skip(4).map(|l| l.trim_end_matches('\r')).take(height).collect();
        if rows.len() != height {
            return Err(MapError {
                line: 5 + rows.len(),
                message: format!("{} rows, expected height {height}", rows.len()),
            });
        }
        let g = Map::from_rows(&rows).map_err(|e| MapError { line: e.line + 4, message: e.message })?;
        if g.width() != width {
            return Err(MapError {
                line: 5,
                message: format!("rows have {} cells, expected width {width}", g.width()),
            });
        }
        Ok(g)
    }

    /// Whether this is a grid (else a graph of stations).
    pub fn is_grid(&self) -> bool {
        matches!(self.layout, Layout::Grid { .. })
    }

    /// Width: of the grid in cells, of a graph's drawing in layout units.
    pub fn width(&self) -> usize {
        match &self.layout {
            Layout::Grid { width, .. } => *width,
            Layout::Graph(g) => g.at.iter().map(|&(x, _)| x + 1).max().unwrap_or(1),
        }
    }

    /// Height: of the grid in cells, of a graph's drawing in layout units.
    pub fn height(&self) -> usize {
        match &self.layout {
            Layout::Grid { height, .. } => *height,
            Layout::Graph(g) => g.at.iter().map(|&(_, y)| y + 1).max().unwrap_or(1),
        }
    }

    /// Number of places (cells or stations).
    pub fn cells(&self) -> usize {
        self.blocked.len()
    }

    /// The place at `(x, y)`: on a grid `y * width + x`, on a graph the
    /// station drawn there. `None` outside the map.
    pub fn index(&self, x: usize, y: usize) -> Option<usize> {
        match &self.layout {
            Layout::Grid { width, height } => (x < *width && y < *height).then_some(y * width + x),
            Layout::Graph(g) => g.at.iter().position(|&a| a == (x, y)),
        }
    }

    /// `(x, y)` of place p: its cell, or where its station is drawn.
    pub fn coords(&self, p: usize) -> (usize, usize) {
        match &self.layout {
            Layout::Grid { width, .. } => (p % width, p / width),
            Layout::Graph(g) => g.at.get(p).copied().unwrap_or((0, 0)),
        }
    }

    /// How people name place p: `p24` on a grid, the station's name on a
    /// graph.
    pub fn name(&self, p: usize) -> String {
        match &self.layout {
            Layout::Graph(g) if p < g.names.len() => g.names[p].clone(),
            _ => format!("p{p}"),
        }
    }

    /// The place of that name (`p24` or `24` on a grid; a station's name or
    /// index on a graph).
    pub fn named(&self, name: &str) -> Option<usize> {
        let n = name.trim();
        let index = n.strip_prefix('p').unwrap_or(n).parse::<usize>().ok().filter(|&p| p < self.cells());
        match &self.layout {
            Layout::Graph(g) => g.names.iter().position(|s| s == n).or(index),
            Layout::Grid { .. } => index,
        }
    }

    /// Whether p is on the map and not blocked.
    pub fn is_free(&self, p: usize) -> bool {
        p < self.cells() && !self.blocked[p]
    }

    /// Which places are blocked, 64 a word (place p is bit p % 64 of word
    /// p / 64): what a cache keeps to tell whether the map changed, an
    /// eighth of a byte a place.
    pub fn blocked_bits(&self) -> Vec<u64> {
        self.blocked
            .chunks(64)
            .map(|w| w.iter().enumerate().filter(|(_, b)| **b).fold(0u64, |acc, (i, _)| acc | (1 << i)))
            .collect()
    }

    /// Blocks or frees place p.
    pub fn set_blocked(&mut self, p: usize, blocked: bool) {
        if p < self.cells() {
            self.blocked[p] = blocked;
        }
    }

    /// The place a move leads to, or `None` when the move does not exist
    /// there: off the grid, a direction on a graph, a station that is not
    /// adjacent (blocked places are the caller's to check). A move to the
    /// station a robot stands on keeps it there.
    pub fn step(&self, p: usize, m: Move) -> Option<usize> {
        if p >= self.cells() {
            return None;
        }
        match (&self.layout, m) {
            (_, Move::Wait) => Some(p),
            (Layout::Grid { width, height }, m) => {
                let (x, y) = (p % width, p / width);
                match m {
                    Move::Up if y > 0 => Some(p - width),
                    Move::Down if y + 1 < *height => Some(p + width),
                    Move::Left if x > 0 => Some(p - 1),
                    Move::Right if x + 1 < *width => Some(p + 1),
                    _ => None,
                }
            }
            // a move to the station it stands on is the wait
            (Layout::Graph(_), Move::To(q)) if q == p => Some(p),
            (Layout::Graph(g), Move::To(q)) => g.adjacent[p].binary_search(&q).is_ok().then_some(q),
            (Layout::Graph(_), _) => None,
        }
    }

    /// Every move of the map, the same at every place (the actions of
    /// section 5.1's B): the grid's five, or a move to each station and the
    /// wait.
    pub fn moves(&self) -> Vec<Move> {
        match &self.layout {
            Layout::Grid { .. } => Move::ALL.to_vec(),
            Layout::Graph(_) => (0..self.cells()).map(Move::To).chain([Move::Wait]).collect(),
        }
    }

    /// The index of move `m` in [`Map::moves`] (the action of B); a move
    /// that is not the map's is the wait's.
    pub fn action_index(&self, m: Move) -> usize {
        match (&self.layout, m) {
            (Layout::Grid { .. }, m) => Move::ALL.iter().position(|&a| a == m).unwrap_or(4),
            (Layout::Graph(_), Move::To(q)) if q < self.cells() => q,
            (Layout::Graph(_), _) => self.cells(),
        }
    }

    /// The index of the wait in [`Map::moves`].
    pub fn wait_action(&self) -> usize {
        self.action_index(Move::Wait)
    }

    /// Where one move of a robot that could make any move leads from p,
    /// once per way there (a move that is not possible stays): on a grid
    /// the five moves', on a graph the stay and each free neighbour. The
    /// spread of a peer whose move is not known (B's `any`).
    pub fn reach(&self, p: usize) -> Vec<usize> {
        match &self.layout {
            Layout::Grid { .. } => {
                Move::ALL.iter().map(|&m| self.step(p, m).filter(|&q| self.is_free(q)).unwrap_or(p)).collect()
            }
            Layout::Graph(_) => std::iter::once(p).chain(self.neighbours(p)).collect(),
        }
    }

    /// The free neighbours of p.
    pub fn neighbours(&self, p: usize) -> Neighbours<'_> {
        let inner = match &self.layout {
            _ if p >= self.cells() => Inner::Slice([].iter()),
            Layout::Grid { .. } => {
                let mut cells = [usize::MAX; 4];
                for (k, m) in [Move::Up, Move::Down, Move::Left, Move::Right].into_iter().enumerate() {
                    if let Some(q) = self.step(p, m) {
                        cells[k] = q;
                    }
                }
                Inner::Grid(cells, 0)
            }
            Layout::Graph(g) => Inner::Slice(g.adjacent[p].iter()),
        };
        Neighbours { map: self, inner }
    }

    /// The move from p to an adjacent q (or to p itself: the wait).
    pub fn move_between(&self, p: usize, q: usize) -> Option<Move> {
        match &self.layout {
            _ if p == q && p < self.cells() => Some(Move::Wait),
            Layout::Grid { .. } => Move::ALL.into_iter().find(|&m| self.step(p, m) == Some(q)),
            Layout::Graph(_) => self.step(p, Move::To(q)).map(Move::To),
        }
    }

    /// A lower bound on the steps from p to q (A*'s heuristic): the
    /// Manhattan distance on a grid, 0 on a graph (its edges can be of any
    /// length in the drawing).
    pub fn heuristic(&self, p: usize, q: usize) -> usize {
        match &self.layout {
            Layout::Grid { width, .. } => (p % width).abs_diff(q % width) + (p / width).abs_diff(q / width),
            Layout::Graph(_) => 0,
        }
    }

    /// Every edge `(a, b)` with `a < b` (both ends free or not): the grid's
    /// or the graph's.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for a in 0..self.cells() {
            let next: Vec<usize> = match &self.layout {
                Layout::Grid { .. } => [Move::Down, Move::Right].iter().filter_map(|&m| self.step(a, m)).collect(),
                Layout::Graph(g) => g.adjacent[a].iter().copied().filter(|&b| b > a).collect(),
            };
            out.extend(next.into_iter().map(|b| (a, b)));
        }
        out
    }

    /// Rows of `.` and `@` (a grid; a graph has none).
    pub fn to_rows(&self) -> Vec<String> {
        let Layout::Grid { width, height } = self.layout else { return Vec::new() };
        (0..height).map(|y| (0..width).map(|x| if self.blocked[y * width + x] { '@' } else { '.' }).collect()).collect()
    }

    /// Whether every free place is reachable from every other.
    pub fn is_connected(&self) -> bool {
        let Some(start) = (0..self.cells()).find(|&p| self.is_free(p)) else { return true };
        let mut seen = vec![false; self.cells()];
        let mut stack = vec![start];
        seen[start] = true;
        let mut count = 1;
        while let Some(p) = stack.pop() {
            for q in self.neighbours(p) {
                if !seen[q] {
                    seen[q] = true;
                    count += 1;
                    stack.push(q);
                }
            }
        }
        count == self.blocked.iter().filter(|&&b| !b).count()
    }
}

/// The free neighbours of a place ([`Map::neighbours`]).
pub struct Neighbours<'a> {
    map: &'a Map,
    inner: Inner<'a>,
}

enum Inner<'a> {
    Grid([usize; 4], usize),
    Slice(std::slice::Iter<'a, usize>),
}

impl Iterator for Neighbours<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        loop {
            let q = match &mut self.inner {
                Inner::Grid(cells, k) => {
                    let q = *cells.get(*k)?;
                    *k += 1;
                    q
                }
                Inner::Slice(it) => *it.next()?,
            };
            if self.map.is_free(q) {
                return Some(q);
            }
        }
    }
}

/// Map styles of the MovingAI benchmark, made by this project.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapStyle {
    /// No obstacles (empty-8-8, empty-32-32).
    Empty,
    /// Obstacles at a density, the free cells kept connected
    /// (random-32-32-10: 0.10).
    Random(f64),
    /// Square rooms of this inner size with one door per wall
    /// (room-32-32-4: 4).
    Rooms(usize),
}

/// Generates a map of the style, deterministically from `seed`.
pub fn generate(width: usize, height: usize, style: MapStyle, seed: u64) -> Map {
    let mut g = Map::empty(width, height);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    match style {
        MapStyle::Empty => {}
        MapStyle::Random(density) => {
            let target = (density.clamp(0.0, 0.9) * g.cells() as f64).round() as usize;
            let mut placed = 0;
            let mut tries = 0;
            while placed < target && tries < 50 * g.cells() {
                tries += 1;
                let p = rng.random_range(0..g.cells());
                if !g.is_free(p) {
                    continue;
                }
                g.set_blocked(p, true);
                if g.is_connected() {
                    placed += 1;
                } else {
                    g.set_blocked(p, false);
                }
            }
        }
        MapStyle::Rooms(size) => {
            let step = size.max(1) + 1;
            for y in 0..height {
                for x in 0..width {
                    if x % step == size || y % step == size {
                        g.set_blocked(y * width + x, true);
                    }
                }
            }
            // one door in each wall segment between two rooms
            for y in (size..height).step_by(step) {
                for x0 in (0..width).step_by(step) {
                    let x = x0 + rng.random_range(0..size.max(1)).min(width - 1 - x0.min(width - 1));
                    g.set_blocked(y * width + x.min(width - 1), false);
                }
            }
            for x in (size..width).step_by(step) {
                for y0 in (0..height).step_by(step) {
                    let y = y0 + rng.random_range(0..size.max(1)).min(height - 1 - y0.min(height - 1));
                    g.set_blocked(y.min(height - 1) * width + x, false);
                }
            }
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_bits_name_the_blocked_places() {
        let mut g = Map::empty(10, 7);
        assert_eq!(g.blocked_bits(), vec![0, 0]);
        for p in [0, 63, 64, 69] {
            g.set_blocked(p, true);
        }
        assert_eq!(g.blocked_bits(), vec![1 | 1 << 63, 1 | 1 << 5]);
        g.set_blocked(63, false);
        assert_eq!(g.blocked_bits(), vec![1, 1 | 1 << 5]);
    }

    #[test]
    fn paper_indexing() {
        let g = Map::empty(7, 7);
        assert_eq!(g.index(3, 4), Some(31));
        assert_eq!(g.index(7, 0), None);
        assert_eq!(g.coords(26), (5, 3));
        assert_eq!(g.step(28, Move::Right), Some(29));
        assert_eq!(g.step(28, Move::Left), None);
        assert_eq!(g.step(2, Move::Down), Some(9));
        assert_eq!(g.move_between(2, 1), Some(Move::Left));
    }

    #[test]
    fn movingai_format_and_errors() {
        let g = Map::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n").unwrap();
        assert!(!g.is_free(1) && g.is_free(0) && g.is_free(5));
        let e = Map::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n.x.\n").unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.message.contains("'x'"));
        assert_eq!(Map::parse_movingai("type octile\nheight two\n").unwrap_err().line, 2);
        assert!(Map::parse_movingai("type octile\nheight 3\nwidth 3\nmap\n...\n")
            .unwrap_err()
            .message
            .contains("1 rows"));
    }

    #[test]
    fn generated_maps_have_their_style() {
        let r = generate(32, 32, MapStyle::Random(0.1), 7);
        let blocked = r.to_rows().iter().flat_map(|row| row.chars()).filter(|&c| c == '@').count();
        assert_eq!(blocked, 102);
        assert!(r.is_connected());
        assert_eq!(r, generate(32, 32, MapStyle::Random(0.1), 7), "deterministic for a seed");
        let rooms = generate(32, 32, MapStyle::Rooms(4), 1);
        assert!(rooms.is_connected(), "{:#?}", rooms.to_rows());
        assert!(!rooms.is_free(4) || !rooms.is_free(32 + 4));
    }

    fn stations(names: &[&str]) -> Vec<Station> {
        names.iter().map(|n| Station { name: n.to_string(), at: None }).collect()
    }

    #[test]
    fn a_graph_moves_along_its_edges_only() {
        // dock - a - b, a - c
        let g = Map::graph(stations(&["dock", "a", "b", "c"]), &[(0, 1), (1, 2), (1, 3)]).unwrap();
        assert!(!g.is_grid());
        assert_eq!(g.cells(), 4);
        assert_eq!(g.step(0, Move::To(1)), Some(1));
        assert_eq!(g.step(0, Move::To(2)), None, "not adjacent");
        assert_eq!(g.step(0, Move::Right), None, "no directions on a graph");
        assert_eq!(g.step(2, Move::Wait), Some(2));
        assert_eq!(g.step(2, Move::To(2)), Some(2), "to where it stands: it stays");
        assert_eq!(g.neighbours(1).collect::<Vec<_>>(), vec![0, 2, 3]);
        assert_eq!(g.move_between(1, 3), Some(Move::To(3)));
        assert_eq!(g.move_between(0, 3), None);
        assert_eq!(g.move_between(3, 3), Some(Move::Wait));
        assert_eq!(g.moves().len(), 5, "a move to each station and the wait");
        assert_eq!((g.action_index(Move::To(2)), g.wait_action()), (2, 4));
        assert_eq!(g.reach(1), vec![1, 0, 2, 3]);
        assert_eq!(g.edges(), vec![(0, 1), (1, 2), (1, 3)]);
        assert_eq!((g.name(2), g.named("c"), g.named("3"), g.named("x")), ("b".to_string(), Some(3), Some(3), None));
        let mut blocked = g.clone();
        blocked.set_blocked(1, true);
        assert_eq!(blocked.neighbours(0).count(), 0);
        assert!(!blocked.is_connected() && g.is_connected());
        assert!(g.to_rows().is_empty());
        // drawn in rows of two by index unless placed
        assert_eq!((g.coords(3), g.width(), g.height()), ((1, 1), 2, 2));
        assert_eq!(Move::from_name(&Move::To(12).name()), Some(Move::To(12)));
    }

    #[test]
    fn graph_errors_name_the_station_or_edge() {
        let e = Map::graph(stations(&["a", "a"]), &[]).unwrap_err();
        assert!(e.message.contains("stations[1]") && e.message.contains("station 0"), "{e}");
        let e = Map::graph(stations(&["a", "b"]), &[(0, 2)]).unwrap_err();
        assert!(e.message.contains("edges[0]"), "{e}");
        let e = Map::graph(stations(&["a", "to_b"]), &[]).unwrap_err();
        assert!(e.message.contains("stations[1]"), "{e}");
        for index_like in ["7", "p7"] {
            assert!(Map::graph(stations(&["a", index_like]), &[]).is_err(), "{index_like}");
        }
        assert!(Map::graph(stations(&["pump", "p"]), &[]).is_ok());
        assert!(Map::graph(vec![], &[]).is_err());
    }
}
