//! The bar `parse` draws on stderr once it has run for a second (scale issue, item 4): the
//! engine's phases and stages ([`scenegrammar::progress`]) as its message, a counted stage (the
//! DP's candidates) as a bar. Drawn only when stderr is a terminal and `-q` is not given,
//! so logs, pipes and batch workers never see it.

use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How long a command runs before its bar appears: a quick parse draws nothing.
const DELAY: Duration = Duration::from_secs(1);

/// A command's progress bar, the engine's progress sink while it lives; cleared when
/// dropped, so that an error or the summary line is printed on a clean line.
pub struct Progress {
    bar: Arc<Bar>,
    _installed: scenegrammar::progress::Installed,
}

struct Bar {
    bar: ProgressBar,
    /// The phase, and whether the bar is finished (then never shown again).
    state: Mutex<(String, bool)>,
}

impl Progress {
    /// A bar for this command, when stderr is a terminal and `-q` was not given.
    pub fn start() -> Option<Progress> {
        if crate::quiet() || !std::io::stderr().is_terminal() {
            return None;
        }
        let bar = Arc::new(Bar {
            bar: ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden()),
            state: Mutex::new((String::new(), false)),
        });
        let shown = Arc::clone(&bar);
        std::thread::spawn(move || {
            std::thread::sleep(DELAY);
            let state = shown.state.lock().unwrap_or_else(|e| e.into_inner());
            if !state.1 {
                shown.bar.set_draw_target(ProgressDrawTarget::stderr());
                shown.bar.enable_steady_tick(Duration::from_millis(120));
            }
        });
        let installed = scenegrammar::progress::install(Arc::clone(&bar) as Arc<dyn scenegrammar::progress::Sink>);
        Some(Progress { bar, _installed: installed })
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        let mut state = self.bar.state.lock().unwrap_or_else(|e| e.into_inner());
        state.1 = true;
        self.bar.bar.finish_and_clear();
    }
}

impl scenegrammar::progress::Sink for Bar {
    fn phase(&self, what: &str) {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        state.0 = what.to_owned();
        self.bar.set_message(what.to_owned());
        self.bar.set_style(style(false));
    }

    fn stage(&self, what: &str, steps: u64) {
        let state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        self.bar.set_message(if state.0.is_empty() { what.to_owned() } else { format!("{}: {what}", state.0) });
        self.bar.set_length(steps);
        self.bar.set_position(0);
        self.bar.set_style(style(steps > 0));
    }

    fn advance(&self, done: u64) {
        self.bar.set_position(done);
    }

    fn line(&self, text: &str) {
        self.bar.suspend(|| eprintln!("{text}"));
    }
}

/// A spinner and the message; with `counted`, a bar of the steps done.
fn style(counted: bool) -> ProgressStyle {
    let template = if counted { "{spinner} {elapsed:>4} {msg} [{bar:30}] {pos}/{len}" } else { "{spinner} {elapsed:>4} {msg}" };
    ProgressStyle::with_template(template).expect("a valid template").progress_chars("=> ")
}
