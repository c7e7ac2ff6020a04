//! The local runner: N worker processes of this binary (the hidden `batch-worker`
//! subcommand), each converting file after file with its grammars loaded and its usd-core
//! bridge started once. A file has a wall-clock limit: a worker that runs over is killed
//! with its whole process group, bridge included, and the next file gets a new worker; so
//! does the file after one that crashed the worker. Peak memory is the worker's own
//! reading per file (its and its bridge's resident peak), or `wait4`'s rusage of a worker
//! that died. Records go to the report as files finish; progress goes to stderr.

use std::ffi::OsString;
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::PathBuf;
use std::process::{ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use super::worker::{WorkerReply, WorkerRequest};
use scenegrammar::batch::attempt::{self, Attempt};
use scenegrammar::batch::plan::{Action, Item, Plan};
use scenegrammar::batch::report::{now_unix, FileRecord, ReportWriter, Status, SummaryRecord, FORMAT};
use scenegrammar::batch::BatchError;

/// The report's name of this runner.
const RUNNER: &str = "local";

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// A bar redrawn in place (stderr is a terminal).
    Bar,
    /// One log line per file.
    Lines,
    /// Nothing but the summary.
    Quiet,
}

impl Progress {
    /// A bar on a terminal, log lines otherwise.
    pub fn auto() -> Progress {
        if std::io::stderr().is_terminal() {
            Progress::Bar
        } else {
            Progress::Lines
        }
    }
}

/// How the worker processes are started.
#[derive(Debug, Clone)]
pub struct WorkerCommand {
    /// The executable (this binary).
    pub exe: PathBuf,
    /// Arguments before the subcommand (global flags such as `--python`).
    pub global_args: Vec<OsString>,
    /// Arguments of `batch-worker` (grammar, method and limits).
    pub job_args: Vec<OsString>,
    /// `RLIMIT_DATA` of each worker and of the bridge processes it starts, in bytes: the
    /// backstop behind the engine's own accounting of `--max-memory`.
    pub memory_ceiling: Option<u64>,
}

/// Local runner settings.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Files converted at once.
    pub jobs: usize,
    /// Engine threads per worker (`--threads`), so jobs × threads ≈ cores.
    pub threads_per_job: usize,
    /// Wall-clock limit per file.
    pub timeout: Duration,
    /// The worker command.
    pub worker: WorkerCommand,
    /// Progress display.
    pub progress: Progress,
}

/// Cores available to this process.
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Starts `n` workers ahead of their first file, so that their interpreters, usd-core and
/// grammars load while the batch is still being checked. One that cannot start is
/// started again, and its failure recorded, at the first file of its slot.
pub fn start_workers(opts: &RunOptions, n: usize) -> Vec<Worker> {
    (0..n).filter_map(|_| Worker::start(opts).ok()).collect()
}

