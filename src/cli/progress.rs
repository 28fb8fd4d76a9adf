//! Progress bars on standard error, shown only once work has taken over a second
//! and only on a terminal (indicatif hides them otherwise).

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Bars in permille, one per named stage.
pub struct Progress {
    multi: MultiProgress,
    bars: Vec<(&'static str, ProgressBar)>,
    start: Instant,
    shown: AtomicBool,
}

const DELAY: Duration = Duration::from_secs(1);

impl Progress {
    /// One bar per stage, hidden until [`DELAY`] has passed.
    pub fn new(stages: &[&'static str]) -> Self {
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::hidden());
        let style = ProgressStyle::with_template(
            "{prefix:>10} [{bar:40}] {percent:>3}%  {elapsed_precise} (eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> ");
        let bars = stages
            .iter()
            .map(|&s| {
                let b = multi.add(ProgressBar::new(1000));
                b.set_style(style.clone());
                b.set_prefix(s);
                (s, b)
            })
            .collect();
        Progress {
            multi,
            bars,
            start: Instant::now(),
            shown: AtomicBool::new(false),
        }
    }

    /// Set the fraction done of `stage`.
    pub fn set(&self, stage: &str, fraction: f64) {
        if !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.multi.set_draw_target(ProgressDrawTarget::stderr());
        }
        if let Some((_, b)) = self.bars.iter().find(|(s, _)| *s == stage) {
            b.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        }
    }

    /// Remove the bars.
    pub fn finish(&self) {
        for (_, b) in &self.bars {
            b.finish_and_clear();
        }
        let _ = self.multi.clear();
    }
}
