//! The map with every robot's path: walls, obstacles of the timeline (with
//! the steps they came and went), goals, chargers, waypoints, and one
//! coloured polyline per robot, start and end marked; a legend on the right.

use std::collections::BTreeMap;

use anyhow::Result;
use iibt::scenario::Scenario;
use iibt::world::{Event, WorldEvent};
use iibt_swarm::sim::SimResult;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{robot_colour, svg, truncate};

const WALL: RGBColor = RGBColor(0x33, 0x33, 0x33);
const OBSTACLE: RGBColor = RGBColor(0xf0, 0xa2, 0x02);
const REMOVED: RGBColor = RGBColor(0xfa, 0xe3, 0xb0);
const GOAL_FILL: RGBColor = RGBColor(0xe4, 0xf3, 0xe9);
const FREE_EDGE: RGBColor = RGBColor(0xd0, 0xd0, 0xd0);
const GOAL: RGBColor = RGBColor(0x2e, 0x8b, 0x57);
const GREY: RGBColor = RGBColor(0x70, 0x70, 0x70);
const LEGEND_W: i32 = 260;

/// Obstacle changes per cell: (step, added) in order.
fn obstacle_changes(r: &SimResult) -> BTreeMap<usize, Vec<(u64, bool)>> {
    let mut out: BTreeMap<usize, Vec<(u64, bool)>> = BTreeMap::new();
    for (step, e) in &r.events {
        match e {
            WorldEvent::Applied(Event::AddObstacle(p)) => out.entry(*p).or_default().push((*step, true)),
            WorldEvent::Applied(Event::RemoveObstacle(p)) => out.entry(*p).or_default().push((*step, false)),
            _ => {}
        }
    }
    out
}

/// "+3 -7": added at step 3, removed at step 7.
fn changes_text(changes: &[(u64, bool)]) -> String {
    changes.iter().map(|(s, add)| format!("{}{s}", if *add { '+' } else { '-' })).collect::<Vec<_>>().join(" ")
}