/// Runs the plan's conversions on the `ready` workers (and more, started as needed, up to
/// `opts.jobs`) and appends their records and a summary to the report.
pub fn run(plan: &Plan, opts: &RunOptions, ready: Vec<Worker>) -> Result<SummaryRecord, BatchError> {
    let report_path = plan.options.report_path();
    if let Some(dir) = report_path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| BatchError::io(dir, e))?;
    }
    let mut report = ReportWriter::open(&report_path)?;
    let started = Instant::now();
    let counts = plan.counts();
    let skipped = counts.skip;
    let total = plan.items.len();
    let mut bar = Bar { mode: opts.progress, total, skipped, done: 0, failed: 0, started, drawn: false };
    for item in &plan.items {
        match &item.action {
            Action::Reject(why) => {
                let r = attempt::failure(item, RUNNER, format!("{}: {why}", item.input.display()));
                report.append(&r)?;
                bar.file(&r);
            }
            Action::Quarantine(why) => eprintln!("quarantined {}: {why}", item.input.display()),
            Action::Convert | Action::Skip => {}
        }
    }
    let todo: Vec<&Item> = plan.items.iter().filter(|i| i.action == Action::Convert).collect();
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<FileRecord>();
    let workers = opts.jobs.clamp(1, todo.len().max(1));
    let ready = std::sync::Mutex::new(ready);
    let result = std::thread::scope(|s| {
        for _ in 0..workers {
            let tx = tx.clone();
            let (todo, next, ready) = (&todo, &next, &ready);
            s.spawn(move || {
                let mut worker = ready.lock().unwrap_or_else(std::sync::PoisonError::into_inner).pop();
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(item) = todo.get(i) else { break };
                    if tx.send(convert_one(item, opts, &mut worker)).is_err() {
                        break;
                    }
                }
                if let Some(w) = worker {
                    w.retire();
                }
            });
        }
        drop(tx);
        for r in rx {
            report.append(&r)?;
            bar.file(&r);
        }
        Ok::<(), BatchError>(())
    });
    result?;
    bar.finish();
    let seconds = started.elapsed().as_secs_f64();
    let summary = SummaryRecord {
        format: FORMAT.into(),
        record: "summary".into(),
        total,
        done: bar.done,
        skipped,
        failed: bar.failed,
        quarantined: counts.quarantine,
        seconds,
        files_per_sec: if seconds > 0.0 { bar.done as f64 / seconds } else { 0.0 },
        runner: RUNNER.into(),
        workers,
        finished_unix: now_unix(),
    };
    report.append(&summary)?;
    Ok(summary)
}

/// A worker process converting file after file: its requests pipe, its reply lines and
/// the end of its stderr since the current file began.
pub struct Worker {
    pid: libc::pid_t,
    requests: ChildStdin,
    replies: mpsc::Receiver<String>,
    stderr: scenegrammar::message::Tail,
}

/// usd-core's thread count (its work dispatcher's limit).
const USD_THREADS_ENV: &str = "PXR_WORK_THREAD_LIMIT";
/// numpy's OpenBLAS thread count.
const BLAS_THREADS_ENV: &str = "OPENBLAS_NUM_THREADS";

/// The most of a worker's stderr kept per file, from its end.
const WORKER_STDERR_TAIL: usize = 64 * 1024;

