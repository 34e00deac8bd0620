//! The point budget while the camera moves, sized from the measured frame times (Potree keeps a
//! fixed budget; on a CPU rasteriser the right count differs a hundredfold between machines, so it
//! is measured instead): after each moving frame the budget is scaled towards the count that would
//! have taken the target time, within `[MIN_MOVING_POINTS, max]`.

/// Points drawn at least while moving: enough for a shape to read with grown splats.
pub const MIN_MOVING_POINTS: u64 = 10_000;

/// The largest change of the budget after one frame (frame times are noisy).
const MAX_STEP: f64 = 2.0;

#[derive(Clone, Debug, PartialEq)]
pub struct MovingBudget {
    /// The most points a moving frame draws (`None`: no budget, draw everything).
    pub max: Option<u64>,
    /// The frame time to keep moving frames under, ms (`None`: the budget stays at `max`).
    pub target_ms: Option<f64>,
    /// The budget of the next moving frame.
    pub current: Option<u64>,
}

impl MovingBudget {
    pub fn new(max: Option<u64>, target_ms: Option<f64>) -> Self {
        Self {
            max,
            target_ms: target_ms.filter(|t| t.is_finite() && *t > 0.0),
            current: max,
        }
    }

    /// Takes the time of a moving frame that drew `drawn` of `total` points, and sizes the next.
    /// The cost is taken as proportional to the points (a fixed cost per frame only makes the
    /// step smaller than needed; the next frames finish the correction).
    pub fn observe(&mut self, frame_ms: f64, drawn: u64, total: u64) {
        let Some(target) = self.target_ms else {
            return;
        };
        if !(frame_ms.is_finite() && frame_ms > 0.0) || drawn == 0 {
            return;
        }
        let cap = self
            .max
            .unwrap_or(u64::MAX)
            .min(total.max(MIN_MOVING_POINTS));
        let ratio = (target / frame_ms).clamp(1.0 / MAX_STEP, MAX_STEP);
        let next = (drawn as f64 * ratio).round() as u64;
        self.current = Some(next.clamp(MIN_MOVING_POINTS.min(cap), cap));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A machine whose frame costs `fixed` ms plus `per_point` ms a point drawn.
    fn settle(b: &mut MovingBudget, total: u64, fixed: f64, per_point: f64) -> u64 {
        for _ in 0..40 {
            let drawn = b.current.unwrap_or(total).min(total);
            b.observe(fixed + per_point * drawn as f64, drawn, total);
        }
        b.current.unwrap_or(total)
    }

    #[test]
    fn a_slow_machine_settles_on_the_count_that_meets_the_target() {
        let mut b = MovingBudget::new(Some(300_000), Some(50.0));
        // 20 ms fixed, 1 µs a point: 30,000 points make 50 ms.
        let n = settle(&mut b, 1_000_000, 20.0, 1e-3);
        assert!((n as f64 - 30_000.0).abs() < 300.0, "{n}");
    }

    #[test]
    fn a_fast_machine_keeps_the_maximum_and_a_slow_one_the_minimum() {
        let mut fast = MovingBudget::new(Some(300_000), Some(50.0));
        assert_eq!(settle(&mut fast, 1_000_000, 2.0, 1e-5), 300_000);
        let mut slow = MovingBudget::new(Some(300_000), Some(50.0));
        assert_eq!(settle(&mut slow, 1_000_000, 80.0, 1e-3), MIN_MOVING_POINTS);
    }

    #[test]
    fn one_noisy_frame_at_most_halves_or_doubles_it() {
        let mut b = MovingBudget::new(Some(300_000), Some(50.0));
        b.observe(5000.0, 300_000, 1_000_000);
        assert_eq!(b.current, Some(150_000));
        b.observe(1.0, 150_000, 1_000_000);
        assert_eq!(b.current, Some(300_000));
    }

    #[test]
    fn without_a_target_or_a_measurement_it_stays() {
        let mut b = MovingBudget::new(Some(300_000), None);
        b.observe(500.0, 300_000, 1_000_000);
        assert_eq!(b.current, Some(300_000));
        let mut b = MovingBudget::new(Some(300_000), Some(50.0));
        b.observe(f64::NAN, 300_000, 1_000_000);
        b.observe(0.0, 300_000, 1_000_000);
        b.observe(100.0, 0, 1_000_000);
        assert_eq!(b.current, Some(300_000));
    }

    #[test]
    fn no_maximum_means_every_point_until_a_frame_is_slow() {
        let mut b = MovingBudget::new(None, Some(50.0));
        assert_eq!(b.current, None);
        b.observe(200.0, 1_000_000, 1_000_000);
        assert_eq!(b.current, Some(500_000));
    }
}