/// The SVG of the map and the paths.
pub(super) fn chart(scenario: &Scenario, r: &SimResult) -> Result<String> {
    let g = &scenario.map;
    let (w, h) = (g.width().max(1), g.height().max(1));
    let c = (640 / w.max(h)).clamp(6, 64) as i32;
    let small = w <= 16 && h <= 16;
    let (ox, oy) = (20, 48);
    let n = r.paths.len();
    let changes = obstacle_changes(r);
    // waypoints: (robot, cell, what)
    let mut waypoints: Vec<(usize, usize, String)> = Vec::new();
    for (i, spec) in scenario.robots.iter().enumerate() {
        waypoints.extend(spec.waypoints.iter().map(|&(p, pref)| (i, p, format!("preference {pref}"))));
    }
    for (step, e) in &r.events {
        if let WorldEvent::Applied(Event::AddWaypoint(i, p)) = e {
            waypoints.push((*i, *p, format!("added step {step}")));
        }
    }
    let mut legend: Vec<String> = Vec::new();
    for (i, id) in r.robots.iter().enumerate() {
        let path = r.paths.get(i).map(Vec::as_slice).unwrap_or_default();
        let ends = match (path.first(), path.last()) {
            (Some(&a), Some(&b)) => format!("{} to {}", g.name(a), g.name(b)),
            _ => "no path".into(),
        };
        let goal = r.goals.get(i).copied().flatten().map_or("no goal".into(), |goal| format!("goal {}", g.name(goal)));
        legend.push(truncate(&format!("{id}: {ends}, {goal}"), 32));
    }
    let mut notes: Vec<String> = Vec::new();
    for (p, ch) in changes.iter().take(10) {
        notes.push(truncate(&format!("obstacle {}: {}", g.name(*p), changes_text(ch)), 36));
    }
    if changes.len() > 10 {
        notes.push(format!("... {} more obstacles", changes.len() - 10));
    }
    for (i, p, what) in waypoints.iter().take(10) {
        let id = r.robots.get(*i).map_or("?", String::as_str);
        notes.push(truncate(&format!("waypoint of {id}: {}, {what}", g.name(*p)), 34));
    }
    let keys = 8;
    let legend_h = 40 + 20 * (legend.len() + keys + notes.len() + 2) as i32;
    let width = (ox + w as i32 * c + 24 + LEGEND_W) as u32;
    let height = (oy + h as i32 * c + 24).max(oy + legend_h) as u32;
    let steps = r.paths.iter().map(|p| p.len().saturating_sub(1)).max().unwrap_or(0);
    let title = format!("{}: {} robots, {} steps", scenario.name, n, steps);

    let origin = |p: usize| -> (i32, i32) {
        let (x, y) = g.coords(p);
        (ox + x as i32 * c, oy + y as i32 * c)
    };
    // a graph's stations are drawn smaller than their squares, its edges
    // as lines between them
    let inset = if g.is_grid() { 0 } else { (c / 6).max(1) };
    let font = |size: f64| ("sans-serif", size).into_font();
    let label_size = (c as f64 * 0.24).clamp(8.0, 13.0);
    let centred = Pos::new(HPos::Center, VPos::Center);
    svg("trajectory.svg", (width, height), |root| {
        root.draw(&Text::new(title.clone(), (ox, 14), font(18.0)))?;
        for (a, b) in if g.is_grid() { Vec::new() } else { g.edges() } {
            let ((xa, ya), (xb, yb)) = (origin(a), origin(b));
            let line = vec![(xa + c / 2, ya + c / 2), (xb + c / 2, yb + c / 2)];
            root.draw(&PathElement::new(line, FREE_EDGE.stroke_width((c / 10).clamp(1, 6) as u32)))?;
        }
        for p in 0..g.cells() {
            let (x, y) = origin(p);
            let (x, y, c) = (x + inset, y + inset, c - 2 * inset);
            let fill = match changes.get(&p).and_then(|ch| ch.last()) {
                Some((_, true)) => OBSTACLE,
                Some((_, false)) => REMOVED,
                None if !g.is_free(p) => WALL,
                None if scenario.goals.contains(&p) => GOAL_FILL,
                None => WHITE,
            };
            root.draw(&Rectangle::new([(x, y), (x + c, y + c)], fill.filled()))?;
            if c >= 8 {
                root.draw(&Rectangle::new([(x, y), (x + c, y + c)], FREE_EDGE.stroke_width(1)))?;
            }
        }
        for &goal in &scenario.goals {
            let (x, y) = origin(goal);
            let inset = (c / 10).max(1);
            let stroke = (c / 14).clamp(1, 4) as u32;
            root.draw(&Rectangle::new(
                [(x + inset, y + inset), (x + c - inset, y + c - inset)],
                GOAL.stroke_width(stroke),
            ))?;
        }
        for (i, spec) in scenario.robots.iter().enumerate() {
            if let Some(p) = spec.charger {
                let (x, y) = origin(p);
                // a triangle in the lower left corner
                let s = (c * 2 / 5).max(4);
                let (x0, y1) = (x + (c / 12).max(1), y + c - (c / 12).max(1));
                let corner = vec![(x0, y1 - s), (x0 + s, y1), (x0, y1)];
                root.draw(&Polygon::new(corner, robot_colour(i).filled()))?;
                if c >= 32 {
                    let style = TextStyle::from(font(label_size).style(FontStyle::Bold)).color(&WHITE).pos(centred);
                    root.draw(&Text::new("C", (x0 + s / 3, y1 - s / 3), style))?;
                }
            }
        }
        for (i, p, _) in &waypoints {
            let (x, y) = origin(*p);
            let s = (c / 4).clamp(3, 10);
            let (cx, cy) = (x + c - (c / 10).max(1) - s, y + c - (c / 10).max(1) - s);
            let diamond = vec![(cx, cy - s), (cx + s, cy), (cx, cy + s), (cx - s, cy)];
            root.draw(&Polygon::new(diamond, robot_colour(*i).filled()))?;
        }
        if small {
            for p in 0..g.cells() {
                let (x, y) = origin(p);
                let (x, y) = (x + inset, y + inset);
                let colour = if !g.is_free(p) && !changes.contains_key(&p) { RGBColor(200, 200, 200) } else { GREY };
                let style = TextStyle::from(font(label_size)).color(&colour).pos(Pos::new(HPos::Left, VPos::Top));
                root.draw(&Text::new(truncate(&g.name(p), (c as usize / 7).max(3)), (x + 3, y + 3), style))?;
            }
        }
        if c >= 10 {
            for (p, ch) in &changes {
                let (x, y) = origin(*p);
                let mut text = changes_text(ch);
                if text.len() > c as usize / 6 {
                    // what fits: when it came
                    text = changes_text(&ch[..1]);
                }
                let size = (c as f64 * 0.28).clamp(7.0, 15.0);
                let style = TextStyle::from(font(size).style(FontStyle::Bold)).pos(centred);
                root.draw(&Text::new(text, (x + c / 2, y + c / 2 + c / 8), style))?;
            }
        }
        // paths: each robot shifted a little along the diagonal
        let stroke = (c as f64 / 9.0).round().clamp(1.0, 4.0) as u32;
        let shift = (c as f64 / (2.0 * n.max(1) as f64 + 2.0)).min(6.0);
        let marker = (c / 5).clamp(3, 8);
        for (i, path) in r.paths.iter().enumerate() {
            let colour = robot_colour(i);
            let d = ((i as f64 - (n as f64 - 1.0) / 2.0) * shift).round() as i32;
            let at = |p: usize| {
                let (x, y) = origin(p);
                (x + c / 2 + d, y + c / 2 + d)
            };
            let mut points: Vec<(i32, i32)> = path.iter().map(|&p| at(p)).collect();
            points.dedup();
            if points.len() == 1 {
                points.push(points[0]);
            }
            root.draw(&PathElement::new(points, colour.stroke_width(stroke)))?;
            if let (Some(&a), Some(&b)) = (path.first(), path.last()) {
                root.draw(&Circle::new(at(a), marker, colour.filled()))?;
                root.draw(&Circle::new(at(a), marker, WHITE.stroke_width(1)))?;
                let (x, y) = at(b);
                root.draw(&Rectangle::new([(x - marker, y - marker), (x + marker, y + marker)], colour.filled()))?;
                root.draw(&Rectangle::new(
                    [(x - marker, y - marker), (x + marker, y + marker)],
                    BLACK.stroke_width(1),
                ))?;
            }
        }
        // legend
        let lx = ox + w as i32 * c + 24;
        let mut ly = oy;
        let line = |y: i32| y + 20;
        root.draw(&Text::new("robots (start to end)", (lx, ly), font(14.0).style(FontStyle::Bold)))?;
        ly = line(ly);
        for (i, text) in legend.iter().enumerate() {
            let colour = robot_colour(i);
            root.draw(&PathElement::new(vec![(lx, ly + 7), (lx + 24, ly + 7)], colour.stroke_width(stroke.max(2))))?;
            root.draw(&Text::new(text.clone(), (lx + 32, ly), font(13.0)))?;
            ly = line(ly);
        }
        ly += 8;
        root.draw(&Text::new("map", (lx, ly), font(14.0).style(FontStyle::Bold)))?;
        ly = line(ly);
        let swatch = |fill: RGBColor, y: i32| Rectangle::new([(lx + 4, y), (lx + 18, y + 14)], fill.filled());
        root.draw(&Circle::new((lx + 11, ly + 7), 5, GREY.filled()))?;
        root.draw(&Text::new("start", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&Rectangle::new([(lx + 6, ly + 2), (lx + 16, ly + 12)], GREY.filled()))?;
        root.draw(&Text::new("end", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&swatch(GOAL_FILL, ly))?;
        root.draw(&Rectangle::new([(lx + 4, ly), (lx + 18, ly + 14)], GOAL.stroke_width(2)))?;
        root.draw(&Text::new("goal", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&swatch(WALL, ly))?;
        root.draw(&Text::new("wall", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&swatch(OBSTACLE, ly))?;
        root.draw(&Text::new("obstacle (+step added, -removed)", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&swatch(REMOVED, ly))?;
        root.draw(&Text::new("obstacle removed", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&Polygon::new(vec![(lx + 4, ly), (lx + 18, ly + 14), (lx + 4, ly + 14)], GREY.filled()))?;
        root.draw(&Text::new("charger, its robot's colour", (lx + 32, ly), font(13.0)))?;
        ly = line(ly);
        root.draw(&Polygon::new(
            vec![(lx + 11, ly), (lx + 18, ly + 7), (lx + 11, ly + 14), (lx + 4, ly + 7)],
            GREY.filled(),
        ))?;
        root.draw(&Text::new("waypoint, its robot's colour", (lx + 32, ly), font(13.0)))?;
        ly = line(ly) + 8;
        for note in &notes {
            root.draw(&Text::new(note.clone(), (lx, ly), font(12.0)))?;
            ly = line(ly);
        }
        Ok(())
    })
}
