//! The in-process simulator behind `iibt sim`: a scenario's world and
//! robots in one process, as the world's and the robots' state machines
//! ([`crate::world::Driver`], [`crate::robot::Driver`]) over the in-memory
//! bus of [`crate::team`] on a virtual clock. The step order is the one
//! the daemons follow over Zenoh (docs/ARCHITECTURE.md), so a scenario ends
//! the same way under both; a run is deterministic for the scenario's seed.
//!
//! [`Record`] gathers what a run publishes (steps, events, the robots'
//! summaries) into a [`SimResult`]: here from the machines directly, in
//! `iibt run` from what the daemons publish.

use std::collections::BTreeMap;

use iibt::bt::Forest;
use iibt::node::{DecisionTrace, Meaning};
use iibt::robot::{Extensions, SetupError};
use iibt::scenario::{Scenario, TaskKind};
use iibt::world::WorldEvent;
use iibt_proto::messages as wire;

use crate::robot::DEFAULT_PEER_TIMEOUT_MS;
use crate::team::{self, Faults, Observer, Partition};
use crate::wire::{decision_in, event_in};
use crate::world::Timing;

/// One decision of one robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Decision {
    /// The robot.
    pub robot: String,
    /// The step.
    pub step: u64,
    /// The IIBT node's task.
    pub node: String,
    /// The chosen policy.
    pub policy: String,
    /// Its probability.
    pub p: f64,
    /// What the robot's own part of it is for.
    pub own: Meaning,
}

/// Entries of C and L (other than 0) the traces of a run keep at most
/// (about 128 MB): a robot on a map of 38,756 places prefers a pull
/// towards its goals on every place, 155,024 entries a decision, and ten
/// robots' 113 steps held 3 GB of them.
pub const TRACE_PREFERENCES: usize = 1 << 23;

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Every tree ended in SUCCESS, the task is done (navigation: the
    /// robots on different goals; manipulation: the first object on the
    /// second) and the world counted no violation.
    pub success: bool,
    /// Steps until the last tree finished (or the steps run).
    pub makespan: u64,
    /// Rejected actions.
    pub violations: u64,
    /// Robot ids, scenario order.
    pub robots: Vec<String>,
    /// Each robot's cell per step, start included.
    pub paths: Vec<Vec<usize>>,
    /// Each robot's battery level per step, start included.
    pub batteries: Vec<Vec<f64>>,
    /// The goal each robot ended on, if any.
    pub goals: Vec<Option<usize>>,
    /// Every decision, by step then robot.
    pub decisions: Vec<Decision>,
    /// The traces of every decision, with the robot and step; past
    /// [`TRACE_PREFERENCES`] entries of C and L kept, the later traces
    /// without them.
    pub traces: Vec<(String, u64, DecisionTrace)>,
    /// How many traces were kept without their C and L.
    pub traces_without_c: usize,
    /// Peers' intentions delivered.
    pub messages: u64,
    /// Robot ticks (one per robot per step until its tree is done).
    pub ticks: u64,
    /// What the world did, with the step (events applied, actions rejected,
    /// batteries low, waypoints reached).
    pub events: Vec<(u64, WorldEvent)>,
    /// The same events as the world describes them.
    pub event_texts: Vec<(u64, String)>,
    /// Why nodes failed.
    pub log: Vec<String>,
    /// Per robot, the last step it reported and whether its tree was done
    /// then.
    pub reports: Vec<(u64, bool)>,
    /// Per robot, the goal its last announced policy headed for (its
    /// claim), if it named one.
    pub heading: Vec<Option<usize>>,
}

/// What a run published, gathered: the world's steps and events, the
/// robots' summaries of their ticks.
pub struct Record {
    ids: Vec<String>,
    cells: usize,
    tick_ms: u64,
    starts: Vec<(usize, f64)>,
    goals: Vec<usize>,
    /// The task ends with every robot on a goal of its own.
    navigation: bool,
    max_steps: u64,
    steps: BTreeMap<u64, wire::Step>,
    events: Vec<(u64, WorldEvent)>,
    texts: Vec<(u64, String)>,
    decisions: Vec<Decision>,
    traces: Vec<(String, u64, DecisionTrace)>,
    /// Entries of C and L the traces hold, and the traces kept without.
    preferences: usize,
    without_c: usize,
    /// (step, robot, line).
    log: Vec<(u64, String, String)>,
    delivered: u64,
    ticks: u64,
    done: BTreeMap<String, bool>,
    /// Each robot's last summary's tick: a summary sent again (to a peer
    /// that rejoined) is not a new tick.
    last: BTreeMap<String, u64>,
    /// Each robot's claimed goal, as its last summary said.
    heading: BTreeMap<String, usize>,
    finished: Option<wire::Finished>,
}

impl SimResult {
    /// The step from which every robot stays on the cell it ends on: the
    /// makespan as multi-robot path finding counts it (the last arrival),
    /// which `makespan` passes by the steps the trees take to be sure the
    /// team is home (a robot stops once it estimates every robot on a
    /// different goal, through its noisy sensors).
    pub fn arrival(&self) -> u64 {
        self.paths.iter().map(|p| arrived(p)).max().unwrap_or(0) as u64
    }

