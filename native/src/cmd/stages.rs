//! Wall time by stage of one command (`detect --timings`): where a run's seconds went.

use std::time::Instant;

/// Laps of a stopwatch, each named for the stage that ended.
pub struct Stages {
    started: Instant,
    last: Instant,
    laps: Vec<(String, f64)>,
}

impl Stages {
    pub fn start() -> Self {
        let now = Instant::now();
        Self {
            started: now,
            last: now,
            laps: Vec::new(),
        }
    }

    /// Ends the stage `name` now.
    pub fn lap(&mut self, name: &str) {
        let now = Instant::now();
        self.laps
            .push((name.to_owned(), (now - self.last).as_secs_f64()));
        self.last = now;
    }

    /// Ends a stage made of parts timed elsewhere (their seconds, summing to at most the lap):
    /// the parts are listed, and whatever the lap holds beyond them as `name`.
    pub fn lap_parts(&mut self, name: &str, parts: &[(&str, f64)]) {
        let now = Instant::now();
        let total = (now - self.last).as_secs_f64();
        let inside: f64 = parts.iter().map(|p| p.1).sum();
        for (part, s) in parts {
            self.laps.push(((*part).to_owned(), *s));
        }
        self.laps.push((name.to_owned(), (total - inside).max(0.0)));
        self.last = now;
    }

    /// Seconds since the start.
    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// One line: each stage's seconds and share, then the total.
    pub fn line(&self) -> String {
        let total = self.started.elapsed().as_secs_f64();
        let parts: Vec<String> = self
            .laps
            .iter()
            .map(|(name, s)| format!("{name} {s:.3} ({:.0} %)", 100.0 * s / total.max(1e-12)))
            .collect();
        format!("timings (s): {}; total {total:.3}", parts.join(", "))
    }
}
