//! Batch planning, job keys, resume and the report, without running a conversion.

use std::path::{Path, PathBuf};

use scenegrammar::batch::plan::{self, parse_items};
use scenegrammar::batch::report::{latest_records, ReportWriter};
use scenegrammar::batch::{hash_file, Action, BatchOptions, FileRecord, OutputFormat, Status};
use scenegrammar::job::{GrammarSource, Method};

fn options(out: &Path) -> BatchOptions {
    BatchOptions {
        out_dir: out.to_path_buf(),
        format: OutputFormat::Usda,
        grammar: GrammarSource::SceneType("bedroom".into()),
        method: Method::Hierarchical,
        include: vec![],
        exclude: vec![],
        max_input_bytes: 1 << 20,
        report: None,
        items: None,
        self_contained: false,
        min_confidence: None,
        max_attempts: 3,
    }
}

fn tree() -> (tempfile::TempDir, PathBuf) {
    let d = tempfile::tempdir().unwrap();
    let inp = d.path().join("in");
    for f in ["a/x.usda", "a/y.usdc", "b/z.usd", "b/notes.txt", ".hidden/h.usda"] {
        let p = inp.join(f);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, format!("content of {f}")).unwrap();
    }
    (d, inp)
}

fn done_record(item: &scenegrammar::batch::Item, output_text: &str) -> FileRecord {
    std::fs::create_dir_all(item.output.parent().unwrap()).unwrap();
    std::fs::write(&item.output, output_text).unwrap();
    let (sha, bytes) = hash_file(&item.output).unwrap();
    FileRecord {
        scene_type: Some("bedroom".into()),
        leaves: Some(3),
        labels: Some(vec!["bed".into()]),
        energy: Some(-1.0),
        output_bytes: Some(bytes),
        output_sha256: Some(sha),
        ..item.empty_record("local", Status::Done, 0.1, Some(1))
    }
}

#[test]
fn folders_are_searched_recursively_and_outputs_mirror_relative_paths() {
    let (d, inp) = tree();
    let out = d.path().join("out");
    let mut o = options(&out);
    o.format = OutputFormat::Usdc;
    let p = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    let rels: Vec<&str> = p.items.iter().map(|i| i.rel.as_str()).collect();
    assert_eq!(rels, ["a/x.usda", "a/y.usdc", "b/z.usd"], "USD files only, sorted, hidden folders skipped");
    assert_eq!(p.items[0].output, out.join("a/x.usdc"));
    assert!(p.items.iter().all(|i| i.action == Action::Convert && i.key.len() == 32));
}

#[test]
fn include_exclude_and_items_select_files() {
    let (d, inp) = tree();
    let mut o = options(&d.path().join("out"));
    o.include = vec!["a/**".into()];
    o.exclude = vec!["*.usdc".into()];
    let p = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    assert_eq!(p.items.iter().map(|i| i.rel.as_str()).collect::<Vec<_>>(), ["a/x.usda"]);
    let mut o = options(&d.path().join("out"));
    o.items = Some(parse_items("2-3").unwrap());
    let p = plan::plan(&[inp], &o).unwrap();
    assert_eq!(p.items.iter().map(|i| i.index).collect::<Vec<_>>(), [2, 3]);
    assert!(parse_items("0-2").is_err() && parse_items("3-1").is_err());
}

#[test]
fn a_selection_of_nothing_is_an_error_not_an_empty_batch() {
    let (d, inp) = tree();
    let err = |o: &BatchOptions| plan::plan(std::slice::from_ref(&inp), o).unwrap_err().to_string();
    // Three files are found (not the hidden one): positions past the end select nothing.
    let mut o = options(&d.path().join("out"));
    o.items = Some(parse_items("4-9").unwrap());
    assert_eq!(err(&o), "--items selects none of the 3 files found (positions 1-3)");
    // A chunk that runs past the end keeps what is there.
    o.items = Some(parse_items("3-9").unwrap());
    assert_eq!(plan::plan(std::slice::from_ref(&inp), &o).unwrap().items.len(), 1);
    // An include that matches nothing, and character classes, which no pattern supports.
    let mut o = options(&d.path().join("out"));
    o.include = vec!["a/**".into(), "c/*".into()];
    assert_eq!(err(&o), "--include \"c/*\" matches none of the 3 files found");
    o.include = vec!["a/[xy].usda".into()];
    assert!(err(&o).contains("not `[...]`"), "{}", err(&o));
    let mut o = options(&d.path().join("out"));
    o.exclude = vec!["{a,b}/*".into()];
    assert!(err(&o).contains("not `[...]` or `{...}`"), "{}", err(&o));
}

