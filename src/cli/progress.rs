//! Progress bars on standard error, one per stage, created on first use and
//! shown only once work has taken over a second (and only on a terminal:
//! indicatif hides them otherwise).

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A set of bars keyed by stage name.
pub struct Progress {
    multi: MultiProgress,
    bars: Mutex<Vec<(String, ProgressBar)>>,
    start: Instant,
    shown: AtomicBool,
}

const DELAY: Duration = Duration::from_secs(1);
/// Resolution of fractional progress.
const STEPS: u64 = 1000;

impl Progress {
    /// No bars yet; hidden until [`DELAY`] has passed.
    pub fn new() -> Self {
        Progress {
            multi: MultiProgress::with_draw_target(ProgressDrawTarget::hidden()),
            bars: Mutex::new(Vec::new()),
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }

    fn bar(&self, stage: &str, len: u64) -> ProgressBar {
        if !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.multi.set_draw_target(ProgressDrawTarget::stderr());
        }
        let mut bars = self.bars.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, b)) = bars.iter().find(|(s, _)| s == stage) {
            return b.clone();
        }
        let b = self.multi.add(ProgressBar::new(len));
        b.set_style(
            ProgressStyle::with_template(
                "{prefix:>20} [{bar:36}] {pos:>5}/{len:<5} {elapsed_precise} (eta {eta})",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b.set_prefix(stage.to_string());
        bars.push((stage.to_string(), b.clone()));
        b
    }

    /// Set the fraction done of `stage`.
    pub fn set_fraction(&self, stage: &str, fraction: f64) {
        self.bar(stage, STEPS)
            .set_position((fraction.clamp(0.0, 1.0) * STEPS as f64) as u64);
    }

    /// Set `done` of `total` items of `stage`.
    pub fn set_count(&self, stage: &str, done: usize, total: usize) {
        let b = self.bar(stage, total as u64);
        b.set_length(total as u64);
        b.set_position(done as u64);
    }

    /// Remove the bars.
    pub fn finish(&self) {
        for (_, b) in self.bars.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            b.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}
