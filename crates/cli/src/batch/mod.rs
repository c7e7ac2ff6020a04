//! `scenegrammar batch` and its hidden per-file worker: flags to [`scenegrammar::batch`]
//! configuration (the plan, the report, one file's attempt), then run it locally
//! ([`run`], worker processes converting file after file: [`worker`]) or through the Dask
//! runner, and print. Exit codes: 0 every file done (or already done), 1 some files
//! failed, 2 bad usage.

pub mod run;
pub mod worker;

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use crate::bridge::Bridge;
use anyhow::{Context, Result};
use run::{Progress, RunOptions, WorkerCommand};
use scenegrammar::batch::plan::{self, parse_items};
use scenegrammar::batch::{Action, BatchError, BatchOptions, OutputFormat};
use scenegrammar::guard::Protected;
use scenegrammar::job::{self, GrammarSource, ParseJob};

use scenegrammar::limits::parse_bytes;

use crate::args::{BatchArgs, FormatArg, WorkerArgs};
use crate::BadInput;

fn grammar_source(g: &str) -> GrammarSource {
    if g == "auto" {
        GrammarSource::Auto
    } else if Path::new(g).exists() || g.ends_with(".json") {
        GrammarSource::File(g.into())
    } else {
        GrammarSource::SceneType(g.into())
    }
}

/// Batch errors that are the user's doing exit 2.
fn bad(e: BatchError) -> anyhow::Error {
    match e {
        BatchError::Io { .. } => anyhow::Error::new(e),
        other => BadInput(other.to_string()).into(),
    }
}