#[test]
fn two_inputs_with_one_output_are_refused() {
    let (d, inp) = tree();
    let mut o = options(&d.path().join("out"));
    o.format = OutputFormat::Usda;
    std::fs::write(inp.join("a/x.usdc"), "another").unwrap();
    let e = plan::plan(&[inp], &o).unwrap_err().to_string();
    assert!(e.contains("x.usda") && e.contains("x.usdc") && e.contains("would both be converted"), "{e}");
}

#[test]
fn an_output_folder_that_is_the_input_folder_is_refused_before_any_work() {
    // Regression: `batch DIR --out DIR` removed its inputs on the failure path.
    let (_d, inp) = tree();
    let e = plan::plan(std::slice::from_ref(&inp), &options(&inp)).unwrap_err().to_string();
    assert!(e.contains("refusing to write the output over the input") && e.contains("x.usda"), "{e}");
}

#[test]
fn only_an_output_this_batch_wrote_is_stale() {
    let (d, inp) = tree();
    let out = d.path().join("out");
    let o = options(&out);
    let p = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    let record = done_record(&p.items[0], "written by the batch");
    let mut report = ReportWriter::open(&o.report_path()).unwrap();
    report.append(&record).unwrap();
    std::fs::create_dir_all(p.items[2].output.parent().unwrap()).unwrap();
    std::fs::write(&p.items[2].output, "the user's own file").unwrap();
    drop(report);
    let p = plan::plan(&[inp], &o).unwrap();
    assert!(p.items[0].stale_output, "recorded by this batch with this hash");
    assert!(!p.items[2].stale_output, "never recorded: not ours to remove");
    std::fs::write(&p.items[0].output, "changed by hand since").unwrap();
    let p = plan::plan(&[d.path().join("in")], &o).unwrap();
    assert!(!p.items[0].stale_output, "a different file now: not ours to remove");
}

#[test]
fn a_text_manifest_lists_files_relative_to_itself() {
    let (d, inp) = tree();
    let m = inp.join("list.txt");
    std::fs::write(&m, "# chunk\nb/z.usd\n\na/x.usda\n").unwrap();
    let p = plan::plan(std::slice::from_ref(&m), &options(&d.path().join("out"))).unwrap();
    assert_eq!(p.items.iter().map(|i| i.rel.as_str()).collect::<Vec<_>>(), ["b/z.usd", "a/x.usda"]);
    std::fs::write(&m, "missing.usda\n").unwrap();
    let e = plan::plan(&[m], &options(&d.path().join("out"))).unwrap_err().to_string();
    assert!(e.contains("list.txt") && e.contains("line 1"), "{e}");
}

#[test]
fn files_over_the_size_limit_are_rejected_unopened() {
    let (d, inp) = tree();
    let mut o = options(&d.path().join("out"));
    o.max_input_bytes = 5;
    let p = plan::plan(&[inp.join("a/x.usda")], &o).unwrap();
    assert!(matches!(&p.items[0].action, Action::Reject(why) if why.contains("size limit")));
}

#[test]
fn keys_change_with_the_input_bytes_and_the_options() {
    let (d, inp) = tree();
    let out = d.path().join("out");
    let key = |o: &BatchOptions| plan::plan(&[inp.join("a/x.usda")], o).unwrap().items[0].key.clone();
    let k0 = key(&options(&out));
    assert_eq!(k0, key(&options(&out)), "stable");
    let mut o = options(&out);
    o.method = Method::ShapeOnly;
    assert_ne!(k0, key(&o));
    let mut o = options(&out);
    o.grammar = GrammarSource::SceneType("library".into());
    assert_ne!(k0, key(&o));
    let mut o = options(&out);
    o.self_contained = true;
    assert_ne!(k0, key(&o), "a self-contained output is another output");
    let mut o = options(&out);
    o.min_confidence = Some(0.5);
    let k5 = key(&o);
    assert_ne!(k0, k5, "unsure nodes written unknown: another output");
    o.min_confidence = Some(0.6);
    assert_ne!(k5, key(&o));
    std::fs::write(inp.join("a/x.usda"), "changed").unwrap();
    assert_ne!(k0, key(&options(&out)));
}

