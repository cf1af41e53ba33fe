//! A one-line spinner on stderr that says what a single long extraction or
//! match is doing (loading, extracting, matching). It is drawn only when
//! stderr is a terminal, and cleared when the work ends, so piped output
//! and logs stay as they were.

use std::borrow::Cow;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// Redraw interval of the spinner.
const TICK: Duration = Duration::from_millis(120);

/// The spinner of one command.
pub struct Activity(ProgressBar);

impl Activity {
    /// Starts the spinner (hidden unless stderr is a terminal).
    pub fn start() -> Self {
        let bar = ProgressBar::new_spinner();
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.enable_steady_tick(TICK);
        Self(bar)
    }

    /// Says what is being done now.
    pub fn say(&self, what: impl Into<Cow<'static, str>>) {
        self.0.set_message(what);
    }
}

impl Drop for Activity {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}
