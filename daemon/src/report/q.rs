//! One decision's posterior over policies, Q(pi), as a bar chart with the
//! chosen policy's bar highlighted.

use anyhow::Result;
use iibt::node::DecisionTrace;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{outcome_name, svg, truncate};

/// Most bars in one chart; beyond, the largest Q (and the chosen policy).
pub(super) const MAX_BARS: usize = 24;
/// Longest label drawn, in characters.
const MAX_LABEL: usize = 30;

/// A navigation policy's name in short: `via p4 goal p26 | goal p24 path 1
/// (announced)` reads `p4>p26 | p24#1*`; other names stay as they are.
pub(super) fn short(name: &str) -> String {
    name.split(" | ")
        .map(|part| {
            let announced = part.ends_with(" (announced)");
            let part = part.trim_end_matches(" (announced)");
            let words: Vec<&str> = part.split(' ').collect();
            let s = match words.as_slice() {
                ["via", w, "goal", g] => format!("{w}>{g}"),
                ["goal", g, "path", "0"] => g.to_string(),
                ["goal", g, "path", n] => format!("{g}#{n}"),
                ["goal", g, "path", n, "wait", d] => format!("{g}#{n}+{d}w"),
                _ => part.to_string(),
            };
            if announced {
                format!("{s}*")
            } else {
                s
            }
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

const BAR: RGBColor = RGBColor(0x9b, 0xb4, 0xcc);
const CHOSEN: RGBColor = RGBColor(0xd6, 0x27, 0x28);

/// The bars to show: (name, Q, chosen), and whether some were left out.
pub(super) fn bars(t: &DecisionTrace) -> (Vec<(String, f64, bool)>, usize) {
    let n = t.candidates.len().max(t.q.len());
    let all: Vec<(String, f64, bool)> = (0..n)
        .map(|k| {
            let name = t.candidates.get(k).cloned().unwrap_or_else(|| format!("#{k}"));
            let q = t.q.get(k).copied().filter(|q| q.is_finite()).unwrap_or(0.0);
            let chosen = name == t.chosen;
            (name, q, chosen)
        })
        .collect();
    if n <= MAX_BARS {
        return (all, n);
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| all[b].1.total_cmp(&all[a].1).then(a.cmp(&b)));
    let mut keep: Vec<usize> = order[..MAX_BARS].to_vec();
    if let Some(c) = all.iter().position(|b| b.2) {
        if !keep.contains(&c) {
            keep[MAX_BARS - 1] = c;
        }
    }
    (keep.into_iter().map(|k| all[k].clone()).collect(), n)
}

/// The SVG of one decision of `robot` at `step`.
pub(super) fn chart(robot: &str, step: u64, t: &DecisionTrace) -> Result<String> {
    let (bars, total) = bars(t);
    let m = bars.len();
    let p = bars.iter().find(|b| b.2).map_or(0.0, |b| b.1);
    let mut title = format!("{robot} step {step} {}: {} P={p:.3}", t.task, truncate(&short(&t.chosen), 40));
    if total > m {
        title.push_str(&format!(" (top {m} of {total})"));
    }
    let labels: Vec<String> = bars.iter().map(|b| truncate(&short(&b.0), MAX_LABEL)).collect();
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(1);
    // upright labels while they fit under their bar, else read bottom-up
    let width = (90 + 36 * m as u32).max(480).max(40 + 9 * title.chars().count() as u32);
    let slot = (width - 90) as f64 / m.max(1) as f64;
    let rotate = longest as f64 * 7.0 > slot - 4.0;
    let label_area = if rotate { 16 + (6.5 * longest as f64) as u32 } else { 28 };
    let height = 300 + label_area + 26;
    let ymax = (bars.iter().map(|b| b.1).fold(0.0_f64, f64::max) * 1.15).clamp(0.05, 1.12);
    let foot = format!(
        "outcome {}, {} precondition round{}, t = {} ms{}",
        outcome_name(t.outcome),
        t.rounds,
        if t.rounds == 1 { "" } else { "s" },
        t.at_ms,
        if t.holds.is_empty() { String::new() } else { format!(", holds: {}", truncate(&t.holds.join(" "), 60)) }
    );
    svg(&title, (width, height), |root| {
        let (top, bottom) = root.split_vertically(height - 26);
        let mut c = ChartBuilder::on(&top)
            .caption(&title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(label_area)
            .y_label_area_size(52)
            .build_cartesian_2d(-0.5..(m.max(1) as f64 - 0.5), 0.0..ymax)?;
        c.configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .y_desc("Q(\u{3c0})")
            .y_label_formatter(&|v| if ymax < 0.2 { format!("{v:.3}") } else { format!("{v:.2}") })
            .label_style(("sans-serif", 13))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        // the x axis drawn here: the mesh's labels would be numbers
        c.draw_series(std::iter::once(PathElement::new(vec![(-0.5, 0.0), (m as f64 - 0.5, 0.0)], BLACK)))?;
        c.draw_series(bars.iter().enumerate().map(|(i, (_, q, chosen))| {
            let colour = if *chosen { CHOSEN } else { BAR };
            Rectangle::new([(i as f64 - 0.38, 0.0), (i as f64 + 0.38, *q)], colour.filled())
        }))?;
        let values = m <= 16;
        c.draw_series(bars.iter().enumerate().filter(|(_, b)| values || b.2).map(|(i, (_, q, chosen))| {
            let style = TextStyle::from(("sans-serif", 12).into_font())
                .pos(Pos::new(HPos::Center, VPos::Bottom))
                .color(if *chosen { &CHOSEN } else { &BLACK });
            Text::new(if *chosen { format!("{q:.3}") } else { format!("{q:.2}") }, (i as f64, *q), style)
        }))?;
        if m == 0 {
            let (x, y) = c.backend_coord(&(0.0, ymax / 2.0));
            root.draw(&Text::new(
                "no candidates",
                (x, y),
                TextStyle::from(("sans-serif", 15)).pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
        }
        for (i, label) in labels.iter().enumerate() {
            let (x, y) = c.backend_coord(&(i as f64, 0.0));
            let font = ("sans-serif", 13).into_font();
            let font = if bars[i].2 { font.style(FontStyle::Bold) } else { font };
            let style = if rotate {
                TextStyle::from(font).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Right, VPos::Center))
            } else {
                TextStyle::from(font).pos(Pos::new(HPos::Center, VPos::Top))
            };
            root.draw(&Text::new(label.clone(), (x, y + 6), style))?;
        }
        bottom.draw(&Text::new(foot.clone(), (12, 4), ("sans-serif", 12).into_font().color(&RGBColor(80, 80, 80))))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::dummy;
    use super::*;

    #[test]
    fn navigation_names_are_shortened() {
        assert_eq!(short("via p4 goal p26 | goal p24 path 1 (announced) | wait"), "p4>p26 | p24#1* | wait");
        assert_eq!(short("goal p24 path 0 wait 2"), "p24#0+2w");
        assert_eq!(short("pi3 (moveTo,idle)"), "pi3 (moveTo,idle)");
    }

    #[test]
    fn many_candidates_keep_the_largest_and_the_chosen() {
        let mut t = dummy();
        t.candidates = (0..30).map(|k| format!("pi{k}")).collect();
        t.q = (0..30).map(|k| k as f64).collect();
        t.chosen = "pi0".into();
        let (bars, total) = bars(&t);
        assert_eq!((bars.len(), total), (24, 30));
        assert_eq!(bars[0].0, "pi29");
        assert!(bars.iter().any(|b| b.0 == "pi0" && b.2));
        assert!(!bars.iter().any(|b| b.0 == "pi6"));
    }

    #[test]
    fn the_chart_names_the_decision() {
        let svg = chart("r1", 4, &dummy()).unwrap();
        assert!(svg.contains("r1 step 4 navigate: pi1 P=0.750"), "{svg}");
    }
}
