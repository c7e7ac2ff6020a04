//! One function per subcommand: build configuration, call the engine, print.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};

use crate::bridge::{Bridge, BridgeError};
use scenegrammar::descriptor::{sample_scene, shape::SHAPE_FEATURES, shape_descriptor};
use scenegrammar::experiment::{self, Experiment, InputHierarchy, Protocol};
use scenegrammar::grammar::{self, file, Grammar, LearnOptions, TermMask};
use scenegrammar::guard::Protected;
use scenegrammar::interchange::{hierarchy, leaves, InterchangeError};
use scenegrammar::job::{self, GrammarSource, JobError, ParseJob};
use scenegrammar::limits::Limits;
use scenegrammar::parse::objects::ObjectOptions;
use scenegrammar::parse::rooms::{annotated_rooms, found_rooms, RoomOptions, RoomsFound};
use scenegrammar::parse::select::Shortlist;
use scenegrammar::parse::{CandidateOptions, ChildrenBound, DpOptions, RefineOptions};
use scenegrammar::pipeline::is_usd;
use scenegrammar::pipeline::{self, ConvertError};
use scenegrammar::scene::Scene;

use crate::args::{
    BenchArgs, Cli, Command, CorrectArgs, EvalArgs, GrammarCommand, InputHierarchyArg, LearningArgs, ParseArgs, ProtocolArg,
    RenderArgs, ReviewArgs, SearchArgs, TrainArgs,
};
use crate::inputs::{check_outputs, expand, load_scenes, SceneFile, Unreadable};
use crate::{json, note, print_json, BadInput};