    /// How many times a robot's decision changed its own goal (its own
    /// part of the chosen policy, typed): the summary's replans.
    pub fn replans(&self) -> usize {
        let mut last: BTreeMap<&str, usize> = BTreeMap::new();
        let mut n = 0;
        for d in &self.decisions {
            if let Some(g) = d.own.goal() {
                if last.get(d.robot.as_str()).is_some_and(|prev| *prev != g) {
                    n += 1;
                }
                last.insert(&d.robot, g);
            }
        }
        n
    }
}

/// The step from which a robot whose cells per step are `path` stands on
/// its last cell.
pub(crate) fn arrived(path: &[usize]) -> usize {
    let last = path.last().copied();
    path.iter().rposition(|&c| Some(c) != last).map_or(0, |t| t + 1)
}

impl Record {
    /// Nothing heard yet of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Record {
        Record {
            ids: scenario.robots.iter().map(|r| r.id.clone()).collect(),
            cells: scenario.map.cells(),
            tick_ms: scenario.tick_ms,
            starts: scenario.robots.iter().map(|r| (r.start, r.battery.level)).collect(),
            goals: scenario.goals.clone(),
            navigation: matches!(scenario.task, TaskKind::Navigation),
            max_steps: scenario.max_steps,
            steps: BTreeMap::new(),
            events: Vec::new(),
            texts: Vec::new(),
            decisions: Vec::new(),
            traces: Vec::new(),
            preferences: 0,
            without_c: 0,
            log: Vec::new(),
            delivered: 0,
            ticks: 0,
            done: BTreeMap::new(),
            last: BTreeMap::new(),
            heading: BTreeMap::new(),
            finished: None,
        }
    }

    /// Whether the world has published a step yet.
    pub fn has_steps(&self) -> bool {
        !self.steps.is_empty()
    }

    /// Whether the end a step says agrees with what was heard so far
    /// ([`crate::end::by_record`]): a step that ends nothing does; why not,
    /// in words. Take the step ([`Record::step`]) only once it does.
    pub fn check_end(&self, s: &wire::Step) -> Result<(), String> {
        let not_done =
            self.ids.iter().filter(|id| self.done.get(*id) != Some(&true)).map(String::as_str).collect::<Vec<_>>();
        let heard = crate::end::Heard {
            limit: self.max_steps,
            last: self.steps.values().next_back(),
            not_done,
            goals: self.navigation.then_some(self.goals.as_slice()),
        };
        crate::end::by_record(s, &heard)
    }

    /// A step the world published; the end of the run when it says so.
    pub fn step(&mut self, s: &wire::Step) {
        if let Some(f) = &s.finished {
            self.finished = Some(f.clone());
        }
        self.steps.insert(s.tick, s.clone());
    }

    /// An event the world published.
    pub fn event(&mut self, e: &wire::WorldEvent) {
        if let Ok(Some(core)) = event_in(e, &self.ids, self.cells) {
            self.events.push((e.tick, core));
        }
        self.texts.push((e.tick, e.text.clone()));
    }

    /// A robot's summary of a tick, with the full traces of its decisions
    /// when they are at hand (in process); without them the summary's
    /// (the top candidates) stand in.
    pub fn summary(&mut self, s: &wire::Summary, traces: Vec<DecisionTrace>) {
        self.delivered += s.heard;
        if self.done.get(&s.robot).copied().unwrap_or(false) || self.last.get(&s.robot) == Some(&s.tick) {
            return;
        }
        self.last.insert(s.robot.clone(), s.tick);
        self.ticks += 1;
        let mut full = traces.into_iter();
        for d in &s.decisions {
            let mut t =
                full.next().unwrap_or_else(|| decision_in(d, s.tick.saturating_mul(self.tick_ms), self.cells.max(2)));
            let entries: usize = t.c.iter().chain(&t.l).map(|v| v.entries.len()).sum();
            if self.preferences + entries > TRACE_PREFERENCES {
                t.c.clear();
                t.l.clear();
                self.without_c += 1;
            } else {
                self.preferences += entries;
            }
            let own = t.own.clone();
            self.traces.push((s.robot.clone(), s.tick, t));
            self.decisions.push(Decision {
                robot: s.robot.clone(),
                step: s.tick,
                node: d.node.clone(),
                policy: d.policy.clone(),
                p: d.p,
                own,
            });
        }
        self.log.extend(s.log.iter().map(|m| (s.tick, s.robot.clone(), m.clone())));
        if let Some(g) = s.goal.filter(|&g| (g as usize) < self.cells) {
            self.heading.insert(s.robot.clone(), g as usize);
        }
        self.done.insert(s.robot.clone(), s.status == wire::NodeStatus::Success);
    }

    /// The run as `iibt sim` reports one.
    pub fn result(mut self) -> SimResult {
        let mut paths: Vec<Vec<usize>> = self.starts.iter().map(|(c, _)| vec![*c]).collect();
        let mut batteries: Vec<Vec<f64>> = self.starts.iter().map(|(_, b)| vec![*b]).collect();
        for step in self.steps.values() {
            // the step that only ends the run moves nobody
            if paths.first().is_some_and(|p| p.len() as u64 > step.tick) {
                continue;
            }
            for (i, id) in self.ids.iter().enumerate() {
                if let Some((_, c, b)) = step.robots.iter().find(|(r, _, _)| r == id) {
                    paths[i].push(*c as usize);
                    batteries[i].push(*b);
                }
            }
        }
        let goals = paths.iter().map(|p| p.last().copied().filter(|c| self.goals.contains(c))).collect();
        self.decisions.sort_by(|a, b| a.step.cmp(&b.step).then(a.robot.cmp(&b.robot)));
        self.traces.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(&b.0)));
        // by step, then robot, as in-process and over the network alike
        self.log.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
        let log = self.log.into_iter().map(|(t, r, m)| format!("{r} step {t}: {m}")).collect();
        let reports = self
            .ids
            .iter()
            .map(|id| (self.last.get(id).copied().unwrap_or(0), self.done.get(id).copied().unwrap_or(false)))
            .collect();
        let heading = self.ids.iter().map(|id| self.heading.get(id).copied()).collect();
        let last = self.steps.values().next_back();
        let finished = self.finished.unwrap_or(wire::Finished { success: false, makespan: last.map_or(0, |s| s.tick) });
        SimResult {
            success: finished.success,
            makespan: finished.makespan,
            violations: last.map_or(0, |s| s.violations),
            robots: self.ids,
            paths,
            batteries,
            goals,
            decisions: self.decisions,
            traces: self.traces,
            traces_without_c: self.without_c,
            messages: self.delivered,
            ticks: self.ticks,
            events: self.events,
            event_texts: self.texts,
            log,
            reports,
            heading,
        }
    }
}

