//! `index.html`: one self-contained page (inline style, relative links).

use std::fmt::Write as _;

use iibt::scenario::Scenario;
use iibt_swarm::sim::SimResult;

use super::outcome_name;

/// `text` safe inside HTML elements and quoted attributes.
pub(super) fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;color:#222;max-width:1400px}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left;\
vertical-align:top}th{background:#f3f3f3}.ok{color:#2c7a2c;font-weight:bold}.fail{color:#c62828;font-weight:bold}\
.path{font-family:monospace;max-width:900px;word-wrap:break-word}figure{display:inline-block;margin:0 1em 1em 0}\
figcaption{font-size:small;color:#555}img{max-width:100%;border:1px solid #eee}";

/// The page; `q_names[k]` is the chart of `r.traces[k]`.
pub(super) fn page(scenario: &Scenario, r: &SimResult, q_names: &[String]) -> String {
    let mut h = String::new();
    let e = escape;
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} report</title><style>{STYLE}</style>\
         </head><body>\n<h1>{}</h1>\n<p>{}</p>\n",
        e(&scenario.name),
        e(&scenario.name),
        e(&scenario.description)
    );
    let (class, verdict) = if r.success { ("ok", "success") } else { ("fail", "FAILED") };
    let _ = write!(
        h,
        "<h2>Summary</h2>\n<table><tr><th>result</th><td class=\"{class}\">{verdict}</td></tr>\
         <tr><th>seed</th><td>{}</td></tr><tr><th>makespan</th><td>{} steps</td></tr>\
         <tr><th>violations</th><td>{}</td></tr><tr><th>decisions</th><td>{}</td></tr>\
         <tr><th>replans</th><td>{}</td></tr><tr><th>messages</th><td>{}</td></tr></table>\n",
        scenario.seed,
        r.makespan,
        r.violations,
        r.decisions.len(),
        r.replans(),
        r.messages
    );
    let why = iibt_swarm::why::failed(scenario, r);
    if !why.is_empty() {
        h.push_str("<h2>Why it failed</h2>\n<ul>\n");
        for line in &why {
            let _ = writeln!(h, "<li>{}</li>", e(line));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("<h2>Robots</h2>\n<table><tr><th>robot</th><th>goal</th><th>steps</th><th>path</th></tr>\n");
    for (i, id) in r.robots.iter().enumerate() {
        let goal = r.goals.get(i).copied().flatten().map_or("none".to_string(), |g| scenario.map.name(g));
        let path = r.paths.get(i).map(Vec::as_slice).unwrap_or_default();
        let cells: Vec<String> = path.iter().map(|&c| scenario.map.name(c)).collect();
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{goal}</td><td>{}</td><td class=\"path\">{}</td></tr>",
            e(id),
            path.len().saturating_sub(1),
            cells.join(" ")
        );
    }
    h.push_str("</table>\n<h2>Trajectory</h2>\n<img src=\"trajectory.svg\" alt=\"the map with every robot's path\">\n");
    h.push_str("<h2>Battery</h2>\n<img src=\"battery.svg\" alt=\"battery level per step\">\n");
    if !r.log.is_empty() || !r.events.is_empty() {
        h.push_str("<h2>Events and log</h2>\n<ul>\n");
        for (step, ev) in &r.events {
            let _ = writeln!(h, "<li>step {step}: {}</li>", e(&ev.describe(&r.robots, &scenario.map)));
        }
        for line in &r.log {
            let _ = writeln!(h, "<li>{}</li>", e(line));
        }
        h.push_str("</ul>\n");
    }
    let _ = writeln!(
        h,
        "<h2>Decisions</h2>\n<p>Q(&pi;) of every decision, the chosen policy in red; all traces in \
         <a href=\"trace.jsonl\">trace.jsonl</a>.</p>"
    );
    let mut order: Vec<usize> = (0..r.traces.len()).collect();
    order.sort_by_key(|&k| r.traces[k].1);
    let mut current = None;
    for k in order {
        let (robot, step, t) = &r.traces[k];
        if current != Some(*step) {
            if current.is_some() {
                h.push_str("</section>\n");
            }
            let _ = writeln!(h, "<section><h3>step {step}</h3>");
            current = Some(*step);
        }
        let caption = format!("{robot}: {} {}, {}", t.task, t.chosen, outcome_name(t.outcome));
        let _ = writeln!(
            h,
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            e(q_names.get(k).map_or("", String::as_str)),
            e(&format!("Q of {robot} at step {step}")),
            e(&caption)
        );
    }
    if current.is_some() {
        h.push_str("</section>\n");
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_covers_markup_and_quotes() {
        assert_eq!(escape("<a href=\"x\">'&'</a>"), "&lt;a href=&quot;x&quot;&gt;&#39;&amp;&#39;&lt;/a&gt;");
    }
}