pub fn run(cli: Cli) -> Result<ExitCode> {
    let bridge = Bridge::locate(cli.python.as_deref()).strict(cli.strict).taxonomy(&cli.taxonomy).verbose(cli.verbose);
    // A command's bridge commands share one long-lived bridge process; `batch` runs one
    // (the inputs' dependencies), and its workers serve their own.
    let served = || bridge.clone().served();
    match cli.command {
        Command::Describe { input } => describe(&input, &served()),
        Command::Train(args) => train(args, &served()),
        Command::Grammar { command: GrammarCommand::Show { grammar } } => {
            let g = load_grammar_or_default(&grammar)?;
            if json() {
                // The grammar file itself (schemas/grammar.schema.json), id included.
                print_json(&file::to_wire(&g))?;
            } else {
                print!("{}", grammar::show::render(&g));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Energy { grammar, inputs } => energy(&grammar, &inputs, &served()),
        Command::Parse(args) => parse_command(args, &served()),
        Command::Eval(args) => eval_command(args, &served()),
        Command::Render(args) => render(args, &served()),
        Command::Review(args) => review(args, &served()),
        Command::Correct(args) => correct(args, &served()),
        Command::Bench(args) => bench(args, &served()),
        Command::Batch(args) => crate::batch::batch(args, &bridge, cli.python.as_deref()),
        Command::BatchWorker(args) => crate::batch::worker(args, &served()),
    }
}

fn load_one(input: &Path, bridge: &Bridge, outputs: &[&Path], limits: Option<&Limits>) -> Result<Scene> {
    if !input.exists() {
        return Err(BadInput(format!("{}: no such file", input.display())).into());
    }
    let file = SceneFile::named(input.to_path_buf());
    let (_, scene) = load_scenes(&[file], bridge, outputs, limits, Unreadable::Fail)?.remove(0);
    if let Some(l) = limits {
        l.check_scene(&scene).map_err(|e| BadInput(format!("{}: {e}", input.display())))?;
    }
    Ok(scene)
}

/// The annotated `scenes` of the `given` files a library command (`train`, `eval`) read:
/// an unannotated one is skipped with a warning naming its file, or with `--strict`
/// refused; a summary says how many were left out, and none left is an error.
fn annotated_only(scenes: Vec<(PathBuf, Scene)>, given: usize, command: &str, bridge: &Bridge) -> Result<Vec<Scene>> {
    let name = |(file, _): &(PathBuf, Scene)| file.display().to_string();
    let (annotated, bare): (Vec<_>, Vec<_>) = scenes.into_iter().partition(|(_, s)| s.truth.is_some());
    if let Some(first) = bare.first().filter(|_| bridge.is_strict() || given < 2) {
        let more = if bare.len() > 1 { format!(" (and {} more)", bare.len() - 1) } else { String::new() };
        return Err(BadInput(format!(
            "{}{more}: not annotated (no label in any convention read, or a leaves file without truth); {command} needs annotated scenes",
            name(first)
        ))
        .into());
    }
    for s in &bare {
        eprintln!(
            "warning: {}: skipped: not annotated (no label in any convention read, or a leaves file without truth)",
            name(s)
        );
    }
    if annotated.len() < given {
        note!("{command}: {} of {given} scenes skipped (--strict refuses them instead)", given - annotated.len());
    }
    if annotated.is_empty() {
        return Err(BadInput(format!("{command}: none of the {given} scenes given is annotated and readable")).into());
    }
    Ok(annotated.into_iter().map(|(_, s)| s).collect())
}

fn describe(input: &Path, bridge: &Bridge) -> Result<ExitCode> {
    let scene = load_one(input, bridge, &[], None)?;
    let samples = sample_scene(&scene, 0);
    let descriptors: Vec<[f64; 21]> = (0..scene.leaves.len()).map(|i| shape_descriptor(&samples, &[i])).collect();
    if json() {
        let out: Vec<serde_json::Value> = scene
            .leaves
            .iter()
            .zip(&samples)
            .zip(&descriptors)
            .map(|((leaf, s), d)| {
                let features: serde_json::Map<String, serde_json::Value> =
                    SHAPE_FEATURES.iter().zip(d).map(|(n, v)| ((*n).to_owned(), serde_json::json!(v))).collect();
                serde_json::json!({
                    "id": leaf.id,
                    "area_m2": leaf.area_m2,
                    "aabb": {"min": s.aabb.min.to_array(), "max": s.aabb.max.to_array()},
                    "descriptor": features,
                })
            })
            .collect();
        print_json(&serde_json::json!({"scene_id": scene.id, "leaves": out}))?;
    } else {
        println!("{:<40} {:>9} {:>26} {:>26}  {}", "leaf", "area m²", "box min (m)", "box max (m)", SHAPE_FEATURES.join(" "));
        let f = |v: glam::DVec3| format!("{:.3},{:.3},{:.3}", v.x, v.y, v.z);
        for ((leaf, s), d) in scene.leaves.iter().zip(&samples).zip(&descriptors) {
            let desc: Vec<String> = d.iter().map(|v| format!("{v:.3}")).collect();
            println!("{:<40} {:>9.4} {:>26} {:>26}  {}", leaf.id, leaf.area_m2, f(s.aabb.min), f(s.aabb.max), desc.join(" "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Which grammars `auto` parses a room with in full, from the search's flags.
fn shortlist(a: &SearchArgs) -> Shortlist {
    Shortlist { keep: a.shortlist, margin: a.shortlist_margin }
}

/// The search's options from its flags; the input hierarchy is `parse`'s to set.
fn dp_options(a: &SearchArgs) -> DpOptions {
    DpOptions {
        candidates: CandidateOptions { beam: a.candidates, ..CandidateOptions::default() },
        label_beam: (a.label_beam > 0).then_some(a.label_beam),
        loose_margin: a.loose_margin,
        unknown: a.unknown_threshold,
        objects: (!a.no_object_proposals).then(ObjectOptions::default),
        refine: (!a.no_refine).then(RefineOptions::default),
        children: (!a.unbounded_children).then(ChildrenBound::default),
        ..DpOptions::default()
    }
}

fn learn_options(a: &LearningArgs) -> LearnOptions {
    LearnOptions {
        sample_seed: a.sample_seed,
        cardinality_alpha: a.cardinality_alpha,
        split_alpha: a.split_alpha,
        geometry_std_floor: a.geometry_std_floor,
        vertical_bandwidth_m: a.vertical_bandwidth,
        ground_bandwidth_factor: a.ground_bandwidth_factor,
        overlap_bandwidth: a.overlap_bandwidth,
        spatial_density_floor: a.spatial_floor,
        unknown_false_rate: a.unknown_false_rate,
        geometry_components: a.geometry_components as usize,
        author_scale_sigma: a.author_scale_sigma.0,
        ..LearnOptions::default()
    }
}

fn train(args: TrainArgs, bridge: &Bridge) -> Result<ExitCode> {
    let started = Instant::now();
    let files = expand(&args.inputs)?;
    let scenes = load_scenes(&files, bridge, &[&args.output], None, Unreadable::in_library(&files, bridge))?;
    let scenes = annotated_only(scenes, files.len(), "train", bridge)?;
    let loaded = started.elapsed().as_secs_f64();
    let g = job::train(&scenes, args.scene_type.as_deref(), args.flat, &learn_options(&args.learning), !args.no_calibrate)?;
    if !args.no_calibrate && g.calibration.is_none() {
        note!("confidence is not calibrated: calibration holds scenes out, and one scene was given");
    }
    let id = file::save(&g, &args.output)?;
    let learned = started.elapsed().as_secs_f64() - loaded;
    if json() {
        print_json(&serde_json::json!({
            "grammar_id": id,
            "output": args.output,
            "scene_type": g.name(g.axiom),
            "flat": args.flat,
            "given": files.len(),
            "scenes": g.trained_on.len(),
            "skipped": files.len() - scenes.len(),
            "labels": g.labels.len(),
            "rules": g.rules.iter().flatten().count(),
            "spatial_attributes": g.spatial.len(),
            "calibration": g.calibration,
            "read_secs": loaded,
            "learn_secs": learned,
        }))?;
    }
    note!(
        "trained grammar {id} ({}{}) on {} scenes: {} labels, {} rules, {} spatial attributes; read {loaded:.2} s, learned {:.2} s → {}",
        g.name(g.axiom),
        if args.flat { ", flat" } else { "" },
        g.trained_on.len(),
        g.labels.len(),
        g.rules.iter().flatten().count(),
        g.spatial.len(),
        learned,
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// What `--grammar NAME` names, on every command: `auto`, an embedded scene type (a bare
/// word that is not a file here), or a grammar file.
fn grammar_source(name: &str) -> GrammarSource {
    let word = name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match name {
        "auto" => GrammarSource::Auto,
        _ if word && !Path::new(name).exists() => GrammarSource::SceneType(name.into()),
        _ => GrammarSource::File(name.into()),
    }
}

/// The one grammar `name` names (`auto` names several: refused).
fn load_grammar_or_default(name: &str) -> Result<Grammar> {
    if name == "auto" {
        return Err(
            BadInput("this command takes one grammar: name a grammar file or an embedded scene type, not auto".into()).into()
        );
    }
    Ok(job::load_grammar(&grammar_source(name)).map_err(bad_choice)?.remove(0))
}

fn energy(grammar: &str, inputs: &[std::path::PathBuf], bridge: &Bridge) -> Result<ExitCode> {
    let g = load_grammar_or_default(grammar)?;
    let (scene, tree) = match inputs {
        [scene] => {
            let s = load_one(scene, bridge, &[], None)?;
            let truth = s.truth.clone().ok_or_else(|| BadInput(format!("{}: has no annotated hierarchy", scene.display())))?;
            (s, truth)
        }
        [scene, h] => {
            let s = load_one(scene, bridge, &[], None)?;
            let root = hierarchy::to_truth(&hierarchy::read(h)?.root);
            let tree = leaves::tree_from_wire(h, &root, "root", &leaves::id_index(&s), s.leaves.len())?;
            (s, tree)
        }
        _ => return Err(BadInput("energy takes a scene, or a scene and a hierarchy file".into()).into()),
    };
    let parse = job::score_hierarchy(&g, &scene, &tree).map_err(|e| BadInput(format!("{}: {e}", inputs[0].display())))?;
    if json() {
        print_json(&job::wire::to_wire(&g, &scene, &parse, "truth", None))?;
    } else {
        let mut energies = parse.node_energies.iter();
        print_energies(&g, &parse.tree, 0, &mut energies);
        let terms: Vec<String> = parse.energy.iter().map(|(t, v)| format!("{} {v:.4}", t.name())).collect();
        println!("total {:.4} = {}", parse.energy.total(), terms.join(" + "));
    }
    Ok(ExitCode::SUCCESS)
}

fn print_energies<'a>(g: &Grammar, n: &grammar::ParseNode, depth: usize, it: &mut impl Iterator<Item = &'a grammar::Terms>) {
    let t = it.next().copied().unwrap_or_default();
    let weight = grammar::energy::t_weight(n.children.len());
    let terms: Vec<String> = t.iter().map(|(term, v)| format!("{} {v:>10.4}", &term.name()[..4])).collect();
    println!(
        "{:indent$}{:<28} leaves {:>3}  T {:>3}  E {:>10.4}  ({})",
        "",
        g.name(n.label),
        n.leaves.len(),
        weight,
        t.total(),
        terms.join(" "),
        indent = depth * 2
    );
    for c in &n.children {
        print_energies(g, c, depth + 1, it);
    }
}

fn parse_command(args: ParseArgs, bridge: &Bridge) -> Result<ExitCode> {
    let out_is_usd = is_usd(&args.output);
    let out_is_json = args.output.extension().is_some_and(|e| e == "json");
    if !out_is_usd && !out_is_json {
        return Err(BadInput(format!("{}: output must be .usda, .usdc, .usdz or .json", args.output.display())).into());
    }
    let job = ParseJob {
        grammar: match (&args.grammar, &args.scene_type) {
            (Some(name), _) => grammar_source(name),
            (None, Some(t)) => GrammarSource::SceneType(t.clone()),
            (None, None) => GrammarSource::Auto,
        },
        method: args.method,
        dp: DpOptions { input_hierarchy: !args.ignore_input_hierarchy, ..dp_options(&args.search) },
        terms: TermMask::without(&args.search.disable_term),
        limits: args.limits.limits(),
        min_confidence: args.min_confidence,
        shortlist: shortlist(&args.search),
    };
    let grammars = job::load_grammar(&job.grammar).map_err(bad_choice)?;
    if !args.input.exists() {
        return Err(BadInput(format!("{}: no such file", args.input.display())).into());
    }
    let progress = crate::progress::Progress::start();
    let options = pipeline::Options { self_contained: args.self_contained, timing: args.timing };
    let c = pipeline::convert(&args.input, &args.output, &job, grammars, bridge, options).map_err(convert_error)?;
    drop(progress);
    let h = &c.hierarchy;
    note!(
        "parsed {} as {}{} ({}): {} leaves, {} candidates, energy {:.3}, parse {:.3} s → {}",
        h.scene_id,
        h.root.label,
        if c.rooms > 1 { format!(" of {} rooms", c.rooms) } else { String::new() },
        job.method.name(),
        h.stats.leaves,
        h.stats.candidates,
        h.energy.total,
        c.phases.engine_secs,
        args.output.display()
    );
    if json() {
        print_json(&parse_result(&args, h, c.phases.export_secs, c.phases.engine_secs))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// A conversion's error for the command line: the bridge's and the files' own errors
/// kept whole (the exit code follows from them), the rest as bad input or the engine's.
fn convert_error(e: ConvertError) -> anyhow::Error {
    match e {
        // Downcast, so the exit code's test sees the bridge's or the file's own error.
        ConvertError::Io(inner) => match inner.downcast::<BridgeError>() {
            Ok(e) => anyhow::Error::new(*e),
            Err(inner) => match inner.downcast::<InterchangeError>() {
                Ok(e) => anyhow::Error::new(*e),
                Err(other) => anyhow::Error::from_boxed(other),
            },
        },
        ConvertError::Engine { path, error: JobError::Parse(e) } => anyhow::Error::new(e).context(path),
        ConvertError::Engine { error, .. } => bad_choice(error),
        ConvertError::Guard(_) | ConvertError::OverLimit { .. } | ConvertError::NoStage(_) => BadInput(e.to_string()).into(),
        ConvertError::Write(e) => e.into(),
        ConvertError::Temp(e) => anyhow::Error::new(e).context("cannot create a temporary folder"),
    }
}

/// `parse --json`: what was written and what it holds, objects counted by label.
fn parse_result(args: &ParseArgs, h: &hierarchy::HierarchyFile, read_secs: f64, parse_secs: f64) -> serde_json::Value {
    fn count(n: &hierarchy::HNode, objects: &mut BTreeMap<String, usize>) {
        if n.leaves.is_some() {
            *objects.entry(n.label.clone()).or_default() += 1;
        }
        for c in n.children.iter().flatten() {
            count(c, objects);
        }
    }
    let mut objects = BTreeMap::new();
    for c in h.root.children.iter().flatten() {
        count(c, &mut objects);
    }
    serde_json::json!({
        "input": args.input,
        "output": args.output,
        "scene_id": h.scene_id,
        "scene_type": h.root.label,
        "grammar_id": h.grammar_id,
        "method": h.method,
        "objects": objects,
        "energy": h.energy,
        "stats": h.stats,
        "read_secs": read_secs,
        "parse_secs": parse_secs,
    })
}

fn eval_command(args: EvalArgs, bridge: &Bridge) -> Result<ExitCode> {
    let files = expand(&args.inputs)?;
    let scenes = load_scenes(&files, bridge, &[], None, Unreadable::in_library(&files, bridge))?;
    let scenes = annotated_only(scenes, files.len(), "eval", bridge)?;
    if scenes.len() < 2 && args.grammar.is_none() {
        return Err(BadInput("an evaluation needs at least two annotated scenes".into()).into());
    }
    let given = match args.grammar.as_deref() {
        None => None,
        Some(_) if args.methods.contains(&job::Method::Flat) => {
            return Err(BadInput(
                "--grammar parses with a given grammar: the flat method needs training (drop flat from --methods)".into(),
            )
            .into())
        }
        Some(name) => Some(job::load_grammar(&grammar_source(name)).map_err(bad_choice)?),
    };
    // Houses are scored room by room: with a given grammar on the rooms the parser cuts
    // them into (so finding the rooms is judged too), with training on their true rooms.
    let mut rooms = RoomsFound::default();
    let scenes: Vec<Scene> = if given.is_some() {
        scenes.into_iter().flat_map(|s| found_rooms(s, &RoomOptions::default(), &mut rooms)).collect()
    } else {
        scenes.into_iter().flat_map(annotated_rooms).collect()
    };
    let scene_type = scenes[0].truth.as_ref().map(|t| t.label.clone()).unwrap_or_default();
    let e = Experiment {
        protocol: match args.protocol {
            ProtocolArg::Loo => Protocol::LeaveOneOut,
            ProtocolArg::Split => Protocol::Split { test_share: args.test_share },
            ProtocolArg::Kfold => Protocol::KFold { folds: args.folds },
        },
        methods: args.methods.clone(),
        train_fraction: args.train_fraction,
        terms: TermMask::without(&args.search.disable_term),
        learn: learn_options(&args.learning),
        dp: dp_options(&args.search),
        seed: args.seed,
        label_map: match &args.map {
            None => BTreeMap::new(),
            Some(path) => {
                let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
                serde_json::from_str(&text)
                    .map_err(|e| BadInput(format!("{}: not a JSON object of label → label: {e}", path.display())))?
            }
        },
        out_of_vocabulary: args.out_of_vocabulary.clone(),
        input_hierarchy: match args.input_hierarchy {
            InputHierarchyArg::Ignore => InputHierarchy::Ignore,
            InputHierarchyArg::Use => InputHierarchy::Use,
            InputHierarchyArg::Shuffled => InputHierarchy::Shuffled,
        },
    };
    let train = if args.train.is_empty() {
        Vec::new()
    } else {
        let files = expand(&args.train)?;
        let scenes = load_scenes(&files, bridge, &[], None, Unreadable::in_library(&files, bridge))?;
        annotated_only(scenes, files.len(), "eval --train", bridge)?
    };
    let started = Instant::now();
    let interactive = std::io::IsTerminal::is_terminal(&std::io::stderr()) && !crate::quiet();
    let progress = |done: usize, total: usize| {
        let secs = started.elapsed().as_secs_f64();
        let eta = secs / done as f64 * (total - done) as f64;
        if interactive {
            eprint!("\r  {done}/{total} scenes, {secs:.0} s, ETA {eta:.0} s   ");
        } else if done == total || done % 10 == 0 {
            note!("  {done}/{total} scenes, {secs:.1} s");
        }
    };
    let results = match (&given, train.is_empty()) {
        (Some(grammars), _) if !args.sample_seeds.is_empty() => args
            .sample_seeds
            .iter()
            .map(|&seed| {
                let seeded: Vec<_> = grammars.iter().map(|g| g.with_sample_seed(seed)).collect();
                let mut results = experiment::run_given(&scenes, &seeded, &e, shortlist(&args.search), &progress);
                results.iter_mut().for_each(|r| r.tag_scenes(&format!("@{seed}")));
                results
            })
            .reduce(|mut pooled, results| {
                pooled.iter_mut().zip(results).for_each(|(p, r)| p.pool(r));
                pooled
            })
            .expect("at least one seed"),
        (Some(grammars), _) => experiment::run_given(&scenes, grammars, &e, shortlist(&args.search), &progress),
        (None, true) => experiment::run(&scenes, &e, &progress),
        (None, false) => experiment::run_cross(&train, &scenes, &e, &progress),
    };
    if interactive {
        eprintln!();
    }
    let summaries: Vec<_> = results.iter().map(|r| r.summary(&scene_type)).collect();
    if json() {
        print_json(&serde_json::json!({
            "scene_type": scene_type,
            "scenes": scenes.len(),
            "rooms": (rooms.houses > 0).then_some(rooms),
            "summaries": summaries,
            "results": results
        }))?;
    } else {
        let o = |v: Option<f64>| v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into());
        println!("{scene_type}: {} scenes, {:.1} s", scenes.len(), started.elapsed().as_secs_f64());
        println!(
            "{:<13} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>8} {:>8} {:>8} {:>5}",
            "method", "objF1", "hierF1", "lookF1", "meanF1", "instObj", "instGrp", "missing", "E<=truth", "secs", "fail"
        );
        for s in &summaries {
            println!(
                "{:<13} {:>7.3} {:>7.3} {:>7} {:>7} {:>7.3} {:>7.3} {:>8} {:>8} {:>8.3} {:>5}",
                s.method,
                s.object_f1,
                s.hierarchy_f1,
                o(s.lookalike_f1),
                o(s.mean_object_f1),
                s.object_instance_f1,
                s.group_instance_f1,
                o(s.missing_true_internal),
                o(s.parse_at_most_truth),
                s.mean_parse_secs,
                s.failures
            );
        }
        if rooms.houses > 0 {
            println!(
                "rooms: {} found in {} houses of {} true rooms, {} of them with exactly a true room's meshes",
                rooms.found, rooms.houses, rooms.true_rooms, rooms.exact
            );
        }
        for s in summaries.iter().filter(|s| s.scene_type_accuracy.is_some()) {
            println!("{:<13} scene type chosen right in {} of scenes", s.method, o(s.scene_type_accuracy));
        }
        for s in summaries.iter().filter(|s| s.unknown_recall.is_some() || s.unknown_precision.is_some()) {
            println!(
                "{:<13} unknown: {} of out-of-vocabulary area left unknown, precision {}, {} of in-vocabulary area wrongly unknown (share of furniture area)",
                s.method,
                o(s.unknown_recall),
                o(s.unknown_precision),
                o(s.false_unknown)
            );
        }
        for r in &results {
            for (scene, why) in r.failures.iter().take(3) {
                eprintln!("  {} failed on {scene}: {why}", r.method);
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn render(args: RenderArgs, bridge: &Bridge) -> Result<ExitCode> {
    for input in [&args.scene, &args.hierarchy] {
        if !input.exists() {
            return Err(BadInput(format!("{}: no such file", input.display())).into());
        }
    }
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        return Err(BadInput(format!("{}: output must be a .png file", args.output.display())).into());
    }
    check_outputs(&Protected::inputs([&args.scene, &args.hierarchy]), &[&args.output])?;
    bridge.render(&args.scene, &args.hierarchy, &args.output, args.width, args.no_truth)?;
    if json() {
        print_json(&serde_json::json!({"scene": args.scene, "hierarchy": args.hierarchy, "output": args.output}))?;
    }
    note!("rendered {} over {} → {}", args.hierarchy.display(), args.scene.display(), args.output.display());
    Ok(ExitCode::SUCCESS)
}

fn correct(args: CorrectArgs, bridge: &Bridge) -> Result<ExitCode> {
    for input in [&args.stage, &args.corrections] {
        if !input.exists() {
            return Err(BadInput(format!("{}: no such file", input.display())).into());
        }
    }
    check_outputs(&Protected::inputs([&args.stage, &args.corrections]), &[&args.output])?;
    let done = bridge.correct(&args.stage, &args.corrections, &args.output, args.self_contained)?;
    if json() {
        print_json(&serde_json::json!({
            "stage": args.stage, "corrections": args.corrections, "output": args.output,
            "corrected": done["corrected"], "changed": done["changed"],
        }))?;
    }
    note!(
        "corrected {} labels of {} ({} changed) → {}",
        done["corrected"],
        args.stage.display(),
        done["changed"],
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn review(args: ReviewArgs, bridge: &Bridge) -> Result<ExitCode> {
    for input in args.inputs.iter().chain(&args.scenes) {
        if !input.exists() {
            return Err(BadInput(format!("{}: no such file or folder", input.display())).into());
        }
    }
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("html")) {
        return Err(BadInput(format!("{}: output must be an .html file", args.output.display())).into());
    }
    check_outputs(&Protected::inputs(args.inputs.iter().chain(&args.scenes)), &[&args.output])?;
    let page = bridge.review(&args.inputs, &args.scenes, &args.output, args.title.as_deref(), args.max_triangles)?;
    if json() {
        print_json(&page)?;
    }
    let scenes = page["scenes"].as_u64().unwrap_or(0);
    note!(
        "review page of {scenes} scene{}, {} nodes → {} ({:.1} MB)",
        if scenes == 1 { "" } else { "s" },
        page["nodes"],
        args.output.display(),
        page["bytes"].as_f64().unwrap_or(0.0) / 1e6
    );
    Ok(ExitCode::SUCCESS)
}

/// A job error that is the user's choice of grammar or method is bad input. The engine
/// errors are unwrapped because `JobError`'s `transparent` variants hide them from the
/// error chain, where `is_bad_input` looks for them (a bad grammar file exited 1, not 2).
fn bad_choice(e: JobError) -> anyhow::Error {
    match e {
        JobError::BadGrammarChoice(m) => BadInput(m).into(),
        JobError::Grammar(e) => e.into(),
        JobError::Parse(e) => e.into(),
    }
}

fn bench(args: BenchArgs, bridge: &Bridge) -> Result<ExitCode> {
    use crate::bench;
    let descriptors = bench::descriptors(args.quick);
    if !json() {
        print!("{descriptors}");
    }
    let sizes: &[usize] = if args.quick { &bench::SIZES[..3] } else { &bench::SIZES };
    let mut parses = Vec::new();
    let mut skipped = Vec::new();
    for (name, dir) in [("clean bedrooms", &args.clean), ("over-segmented bedrooms", &args.overseg)] {
        if !dir.exists() {
            let why = format!("{} not found; scripts/generate-datasets --out datasets", dir.display());
            if !json() {
                println!("\n(skipping the parse benchmark on {name}: {why})");
            }
            skipped.push(serde_json::json!({"name": name, "why": why}));
            continue;
        }
        let mut rooms: Vec<Scene> = load_scenes(&expand(std::slice::from_ref(dir))?, bridge, &[], None, Unreadable::Fail)?
            .into_iter()
            .map(|(_, s)| s)
            .collect();
        rooms.truncate(if args.quick { 10 } else { 77 });
        let figures = bench::parse_times(name, &rooms, sizes)?;
        if !json() {
            print!("{figures}");
        }
        parses.push(figures);
    }
    let peak_rss_mib = bench::peak_rss_mib();
    if json() {
        print_json(&serde_json::json!({
            "descriptors": descriptors,
            "parse": parses,
            "skipped": skipped,
            "peak_rss_mib": peak_rss_mib,
        }))?;
    } else if let Some(mib) = peak_rss_mib {
        println!("\npeak resident memory of the whole run: {mib:.0} MiB");
    }
    Ok(ExitCode::SUCCESS)
}
