//! The progress line of `iibt sim` and `iibt run` on stderr, drawn only on
//! a terminal: the step the run is at and how many robots stand on a goal
//! (a run's length is not known before it ends, so there is no bar to
//! fill), finished with the last step when the run ends.

use iibt::scenario::{Scenario, TaskKind};
use indicatif::{ProgressBar, ProgressStyle};

/// A run's progress line.
pub struct Progress {
    bar: ProgressBar,
    name: String,
    robots: usize,
    goals: Vec<usize>,
    navigation: bool,
}

impl Progress {
    /// The line of a run of `scenario`, named `name`.
    pub fn new(scenario: &Scenario, name: String) -> Progress {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        let p = Progress {
            bar,
            name,
            robots: scenario.robots.len(),
            goals: scenario.goals.clone(),
            navigation: scenario.task == TaskKind::Navigation,
        };
        p.bar.set_message(format!("{}: step 0", p.name));
        p
    }

    /// After the world's step `step`, with every robot's cell.
    pub fn step(&mut self, step: u64, cells: impl IntoIterator<Item = usize>) {
        let line = if self.navigation {
            let on_goal = cells.into_iter().filter(|c| self.goals.contains(c)).count();
            format!("{}: step {step}, {on_goal}/{} robots on goals", self.name, self.robots)
        } else {
            format!("{}: step {step}", self.name)
        };
        self.bar.set_message(line);
    }

    /// Runs `f` (printing a line) with the progress line out of the way.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// The run ended: the line stays with its last step, and what is
    /// printed next starts on a line of its own (the summary goes to
    /// stdout, which does not know where stderr's cursor is).
    pub fn finish(&self) {
        self.bar.finish();
        if !self.bar.is_hidden() {
            eprintln!();
        }
    }
}