impl Worker {
    fn start(opts: &RunOptions) -> std::io::Result<Worker> {
        let mut cmd = Command::new(&opts.worker.exe);
        cmd.args(&opts.worker.global_args)
            .arg("--threads")
            .arg(opts.threads_per_job.to_string())
            .arg("batch-worker")
            .args(&opts.worker.job_args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .process_group(0);
        // The bridge's usd-core and numpy get the worker's share of the cores too: their
        // idle threads spin, and took a sixth of a batch's CPU time from the other workers.
        let threads = opts.threads_per_job.to_string();
        for (var, value) in [(USD_THREADS_ENV, threads.as_str()), (BLAS_THREADS_ENV, "1")] {
            if std::env::var_os(var).is_none() {
                cmd.env(var, value);
            }
        }
        let ceiling = opts.worker.memory_ceiling;
        // SAFETY: prctl and setrlimit are async-signal-safe. The first asks the kernel to
        // kill the worker when this process dies (a killed batch leaves no workers
        // behind), the second caps the worker's heap and its bridge's.
        unsafe {
            cmd.pre_exec(move || {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                if let Some(bytes) = ceiling {
                    let limit = libc::rlimit { rlim_cur: bytes as libc::rlim_t, rlim_max: bytes as libc::rlim_t };
                    libc::setrlimit(libc::RLIMIT_DATA, &limit);
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn()?;
        let pid = child.id() as libc::pid_t;
        let (Some(requests), Some(out), Some(err)) = (child.stdin.take(), child.stdout.take(), child.stderr.take()) else {
            return Err(std::io::Error::other("the worker's pipes were not opened"));
        };
        let (tx, replies) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines() {
                if line.map(|l| tx.send(l)).is_err() {
                    break;
                }
            }
        });
        let stderr = scenegrammar::message::Tail::read(err, WORKER_STDERR_TAIL);
        Ok(Worker { pid, requests, replies, stderr })
    }

    /// The reply to one file, or why there is none: `Err(true)` when the deadline passed,
    /// `Err(false)` when the worker ended.
    fn convert(&mut self, item: &Item, deadline: Instant) -> Result<WorkerReply, bool> {
        self.stderr.take();
        let request = WorkerRequest { input: item.input.clone(), output: item.output.clone() };
        let line = serde_json::to_string(&request).expect("paths serialize");
        if writeln!(self.requests, "{line}").and_then(|()| self.requests.flush()).is_err() {
            return Err(false);
        }
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.replies.recv_timeout(left) {
                // Anything else on its stdout is not a reply.
                Ok(line) => match serde_json::from_str(&line) {
                    Ok(reply) => return Ok(reply),
                    Err(_) => continue,
                },
                Err(mpsc::RecvTimeoutError::Timeout) => return Err(true),
                Err(mpsc::RecvTimeoutError::Disconnected) => return Err(false),
            }
        }
    }

    /// Ends an idle worker: its input closed, it exits.
    fn retire(self) {
        let Worker { pid, requests, .. } = self;
        drop(requests);
        wait_with_timeout(pid, Duration::from_secs(30));
    }
}

/// Converts one file on the slot's worker, starting one if there is none; a worker that
/// ran over the time limit, died, or holds more than half its memory ceiling afterwards
/// is gone from the slot.
fn convert_one(item: &Item, opts: &RunOptions, slot: &mut Option<Worker>) -> FileRecord {
    let attempt = match Attempt::begin(item, RUNNER) {
        Ok(a) => a,
        Err(record) => return *record,
    };
    let mut worker = match slot.take().map_or_else(|| Worker::start(opts), Ok) {
        Ok(w) => w,
        Err(e) => return attempt.failed(format!("cannot start the worker {}: {e}", opts.worker.exe.display()), None, Vec::new()),
    };
    let reply = match worker.convert(item, attempt.deadline(opts.timeout)) {
        Ok(reply) => reply,
        Err(timed_out) => {
            if timed_out {
                // SAFETY: signals the worker's own process group (it was started with
                // process_group(0)), so its bridge dies with it.
                unsafe {
                    libc::kill(-worker.pid, libc::SIGKILL);
                }
            }
            let (status, rusage, _) = wait_with_timeout(worker.pid, Duration::from_secs(10));
            let peak = rusage.map(|r| (r.ru_maxrss.max(0) as u64) * 1024);
            let msg = if timed_out {
                format!(
                    "{}: timed out after {:.0} s (per-file limit --timeout); the worker was killed",
                    item.input.display(),
                    opts.timeout.as_secs_f64()
                )
            } else {
                died(item, status, &worker.stderr.take_all(), opts.worker.memory_ceiling)
            };
            return attempt.failed(msg, peak, Vec::new());
        }
    };
    // Memory a worker kept from a huge file is given back before the next.
    let ceiling = opts.worker.memory_ceiling.unwrap_or(u64::MAX);
    if crate::bridge::resident_bytes(worker.pid as u32).is_some_and(|(rss, _)| rss > ceiling / 2) {
        worker.retire();
    } else {
        *slot = Some(worker);
    }
    match reply.result {
        Ok(summary) => attempt.done(summary, reply.peak_memory_bytes, reply.warnings),
        Err(msg) => attempt.failed(msg, reply.peak_memory_bytes, reply.warnings),
    }
}

/// Why a worker ended in the middle of a file, from its exit and its last words.
fn died(item: &Item, status: i32, stderr: &str, ceiling: Option<u64>) -> String {
    let status = std::process::ExitStatus::from_raw(status);
    let out_of_memory = stderr.contains("memory allocation of") || stderr.contains("MemoryError");
    match status.signal() {
        Some(_) if out_of_memory => format!(
            "{}: the worker ran out of its memory ceiling ({}, from --max-memory); raise --max-memory",
            item.input.display(),
            scenegrammar::limits::format_bytes(ceiling.unwrap_or(0) as usize)
        ),
        Some(sig) => format!("{}: the worker was killed by signal {sig}", item.input.display()),
        None => error_message(stderr).unwrap_or_else(|| {
            format!("{}: the worker failed with exit code {}", item.input.display(), status.code().unwrap_or(-1))
        }),
    }
}

/// The worker's `error: ...` lines, joined (the last one names the failure).
fn error_message(stderr: &str) -> Option<String> {
    let lines: Vec<&str> = stderr.lines().filter_map(|l| l.strip_prefix("error: ")).collect();
    if lines.is_empty() {
        let tail: Vec<&str> = stderr.lines().rev().take(3).collect();
        return (!tail.is_empty()).then(|| tail.into_iter().rev().collect::<Vec<_>>().join(" | "));
    }
    Some(lines.join("; "))
}

/// Waits for `pid`, killing its process group after `timeout`. Returns the raw wait
/// status, the child's rusage, and whether it was killed for time.
fn wait_with_timeout(pid: libc::pid_t, timeout: Duration) -> (i32, Option<libc::rusage>, bool) {
    let deadline = Instant::now() + timeout;
    let mut timed_out = false;
    let mut sleep = Duration::from_millis(2);
    loop {
        let mut status = 0;
        // SAFETY: plain syscalls on our own child; rusage is a POD written by the kernel.
        let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
        let flags = if timed_out { 0 } else { libc::WNOHANG };
        let r = unsafe { libc::wait4(pid, &mut status, flags, &mut ru) };
        if r == pid {
            return (status, Some(ru), timed_out);
        }
        if r < 0 {
            return (status, None, timed_out);
        }
        if Instant::now() >= deadline && !timed_out {
            // SAFETY: signals the worker's own process group (it was started with
            // process_group(0)), so its bridge subprocesses die with it.
            unsafe {
                libc::kill(-pid, libc::SIGKILL);
            }
            timed_out = true;
            continue;
        }
        std::thread::sleep(sleep);
        sleep = (sleep * 2).min(Duration::from_millis(50));
    }
}

struct Bar {
    mode: Progress,
    total: usize,
    skipped: usize,
    done: usize,
    failed: usize,
    started: Instant,
    drawn: bool,
}

impl Bar {
    fn file(&mut self, r: &FileRecord) {
        match r.status {
            Status::Done => self.done += 1,
            Status::Failed => self.failed += 1,
        }
        let finished = self.done + self.failed + self.skipped;
        let secs = self.started.elapsed().as_secs_f64();
        let attempted = self.done + self.failed;
        let rate = if secs > 0.0 { attempted as f64 / secs } else { 0.0 };
        let left = self.total - finished;
        let eta = if rate > 0.0 { format!("{:.0} s", left as f64 / rate) } else { "?".into() };
        match self.mode {
            Progress::Quiet => {}
            Progress::Lines => match r.status {
                Status::Done => eprintln!("[{finished}/{}] done {} ({:.2} s)", self.total, r.output.display(), r.seconds),
                Status::Failed => eprintln!("[{finished}/{}] FAILED {}", self.total, r.error.as_deref().unwrap_or("")),
            },
            Progress::Bar => {
                if r.status == Status::Failed {
                    eprint!("\r\x1b[2K");
                    eprintln!("FAILED {}", r.error.as_deref().unwrap_or(""));
                }
                let width = 30;
                let filled = finished * width / self.total.max(1);
                eprint!(
                    "\r\x1b[2K[{}{}] {finished}/{} done {} skipped {} failed {}  {rate:.2} files/s  ETA {eta}",
                    "#".repeat(filled),
                    "-".repeat(width - filled),
                    self.total,
                    self.done,
                    self.skipped,
                    self.failed
                );
                self.drawn = true;
            }
        }
    }

    fn finish(&self) {
        if self.drawn {
            eprintln!();
        }
    }
}
