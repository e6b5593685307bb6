//! `iibt bench faults`: the daemons' state machines as a whole team in one
//! process (`iibt_swarm::team`) on a virtual clock, under seeded faults
//! (`Faults::drawn`: drops, delays, a partition, a robot killed and
//! restarted), and what went wrong: runs that did not succeed, and the
//! world's rejected actions by kind. Nothing here touches the network.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

use anyhow::Result;
use iibt_proto::messages::EventKind;
use iibt_swarm::team::{run, Faults};
use iibt_swarm::world::Timing;
use serde_json::json;

use crate::load::{load, setup_error, TreeKind};

/// One scenario's sweep.
struct Row {
    name: String,
    runs: u64,
    failed: Vec<u64>,
    rejected: BTreeMap<String, u64>,
    makespans: Vec<u64>,
}

/// Runs `seeds` seeded fault runs of every scenario and prints the table
/// (or one JSON object per scenario).
pub fn print(scenarios: &[PathBuf], seeds: u64, json: bool) -> Result<()> {
    let mut out = std::io::stdout().lock();
    if !json {
        writeln!(out, "seeded faults on the protocol's state machines, in process, seeds 1..={seeds}")?;
        writeln!(out, "| scenario | runs | succeeded | failed seeds | rejected actions by kind | mean makespan |")?;
        writeln!(out, "|---|---:|---:|---|---|---:|")?;
    }
    for path in scenarios {
        let loaded = load(Some(path), TreeKind::Iibt)?;
        let s = &loaded.scenario;
        let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
        let mut row =
            Row { name: s.name.clone(), runs: 0, failed: Vec::new(), rejected: BTreeMap::new(), makespans: Vec::new() };
        for seed in 1..=seeds {
            let faults = Faults::drawn(seed, &ids);
            let r = run(s, &loaded.forest, Timing::with_period(s.tick_ms), &faults, 600_000)
                .map_err(|e| setup_error(&loaded.name, e))?;
            row.runs += 1;
            let ok = r.finished.as_ref().is_some_and(|f| f.success) && r.violations == 0;
            if ok {
                row.makespans.extend(r.finished.map(|f| f.makespan));
            } else {
                row.failed.push(seed);
            }
            for e in &r.events {
                if let EventKind::Rejected { why, .. } = &e.kind {
                    *row.rejected.entry(why.clone()).or_default() += 1;
                }
            }
        }
        let mean = if row.makespans.is_empty() {
            0.0
        } else {
            row.makespans.iter().sum::<u64>() as f64 / row.makespans.len() as f64
        };
        let rejected: Vec<String> = row.rejected.iter().map(|(k, n)| format!("{k} {n}")).collect();
        if json {
            let v = json!({"scenario": row.name, "runs": row.runs, "failed_seeds": row.failed, "rejected": row.rejected, "mean_makespan": mean});
            writeln!(out, "{v}")?;
        } else {
            let failed: Vec<String> = row.failed.iter().map(u64::to_string).collect();
            writeln!(
                out,
                "| {} | {} | {} | {} | {} | {mean:.1} |",
                row.name,
                row.runs,
                row.runs - row.failed.len() as u64,
                if failed.is_empty() { "-".to_string() } else { failed.join(", ") },
                if rejected.is_empty() { "-".to_string() } else { rejected.join(", ") },
            )?;
        }
    }
    Ok(())
}
