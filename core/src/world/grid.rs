//! The grid: cells `p = y * width + x` ((0, 0) the top-left corner), the
//! paper's p0..p48 on its 7x7 grid; 4-connected moves. Read from a MovingAI
//! `.map` file or from inline rows, or generated in the benchmark's styles.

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

/// A 4-connected grid of free and blocked cells.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    width: usize,
    height: usize,
    blocked: Vec<bool>,
}

/// A move on the grid.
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
}

impl Move {
    /// All five, in this order.
    pub const ALL: [Move; 5] = [Move::Up, Move::Down, Move::Left, Move::Right, Move::Wait];

    /// The action name used in models and policies.
    pub fn name(self) -> &'static str {
        match self {
            Move::Up => "up",
            Move::Down => "down",
            Move::Left => "left",
            Move::Right => "right",
            Move::Wait => "wait",
        }
    }

    /// The move of that name.
    pub fn from_name(name: &str) -> Option<Move> {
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

impl Grid {
    /// An empty grid.
    pub fn empty(width: usize, height: usize) -> Grid {
        Grid { width, height, blocked: vec![false; width * height] }
    }

    /// From rows of MovingAI characters (`.` free, `@` blocked), the first
    /// row the top.
    pub fn from_rows(rows: &[&str]) -> Result<Grid, MapError> {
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
        Ok(Grid { width, height, blocked })
    }

    /// A MovingAI `.map` file: `type octile`, `height H`, `width W`, `map`,
    /// then H rows of W characters.
    pub fn parse_movingai(text: &str) -> Result<Grid, MapError> {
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
        let g = Grid::from_rows(&rows).map_err(|e| MapError { line: e.line + 4, message: e.message })?;
        if g.width != width {
            return Err(MapError { line: 5, message: format!("rows have {} cells, expected width {width}", g.width) });
        }
        Ok(g)
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// `y * width + x`.
    pub fn index(&self, x: usize, y: usize) -> usize {
        y * self.width + x
    }

    /// `(x, y)` of cell p.
    pub fn coords(&self, p: usize) -> (usize, usize) {
        (p % self.width, p / self.width)
    }

    /// Whether p is on the grid and not blocked.
    pub fn is_free(&self, p: usize) -> bool {
        p < self.cells() && !self.blocked[p]
    }

    /// Blocks or frees cell p.
    pub fn set_blocked(&mut self, p: usize, blocked: bool) {
        if p < self.cells() {
            self.blocked[p] = blocked;
        }
    }

    /// The cell a move leads to, or `None` off the grid (blocked cells are
    /// the caller's to check).
    pub fn step(&self, p: usize, m: Move) -> Option<usize> {
        let (x, y) = self.coords(p);
        match m {
            Move::Up if y > 0 => Some(p - self.width),
            Move::Down if y + 1 < self.height => Some(p + self.width),
            Move::Left if x > 0 => Some(p - 1),
            Move::Right if x + 1 < self.width => Some(p + 1),
            Move::Wait => Some(p),
            _ => None,
        }
    }

    /// The free 4-neighbours of p.
    pub fn neighbours(&self, p: usize) -> impl Iterator<Item = usize> + '_ {
        [Move::Up, Move::Down, Move::Left, Move::Right]
            .into_iter()
            .filter_map(move |m| self.step(p, m))
            .filter(|&q| self.is_free(q))
    }

    /// The move from p to an adjacent q.
    pub fn move_between(&self, p: usize, q: usize) -> Option<Move> {
        Move::ALL.into_iter().find(|&m| self.step(p, m) == Some(q))
    }

    /// Rows of `.` and `@`.
    pub fn to_rows(&self) -> Vec<String> {
        (0..self.height)
            .map(|y| (0..self.width).map(|x| if self.blocked[self.index(x, y)] { '@' } else { '.' }).collect())
            .collect()
    }

    /// Whether every free cell is reachable from every other.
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
pub fn generate(width: usize, height: usize, style: MapStyle, seed: u64) -> Grid {
    let mut g = Grid::empty(width, height);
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
                        g.set_blocked(g.index(x, y), true);
                    }
                }
            }
            // one door in each wall segment between two rooms
            for y in (size..height).step_by(step) {
                for x0 in (0..width).step_by(step) {
                    let x = x0 + rng.random_range(0..size.max(1)).min(width - 1 - x0.min(width - 1));
                    g.set_blocked(g.index(x.min(width - 1), y), false);
                }
            }
            for x in (size..width).step_by(step) {
                for y0 in (0..height).step_by(step) {
                    let y = y0 + rng.random_range(0..size.max(1)).min(height - 1 - y0.min(height - 1));
                    g.set_blocked(g.index(x, y.min(height - 1)), false);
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
    fn paper_indexing() {
        let g = Grid::empty(7, 7);
        assert_eq!(g.index(3, 4), 31);
        assert_eq!(g.coords(26), (5, 3));
        assert_eq!(g.step(28, Move::Right), Some(29));
        assert_eq!(g.step(28, Move::Left), None);
        assert_eq!(g.step(2, Move::Down), Some(9));
        assert_eq!(g.move_between(2, 1), Some(Move::Left));
    }

    #[test]
    fn movingai_format_and_errors() {
        let g = Grid::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n...\n").unwrap();
        assert!(!g.is_free(1) && g.is_free(0) && g.is_free(5));
        let e = Grid::parse_movingai("type octile\nheight 2\nwidth 3\nmap\n.@.\n.x.\n").unwrap_err();
        assert_eq!(e.line, 6);
        assert!(e.message.contains("'x'"));
        assert_eq!(Grid::parse_movingai("type octile\nheight two\n").unwrap_err().line, 2);
        assert!(Grid::parse_movingai("type octile\nheight 3\nwidth 3\nmap\n...\n")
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
        assert!(!rooms.is_free(rooms.index(4, 0)) || !rooms.is_free(rooms.index(4, 1)));
    }
}