pub fn batch(args: BatchArgs, bridge: &Bridge, python: Option<&Path>) -> Result<ExitCode> {
    if !args.timeout.is_finite() || args.timeout <= 0.0 {
        return Err(BadInput("--timeout must be a positive number of seconds".into()).into());
    }
    let options = BatchOptions {
        out_dir: args.out.clone(),
        format: match args.format {
            FormatArg::Usda => OutputFormat::Usda,
            FormatArg::Usdc => OutputFormat::Usdc,
            FormatArg::Usdz => OutputFormat::Usdz,
        },
        grammar: grammar_source(&args.grammar),
        method: args.method,
        include: args.include.clone(),
        exclude: args.exclude.clone(),
        max_input_bytes: parse_bytes(&args.max_size).map_err(|e| BadInput(format!("--max-size: {e}")))? as u64,
        report: args.report.clone(),
        items: args.items.as_deref().map(parse_items).transpose().map_err(bad)?,
        self_contained: args.self_contained,
        min_confidence: args.min_confidence,
        max_attempts: args.max_attempts,
    };
    if let Some(address) = &args.dask {
        if args.dry_run {
            return Err(BadInput("--dask and --dry-run: the plan is the same; drop --dask".into()).into());
        }
        if bridge.is_strict() {
            return Err(BadInput("--dask does not run --strict yet; use the local runner".into()).into());
        }
        return dask(&args, address, bridge);
    }
    let plan = plan::plan(&args.inputs, &options).map_err(bad)?;
    if args.dry_run {
        protect_dependencies(&plan, bridge)?;
    }
    let plan::Counts { convert, skip, reject, quarantine } = plan.counts();
    let planned = format!(
        "{} files: {convert} to convert, {skip} already done, {reject} refused (over a limit or unreadable), {quarantine} quarantined (failed too often)",
        plan.items.len()
    );
    if args.dry_run {
        if crate::json() {
            // The Dask runner's tasks take the per-file limits from the plan.
            let mut doc = plan.to_json();
            doc["limits"] = serde_json::to_value(args.limits.limits()).expect("limits serialize");
            crate::print_json(&doc)?;
        } else {
            for it in &plan.items {
                match &it.action {
                    Action::Convert => println!("convert {} → {}", it.input.display(), it.output.display()),
                    Action::Skip => println!("skip    {} (done: {})", it.input.display(), it.output.display()),
                    Action::Reject(why) => println!("fail    {}: {why}", it.input.display()),
                    Action::Quarantine(why) => println!("leave   {}: quarantined: {why}", it.input.display()),
                }
            }
            println!("{planned}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let cores = run::cores();
    let jobs = args.jobs.unwrap_or(cores).max(1);
    let mut global_args: Vec<OsString> = Vec::new();
    if let Some(p) = python {
        global_args.extend(["--python".into(), p.as_os_str().to_owned()]);
    }
    if bridge.is_strict() {
        global_args.push("--strict".into());
    }
    let grammar_arg = match &options.grammar {
        GrammarSource::File(p) => std::path::absolute(p).unwrap_or_else(|_| p.clone()).into_os_string(),
        _ => OsString::from(&args.grammar),
    };
    let opts = RunOptions {
        jobs,
        threads_per_job: (cores / jobs.min(convert.max(1))).max(1),
        timeout: Duration::from_secs_f64(args.timeout),
        worker: WorkerCommand {
            exe: std::env::current_exe().context("cannot find this executable to start workers")?,
            global_args,
            job_args: [
                vec!["--grammar".into(), grammar_arg, "--method".into(), args.method.name().into()],
                args.self_contained.then(|| "--self-contained".into()).into_iter().collect(),
                args.min_confidence.map(|p| vec!["--min-confidence".into(), p.to_string().into()]).unwrap_or_default(),
                args.limits.limits().flags().into_iter().map(OsString::from).collect(),
            ]
            .concat(),
            memory_ceiling: Some(worker_memory_ceiling(args.limits.max_memory)),
        },
        progress: if crate::quiet() { Progress::Quiet } else { Progress::auto() },
    };
    if !crate::quiet() {
        eprintln!(
            "batch: {planned}; {} workers × {} threads → {}",
            opts.jobs.min(convert.max(1)),
            opts.threads_per_job,
            options.out_dir.display()
        );
    }
    // The workers start their interpreters and load their grammars while the bridge
    // lists the inputs' dependencies; they write nothing until they are given a file, and
    // a refused batch closes their input, which ends them.
    let workers = run::start_workers(&opts, opts.jobs.min(convert));
    protect_dependencies(&plan, bridge)?;
    std::fs::create_dir_all(&options.out_dir)
        .with_context(|| format!("{}: cannot create the output folder", options.out_dir.display()))?;
    let summary = run::run(&plan, &opts, workers).map_err(anyhow::Error::new)?;
    eprintln!(
        "batch: {} done, {} skipped, {} failed, {} quarantined of {} in {:.1} s ({:.2} files/s); report {}",
        summary.done,
        summary.skipped,
        summary.failed,
        summary.quarantined,
        summary.total,
        summary.seconds,
        summary.files_per_sec,
        options.report_path().display()
    );
    if crate::json() {
        crate::print_json(&summary)?;
    }
    Ok(if summary.failed + summary.quarantined > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// The address-space-independent memory ceiling a worker process gets (`RLIMIT_DATA`):
/// the engine's own budget, plus room for the scene's meshes, the bridge's interpreter
/// and usd-core, which the engine does not account for.
fn worker_memory_ceiling(max_memory: usize) -> u64 {
    (max_memory as u64).saturating_mul(3) / 2 + (2u64 << 30)
}

/// Refuses the batch, before any work, if an output would replace a file that one of its
/// inputs depends on (a layer it references, say); the plan has already refused outputs
/// that are inputs. One bridge start lists the dependencies of every input.
fn protect_dependencies(plan: &plan::Plan, bridge: &Bridge) -> Result<()> {
    let inputs: Vec<PathBuf> =
        plan.items.iter().filter(|i| !matches!(i.action, Action::Reject(_))).map(|i| i.input.clone()).collect();
    let mut protected = Protected::inputs(&inputs);
    for d in bridge.dependencies(&inputs)? {
        for file in &d.depends_on {
            protected.add_dependency(file, &d.stage);
        }
    }
    plan.check_outputs(&protected).map_err(bad)
}

/// Hands the batch to the Python runner (`python -m scenegrammar.batch`), which takes its
/// plan from this binary (`--dry-run --json`) and runs each file as a Dask task.
fn dask(args: &BatchArgs, address: &str, bridge: &Bridge) -> Result<ExitCode> {
    let exe = std::env::current_exe().context("cannot find this executable")?;
    let mut cmd = bridge.python_module("scenegrammar.batch");
    cmd.arg("--scenegrammar").arg(&exe).arg("--dask").arg(address);
    cmd.arg("--timeout").arg(args.timeout.to_string());
    if let Some(j) = args.jobs {
        cmd.arg("--jobs").arg(j.to_string());
    }
    if crate::quiet() {
        cmd.arg("--quiet");
    }
    if crate::json() {
        cmd.arg("--json");
    }
    cmd.arg("--");
    cmd.args(plan_args(args));
    let status = cmd.status().context("cannot start the Python batch runner")?;
    Ok(match status.code() {
        Some(c) => ExitCode::from(u8::try_from(c).unwrap_or(1)),
        None => ExitCode::from(1),
    })
}

/// The planning flags, as `batch --dry-run --json` takes them.
fn plan_args(a: &BatchArgs) -> Vec<OsString> {
    let mut v: Vec<OsString> = a.inputs.iter().map(|p| p.as_os_str().to_owned()).collect();
    let mut flag = |k: &str, val: OsString| {
        v.push(k.into());
        v.push(val);
    };
    flag("--out", a.out.as_os_str().to_owned());
    flag("--grammar", (&a.grammar).into());
    flag("--method", a.method.name().into());
    flag(
        "--format",
        match a.format {
            FormatArg::Usda => "usda",
            FormatArg::Usdc => "usdc",
            FormatArg::Usdz => "usdz",
        }
        .into(),
    );
    for g in &a.include {
        flag("--include", g.into());
    }
    for g in &a.exclude {
        flag("--exclude", g.into());
    }
    flag("--max-size", (&a.max_size).into());
    flag("--max-attempts", a.max_attempts.to_string().into());
    if let Some(r) = &a.report {
        flag("--report", r.as_os_str().to_owned());
    }
    if let Some(i) = &a.items {
        flag("--items", i.into());
    }
    if let Some(p) = a.min_confidence {
        flag("--min-confidence", p.to_string().into());
    }
    if a.self_contained {
        v.push("--self-contained".into());
    }
    v.extend(a.limits.limits().flags().into_iter().map(OsString::from));
    v
}

pub fn worker(args: WorkerArgs, bridge: &Bridge) -> Result<ExitCode> {
    let job = ParseJob {
        grammar: grammar_source(&args.grammar),
        method: args.method,
        limits: args.limits.limits(),
        min_confidence: args.min_confidence,
        ..ParseJob::default()
    };
    // The bridge's interpreter and usd-core load while the grammars do.
    bridge.warm();
    let grammars = job::load_grammar(&job.grammar).map_err(|e| BadInput(e.to_string()))?;
    worker::serve(std::io::stdin().lock(), std::io::stdout().lock(), &job, &grammars, bridge, args.self_contained)?;
    Ok(ExitCode::SUCCESS)
}