/// The scenario's `[bus]` as the in-memory bus's faults between robots:
/// each intention or summary lost with probability `drop`, delayed by
/// `delay_steps` periods, and cut between the groups of a partition over
/// its steps. The world's links stay whole, as before.
pub fn faults(s: &Scenario) -> Faults {
    let delay = s.bus.delay_steps.saturating_mul(s.tick_ms);
    let ids: Vec<String> = s.robots.iter().map(|r| r.id.clone()).collect();
    Faults {
        seed: s.seed ^ 0x6275_735f_7365_6564,
        drop: s.bus.drop,
        delay_ms: (delay, delay),
        partitions: s
            .bus
            .partitions
            .iter()
            .map(|(from, until, groups)| Partition {
                from_ms: from.saturating_mul(s.tick_ms),
                until_ms: until.saturating_mul(s.tick_ms),
                groups: groups.iter().map(|g| g.iter().filter_map(|&i| ids.get(i).cloned()).collect()).collect(),
            })
            .collect(),
        ..Faults::default()
    }
}

/// Runs `scenario` with the tree of `forest` on every robot until the
/// world ends the run (every tree done, or the scenario's step limit).
pub fn run(scenario: &Scenario, forest: &Forest) -> Result<SimResult, SetupError> {
    run_with(scenario, forest, &Extensions::default(), &mut |_| {})
}

/// Like [`run`], the robots built with the user's leaves, predicates and
/// task models (`ext`), calling `on_step` with every step the world
/// publishes (for a progress line).
pub fn run_with(
    scenario: &Scenario,
    forest: &Forest,
    ext: &Extensions,
    on_step: &mut dyn FnMut(&wire::Step),
) -> Result<SimResult, SetupError> {
    struct Gather<'a> {
        record: Record,
        on_step: &'a mut dyn FnMut(&wire::Step),
    }
    impl Observer for Gather<'_> {
        fn step(&mut self, s: &wire::Step) {
            (self.on_step)(s);
            self.record.step(s);
        }
        fn event(&mut self, e: &wire::WorldEvent) {
            self.record.event(e);
        }
        fn summary(&mut self, s: &wire::Summary, traces: Vec<DecisionTrace>) {
            self.record.summary(s, traces);
        }
    }
    let faults = faults(scenario);
    let timing = Timing::with_period(scenario.tick_ms);
    // the world ends the run by its step limit; this bound on the virtual
    // clock (every step waiting out every timeout) only stops a run that
    // could not end
    let worst_step = timing.period_ms
        + timing.action_timeout_ms
        + timing.resend_ms
        + 2 * DEFAULT_PEER_TIMEOUT_MS
        + faults.delay_ms.1;
    let limit = scenario.max_steps.saturating_add(2).saturating_mul(worst_step);
    let mut gather = Gather { record: Record::new(scenario), on_step };
    team::run_observed(scenario, forest, ext, timing, &faults, limit, &mut gather)?;
    Ok(gather.record.result())
}
