//! Each robot's battery level per step, its low threshold dashed.

use anyhow::Result;
use iibt::scenario::Scenario;
use iibt_swarm::sim::SimResult;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::{robot_colour, svg, truncate};

const GREY: RGBColor = RGBColor(0x70, 0x70, 0x70);

/// The SVG of the battery levels.
pub(super) fn chart(scenario: &Scenario, r: &SimResult) -> Result<String> {
    let n = r.batteries.len();
    let steps = r.batteries.iter().map(|b| b.len().saturating_sub(1)).max().unwrap_or(0).max(1);
    let finite = |v: &f64| v.is_finite().then_some(*v);
    let top = r
        .batteries
        .iter()
        .flatten()
        .filter_map(finite)
        .chain(scenario.robots.iter().filter_map(|s| finite(&s.battery.capacity)))
        .fold(1.0_f64, f64::max)
        * 1.05;
    // the thresholds, robots sharing one drawn once
    let mut lows: Vec<(f64, Vec<usize>)> = Vec::new();
    for (i, s) in scenario.robots.iter().enumerate().take(n) {
        let low = s.battery.low;
        if low > 0.0 && low.is_finite() {
            match lows.iter_mut().find(|(l, _)| *l == low) {
                Some((_, who)) => who.push(i),
                None => lows.push((low, vec![i])),
            }
        }
    }
    let id = |i: usize| r.robots.get(i).map_or("?", String::as_str);
    let legend_rows = n + lows.len();
    let height = (360).max(80 + 20 * legend_rows as u32);
    svg("battery.svg", (820, height), |root| {
        let (plot, side) = root.split_horizontally(600);
        let mut c = ChartBuilder::on(&plot)
            .caption("battery level per step", ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..steps as f64, 0.0..top)?;
        c.configure_mesh()
            .x_desc("step")
            .y_desc("battery")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style(("sans-serif", 13))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        for (low, who) in &lows {
            let colour = if who.len() == 1 { robot_colour(who[0]) } else { GREY };
            let style = colour.stroke_width(1);
            c.draw_series(DashedLineSeries::new(vec![(0.0, *low), (steps as f64, *low)], 6, 4, style))?;
        }
        // wider lines under narrower ones, so that equal levels stay visible
        let width = |i: usize| if n <= 4 { 2 + 3 * (n - 1 - i) as u32 } else { 2 };
        for (i, levels) in r.batteries.iter().enumerate() {
            let points = levels.iter().enumerate().filter_map(|(s, v)| finite(v).map(|v| (s as f64, v)));
            c.draw_series(LineSeries::new(points, robot_colour(i).stroke_width(width(i))))?;
        }
        let mut y = 50;
        for i in 0..n {
            side.draw(&PathElement::new(vec![(10, y + 7), (40, y + 7)], robot_colour(i).stroke_width(width(i))))?;
            side.draw(&Text::new(truncate(id(i), 28), (48, y), ("sans-serif", 13)))?;
            y += 20;
        }
        for (low, who) in &lows {
            let colour = if who.len() == 1 { robot_colour(who[0]) } else { GREY };
            side.draw(&DashedPathElement::new(vec![(10, y + 7), (40, y + 7)], 6, 4, colour.stroke_width(1)))?;
            let names: Vec<&str> = who.iter().map(|&i| id(i)).collect();
            side.draw(&Text::new(
                truncate(&format!("low {low} ({})", names.join(", ")), 28),
                (48, y),
                ("sans-serif", 13),
            ))?;
            y += 20;
        }
        if n > 1 {
            let grey = ("sans-serif", 12).into_font().color(&GREY);
            side.draw(&Text::new("equal levels overlap:", (10, y + 10), grey.clone()))?;
            side.draw(&Text::new("the wider line is below", (10, y + 26), grey))?;
        }
        Ok(())
    })
}
