//! Progress of a long parse (`scenegrammar::progress`, scale issue item 4): an installed
//! sink hears each phase and stage of a parse, the DP's candidates counted to the end, and
//! the lines printed meanwhile; nothing once it is uninstalled. (Its own process: the sink
//! is process-wide.)

mod common;

use std::sync::{Arc, Mutex};

use scenegrammar::grammar::LearnOptions;
use scenegrammar::job::{run_with, GrammarSource, ParseJob};
use scenegrammar::progress::{self, Sink};

/// Every report, in order: (what, steps) for a phase or stage, ("", done) for an advance.
#[derive(Default)]
struct Recorder(Mutex<Vec<(String, u64)>>);

impl Sink for Recorder {
    fn phase(&self, what: &str) {
        self.0.lock().unwrap().push((format!("phase {what}"), 0));
    }
    fn stage(&self, what: &str, steps: u64) {
        self.0.lock().unwrap().push((what.to_owned(), steps));
    }
    fn advance(&self, done: u64) {
        self.0.lock().unwrap().push((String::new(), done));
    }
    fn line(&self, text: &str) {
        self.0.lock().unwrap().push((format!("line {text}"), 0));
    }
}

#[test]
fn a_parse_reports_its_stages_and_counts_the_candidates_to_the_end() {
    let g = scenegrammar::job::train(&common::training_set(43), None, false, &LearnOptions::default(), false).unwrap();
    let scene = common::hidden(common::room(9, 12));
    let job = ParseJob { grammar: GrammarSource::SceneType("room".into()), ..ParseJob::default() };
    let recorder = Arc::new(Recorder::default());
    let installed = progress::install(recorder.clone());
    run_with(&job, vec![g.clone()], &scene).unwrap();
    // A warning printed meanwhile goes through the sink, which keeps it off its bar.
    progress::eprint_line("warning: a.usda: a mesh without points was skipped");
    drop(installed);
    let events = recorder.0.lock().unwrap().clone();
    let names: Vec<&str> = events.iter().map(|e| e.0.as_str()).filter(|n| !n.is_empty()).collect();
    assert_eq!(names.first(), Some(&"phase parsing"), "{names:?}");
    let grouping = names.iter().position(|n| *n == "grouping candidates").expect("the DP's stage");
    assert!(names[..grouping].contains(&"proposing candidate groups"), "{names:?}");
    assert_eq!(names.last(), Some(&"line warning: a.usda: a mesh without points was skipped"), "{names:?}");
    assert_eq!(names[names.len() - 2], "confidence", "{names:?}");
    // Within each counted stage, the count only grows and ends at the stage's steps.
    let mut checked = 0;
    for (i, (name, steps)) in events.iter().enumerate() {
        if name != "grouping candidates" {
            continue;
        }
        let counts: Vec<u64> = events[i + 1..].iter().take_while(|e| e.0.is_empty()).map(|e| e.1).collect();
        assert!(*steps > 0 && counts.windows(2).all(|w| w[0] <= w[1]), "{counts:?}");
        assert_eq!(counts.last(), Some(steps), "the stage ends counted to the end");
        checked += 1;
    }
    assert!(checked >= 1);
    // Uninstalled: a second parse reports nothing.
    run_with(&job, vec![g], &scene).unwrap();
    assert_eq!(recorder.0.lock().unwrap().len(), events.len());
}