#[test]
fn resume_skips_only_done_records_whose_output_is_intact() {
    let (d, inp) = tree();
    let out = d.path().join("out");
    let o = options(&out);
    std::fs::create_dir_all(&out).unwrap();
    let p = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    let mut w = ReportWriter::open(&o.report_path()).unwrap();
    for it in &p.items {
        w.append(&done_record(it, "labeled")).unwrap();
    }
    drop(w);
    // A torn last line (kill -9 mid-write) is ignored, and the next writer ends it.
    std::fs::OpenOptions::new()
        .append(true)
        .open(o.report_path())
        .and_then(|mut f| std::io::Write::write_all(&mut f, b"{\"format\":"))
        .unwrap();
    let again = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    assert!(again.items.iter().all(|i| i.action == Action::Skip));
    // A truncated output and a changed input are redone.
    std::fs::write(&p.items[0].output, "label").unwrap();
    std::fs::write(&p.items[1].input, "new bytes").unwrap();
    let again = plan::plan(&[inp], &o).unwrap();
    let actions: Vec<&Action> = again.items.iter().map(|i| &i.action).collect();
    assert_eq!(actions, [&Action::Convert, &Action::Convert, &Action::Skip]);
    let mut w = ReportWriter::open(&o.report_path()).unwrap();
    w.append(&done_record(&again.items[0], "labeled")).unwrap();
    let text = std::fs::read_to_string(o.report_path()).unwrap();
    assert!(text.ends_with("}\n") && text.contains("{\"format\":\n"), "torn line terminated before the new record");
    assert_eq!(latest_records(&[o.report_path()]).unwrap().len(), 3);
}

fn failed_record(item: &scenegrammar::batch::Item, error: &str, at: f64) -> FileRecord {
    FileRecord { error: Some(error.into()), finished_unix: at, ..item.empty_record("local", Status::Failed, 0.1, Some(1)) }
}

#[test]
fn a_file_that_fails_max_attempts_times_in_a_row_is_quarantined_until_its_key_changes() {
    let (d, inp) = tree();
    let out = d.path().join("out");
    let mut o = options(&out);
    std::fs::create_dir_all(&out).unwrap();
    let p = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    let broken = &p.items[0];
    let mut w = ReportWriter::open(&o.report_path()).unwrap();
    // A success with another key long ago, then two failures with this key: tried again.
    let mut old = done_record(broken, "labeled");
    old.key = "an older key".into();
    old.finished_unix = 1.0;
    w.append(&old).unwrap();
    w.append(&failed_record(broken, "x.usda: not a valid USD file", 2.0)).unwrap();
    w.append(&failed_record(broken, "x.usda: not a valid USD file", 3.0)).unwrap();
    let again = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    assert_eq!(again.items[0].action, Action::Convert, "two failures in a row, limit 3");
    // The third failure in a row quarantines it, naming the last error.
    w.append(&failed_record(broken, "x.usda: not a valid USD file (third)", 4.0)).unwrap();
    let again = plan::plan(std::slice::from_ref(&inp), &o).unwrap();
    let Action::Quarantine(why) = &again.items[0].action else { panic!("{:?}", again.items[0].action) };
    assert!(why.starts_with("failed 3 times in a row") && why.ends_with("not a valid USD file (third)"), "{why}");
    assert_eq!(again.counts().quarantine, 1);
    assert!(again.items[1..].iter().all(|i| i.action == Action::Convert), "the others are not touched");
    // No limit: tried again. A changed input (a new key): tried again.
    o.max_attempts = 0;
    assert_eq!(plan::plan(std::slice::from_ref(&inp), &o).unwrap().items[0].action, Action::Convert);
    o.max_attempts = 3;
    std::fs::write(&broken.input, "fixed bytes").unwrap();
    assert_eq!(plan::plan(std::slice::from_ref(&inp), &o).unwrap().items[0].action, Action::Convert);
}
