//! Frame times: a rolling window for the status line, and the benchmark's medians.

use web_time::Instant;

/// The last frame intervals.
#[derive(Debug)]
pub struct FrameClock {
    last: Option<Instant>,
    recent: std::collections::VecDeque<f64>,
}

/// Frames the status line's median is taken over.
const WINDOW: usize = 60;

impl Default for FrameClock {
    fn default() -> Self {
        Self {
            last: None,
            recent: std::collections::VecDeque::with_capacity(WINDOW),
        }
    }
}

impl FrameClock {
    /// Marks the start of a frame; returns the seconds since the previous one (0 for the first).
    pub fn tick(&mut self) -> f64 {
        let now = Instant::now();
        let dt = self.last.map_or(0.0, |l| (now - l).as_secs_f64());
        self.last = Some(now);
        if dt > 0.0 {
            if self.recent.len() == WINDOW {
                self.recent.pop_front();
            }
            self.recent.push_back(dt * 1e3);
        }
        dt
    }

    /// Forget the previous frame (after an idle wait, so the wait is not a frame time).
    pub fn idle(&mut self) {
        self.last = None;
    }

    /// The last frame time, ms.
    pub fn last_ms(&self) -> f64 {
        self.recent.back().copied().unwrap_or(0.0)
    }

    /// Median of the recent frame times, ms.
    pub fn median_ms(&self) -> f64 {
        let v: Vec<f64> = self.recent.iter().copied().collect();
        percentile(&v, 0.5)
    }
}

/// The `q`-quantile (nearest rank) of `values` (0 when empty).
pub fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

#[cfg(test)]
mod tests {
    use super::percentile;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.95), 95.0);
        assert_eq!(percentile(&[3.0], 0.95), 3.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }
}
