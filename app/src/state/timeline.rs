//! The timeline: which step is shown, and playing through the steps at a speed.
//!
//! Steps are those of an episode, recorded or live. A live run grows while it plays: the cursor
//! waits at the newest step until the next arrives, and playing stops at the last step of a finished
//! run. `phase` in `[0, 1)` is how far the robot has gone along its move to the next step (for the
//! animation); it is 0 when paused.

/// Play state of the timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    pub step: usize,
    pub playing: bool,
    /// Steps per second.
    pub speed: f64,
    /// How far into the move to `step + 1`, in `[0, 1)`.
    pub phase: f64,
    /// Stop playing when this step is reached (scripted runs).
    pub stop_at: Option<usize>,
}

/// Playback speeds offered in the panel (steps per second).
pub const SPEEDS: [f64; 6] = [0.5, 1.0, 2.0, 4.0, 8.0, 30.0];

impl Default for Timeline {
    fn default() -> Self {
        Self {
            step: 0,
            playing: false,
            speed: 2.0,
            phase: 0.0,
            stop_at: None,
        }
    }
}

impl Timeline {
    /// Advances by `dt` seconds when playing. `available` is the number of steps there are now,
    /// `finished` whether no more will come. Returns whether `step` changed.
    pub fn tick(&mut self, dt: f64, available: usize, finished: bool) -> bool {
        if available == 0 {
            return false;
        }
        let last = available - 1;
        let before = self.step;
        if self.step > last {
            self.step = last;
        }
        if !self.playing {
            self.phase = 0.0;
            return self.step != before;
        }
        let stop = self.stop_at.map_or(last, |s| s.min(last));
        if self.stop_at.is_some_and(|s| self.step >= s) {
            self.stop();
            return self.step != before;
        }
        self.phase += dt.max(0.0) * self.speed.max(0.0);
        while self.phase >= 1.0 {
            if self.step < stop {
                self.step += 1;
                self.phase -= 1.0;
            } else {
                // At the newest step: wait for the next one, or stop at the end.
                self.phase = 0.0;
                if (finished && self.step >= last) || self.stop_at.is_some_and(|s| self.step >= s) {
                    self.stop();
                }
                break;
            }
        }
        if self.stop_at.is_some_and(|s| self.step >= s) {
            self.stop();
        }
        self.step != before
    }

    fn stop(&mut self) {
        self.playing = false;
        self.phase = 0.0;
        self.stop_at = None;
    }

    /// Jumps to `step` (clamped to `available`), pausing the move in between.
    pub fn seek(&mut self, step: usize, available: usize) {
        self.step = step.min(available.saturating_sub(1));
        self.phase = 0.0;
    }

    /// One step forward or back (`delta`), pausing.
    pub fn step_by(&mut self, delta: isize, available: usize) {
        self.playing = false;
        let s = (self.step as isize + delta).max(0) as usize;
        self.seek(s, available);
    }

    /// Play or pause; playing from the last step of a finished run starts again from 0.
    pub fn toggle(&mut self, available: usize, finished: bool) {
        if self.playing {
            self.stop();
        } else {
            if finished && available > 0 && self.step + 1 >= available {
                self.step = 0;
            }
            self.playing = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plays_at_its_speed_and_stops_at_the_end() {
        let mut t = Timeline {
            playing: true,
            speed: 2.0,
            ..Default::default()
        };
        assert!(!t.tick(0.25, 5, true));
        assert!((t.phase - 0.5).abs() < 1e-12);
        assert!(t.tick(0.25, 5, true));
        assert_eq!(t.step, 1);
        t.tick(10.0, 5, true);
        assert_eq!(t.step, 4);
        assert!(!t.playing);
    }

    #[test]
    fn a_live_run_waits_for_its_next_step() {
        let mut t = Timeline {
            playing: true,
            speed: 4.0,
            ..Default::default()
        };
        t.tick(1.0, 2, false);
        assert_eq!(t.step, 1);
        assert!(t.playing, "waits at the newest step");
        t.tick(0.3, 3, false);
        assert_eq!(t.step, 2);
    }

    #[test]
    fn stop_at_pauses_on_the_step() {
        let mut t = Timeline {
            playing: true,
            speed: 30.0,
            stop_at: Some(5),
            ..Default::default()
        };
        t.tick(10.0, 21, true);
        assert_eq!(t.step, 5);
        assert!(!t.playing);
    }

    #[test]
    fn seeking_and_stepping_clamp() {
        let mut t = Timeline::default();
        t.seek(50, 21);
        assert_eq!(t.step, 20);
        t.step_by(-100, 21);
        assert_eq!(t.step, 0);
        t.step_by(3, 21);
        assert_eq!(t.step, 3);
        t.seek(20, 21);
        t.toggle(21, true);
        assert!(t.playing);
        assert_eq!(t.step, 0, "play from the end starts over");
    }
}
