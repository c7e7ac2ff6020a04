//! Flags and subcommands.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use scenegrammar::grammar::TermSwitch;
use scenegrammar::job::Method;
use scenegrammar::limits::{parse_bytes, Limits};
use scenegrammar::parse::UnknownThreshold;

/// Consistent, labeled scene hierarchies from raw 3D scenes, with a learned probabilistic
/// grammar (Liu et al. 2014).
///
/// Inputs may be USD stages (.usd, .usda, .usdc, .usdz; read through the usd-core bridge)
/// or leaves files (.json). Exit codes: 0 success, 1 failure, 2 bad usage or bad input.
/// `--version` also names the embedded grammars' ids and the usd-core the bridge uses.
#[derive(Debug, Parser)]
#[command(name = "scenegrammar", version, about, long_about)]
pub struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Python interpreter with usd-core, for USD inputs and outputs (default:
    /// $SCENEGRAMMAR_PYTHON, then the checkout's .venv, then python3).
    #[arg(long, global = true)]
    pub python: Option<PathBuf>,
    /// Treat the bridge's warnings about an input (a missing layer, a skipped mesh, an
    /// unauthored metersPerUnit) as errors: exit 2, nothing written.
    #[arg(long, global = true)]
    pub strict: bool,
    /// The UsdSemantics taxonomy annotations are read in (`semantics:labels:<NAME>`),
    /// beside `semantic:label` and Isaac's legacy `SemanticsAPI` of that semanticType.
    #[arg(long, global = true, value_name = "NAME", default_value = crate::bridge::DEFAULT_TAXONOMY)]
    pub taxonomy: String,
    /// Quiet: only results, warnings and errors; no progress or summary lines.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Verbose: also each usd-core bridge call, with what it ran and how long it took.
    #[arg(short, long, global = true)]
    pub verbose: bool,
    /// Machine-readable: the result, or the error, as one JSON object on stdout (see
    /// schemas/cli-result.schema.json); warnings and progress stay on stderr.
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print each leaf's 21-d shape descriptor and bounding box.
    Describe {
        /// A leaves file or USD stage.
        input: PathBuf,
    },
    /// Learn a grammar from annotated scenes.
    Train(TrainArgs),
    /// Inspect a grammar.
    Grammar {
        #[command(subcommand)]
        command: GrammarCommand,
    },
    /// Energy of a scene's annotated hierarchy under a grammar, term by term (Eq. 2-9).
    Energy {
        /// A grammar file or an embedded scene type.
        #[arg(long)]
        grammar: String,
        /// An annotated stage, a leaves file with a true hierarchy, or a leaves file
        /// followed by a hierarchy file.
        inputs: Vec<PathBuf>,
    },
    /// Parse a scene into a labeled hierarchy.
    Parse(ParseArgs),
    /// Score the methods on an annotated dataset (paper Sec. 6).
    Eval(EvalArgs),
    /// Draw a parse as a PNG, like the paper's Figure 10: a plan view coloured by object
    /// label, with group outlines, and the hierarchy as a tree (wrong labels in red when
    /// the scene is annotated).
    Render(RenderArgs),
    /// Fix labels of a parsed stage: `{prim path: label}` corrections applied to a new
    /// stage, which `train` learns from like any annotated stage.
    Correct(CorrectArgs),
    /// Write one self-contained HTML page over parsed stages or hierarchy files: a 3D view
    /// coloured by label, the hierarchy as a tree, and every node least confident first
    /// (see docs/pipeline.md, "Review").
    Review(ReviewArgs),
    /// Print speed and memory figures of the descriptors and the parser.
    Bench(BenchArgs),
    /// Convert many stages into labeled stages, resumably (see docs/batch.md).
    Batch(BatchArgs),
    /// A batch's files, one JSON line each on stdin (internal: `batch` runs it as a child
    /// process per worker).
    #[command(hide = true)]
    BatchWorker(WorkerArgs),
}

#[derive(Debug, Subcommand)]
pub enum GrammarCommand {
    /// The rules with their probabilities, like the paper's Figure 4a.
    Show {
        /// Grammar file, or the name of an embedded default (bedroom, classroom, library,
        /// living_room, kitchen, office, bathroom).
        grammar: String,
    },
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Annotated USD stages, leaves files with a true hierarchy, folders of them, or
    /// dataset manifests (manifest.json).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output grammar file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Use only scenes of this type (the axiom) when a collection mixes types.
    #[arg(long)]
    pub scene_type: Option<String>,
    /// Learn the flat baseline grammar (annotations flattened to axiom → objects).
    #[arg(long)]
    pub flat: bool,
    /// Do not calibrate confidence: by default every training scene is parsed once by a
    /// grammar learned from the others (five folds), and the temperatures that make its
    /// nodes' confidences right are stored in the grammar.
    #[arg(long)]
    pub no_calibrate: bool,
    #[command(flatten)]
    pub learning: LearningArgs,
}

/// Every learning constant (defaults as in the paper where it gives one).
#[derive(Debug, Args)]
pub struct LearningArgs {
    /// Seed of the per-leaf point sampling.
    #[arg(long, default_value_t = 0)]
    pub sample_seed: u64,
    /// Additive smoothing of cardinality distributions.
    #[arg(long, default_value_t = 0.5)]
    pub cardinality_alpha: f64,
    /// Additive smoothing of an object's probability of being split into parts.
    #[arg(long, default_value_t = 0.5)]
    pub split_alpha: f64,
    /// Geometry deviation floor, as a share of each feature's spread over all nodes.
    #[arg(long, default_value_t = 0.05)]
    pub geometry_std_floor: f64,
    /// Vertical layout bandwidth in metres (paper: 0.075).
    #[arg(long, default_value_t = 0.075)]
    pub vertical_bandwidth: f64,
    /// Ground-plane bandwidth factor of the smaller box diagonal (paper: 0.2).
    #[arg(long, default_value_t = 0.2)]
    pub ground_bandwidth_factor: f64,
    /// Overlap-ratio bandwidth.
    #[arg(long, default_value_t = 0.05)]
    pub overlap_bandwidth: f64,
    /// Floor of each per-dimension layout density.
    #[arg(long, default_value_t = 1e-3)]
    pub spatial_floor: f64,
    /// Share of in-vocabulary object area of held-out training scenes that the learned
    /// `unknown` threshold may leave unknown.
    #[arg(long, default_value_t = 0.005, value_parser = parse_share)]
    pub unknown_false_rate: f64,
    /// Most components of each label's shape density, chosen by BIC (each of at least 8
    /// training nodes); 1 is the paper's one Gaussian per label.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub geometry_components: u32,
    /// Allow for author scale: each label's shape density is taken at the best author
    /// scale 0.7-1.5, at the cost of a prior of this σ on its log (the embedded grammars:
    /// 0.2); `off` scores absolute sizes, as the paper does, and tells labels apart by
    /// size alone.
    #[arg(long, default_value = "off", value_parser = parse_author_scale_sigma)]
    pub author_scale_sigma: AuthorScaleSigma,
}

/// `--author-scale-sigma`: a positive σ, or `None` for `off`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AuthorScaleSigma(pub Option<f64>);

/// `eval --input-hierarchy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InputHierarchyArg {
    /// None: each scene as a flattened soup of meshes.
    Ignore,
    /// The stage's own.
    Use,
    /// Random groupings of the meshes.
    Shuffled,
}

/// The search's flags, shared by `parse` and `eval` (an evaluation parses as `parse` does).
#[derive(Debug, Args)]
pub struct SearchArgs {
    /// Candidate beam width per seed leaf and size (paper: c = 5).
    #[arg(long, default_value_t = 5)]
    pub candidates: usize,
    /// Keep at most this many states per candidate; 0 keeps all.
    #[arg(long, default_value_t = scenegrammar::parse::dp::DEFAULT_LABEL_BEAM)]
    pub label_beam: usize,
    /// Log-likelihood margin (nats) by which shape must prefer an architecture label over
    /// every furniture label, or a loose-only label over every group member's, before a
    /// leaf skips the search as architecture or a loose object; `inf` off.
    #[arg(long, default_value_t = scenegrammar::parse::dp::DEFAULT_LOOSE_MARGIN)]
    pub loose_margin: f64,
    /// Propose no object-level groupings from the parts' geometry (touching, contained and
    /// repeated meshes) beside the paper's candidates.
    #[arg(long)]
    pub no_object_proposals: bool,
    /// Keep the DP's parse as it is: by default a local search on the same energy moves
    /// meshes and objects between objects and groups while that lowers it.
    #[arg(long)]
    pub no_refine: bool,
    /// Let the search give a node any number of children: by default it keeps no node with
    /// more than twice, plus four, the most children its label had in training.
    #[arg(long)]
    pub unbounded_children: bool,
    /// With several grammars (`auto`), parse each room in full with only this many: those
    /// whose shapes explain its meshes best (no parse); 0 parses it in full with every one.
    #[arg(long, default_value_t = scenegrammar::parse::select::DEFAULT_SHORTLIST)]
    pub shortlist: usize,
    /// Of those, parse a grammar past the best-ranked one only while its shape score
    /// trails the best's by less than this many nats a mesh, or `off` (docs/algorithm.md,
    /// "A shortlist of grammars").
    #[arg(long, default_value_t = scenegrammar::parse::select::DEFAULT_SHORTLIST_MARGIN, value_parser = parse_shortlist_margin)]
    pub shortlist_margin: f64,
    /// Leave an object `unknown` when its label's log-likelihood beats the grammar's null
    /// model by less than this many nats: `learned` (the grammar's, chosen on held-out
    /// training scenes), `off`, or a number. Objects the parse gives the grammar's own
    /// `unknown` label (learned from objects annotated so) are unknown in any case.
    #[arg(long, default_value = "learned", value_parser = parse_unknown_threshold)]
    pub unknown_threshold: UnknownThreshold,
    /// Switch an energy term off (the ablation of paper Figure 12).
    #[arg(long, value_enum)]
    pub disable_term: Vec<TermSwitch>,
}

#[derive(Debug, Args)]
pub struct ParseArgs {
    /// A USD stage or a leaves file.
    pub input: PathBuf,
    /// Output: a USD stage (.usda, .usdc, .usdz) or a hierarchy file (.json).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A grammar file, an embedded scene type, or `auto` (the embedded grammars: each room
    /// of the stage gets the one whose parse of it has the lowest energy, objects left
    /// unknown counted at its null model's, of those `--shortlist` keeps; the default
    /// without --scene-type).
    #[arg(long)]
    pub grammar: Option<String>,
    /// Scene type for the embedded grammars; without it, the type whose parse has the
    /// lowest energy, room by room.
    #[arg(long, conflicts_with = "grammar")]
    pub scene_type: Option<String>,
    /// Parsing method.
    #[arg(long, value_enum, default_value_t = Method::Hierarchical)]
    pub method: Method,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Ignore the input's prim hierarchy: by default the meshes below each prim are
    /// proposed as a group (soft evidence, weighed by the energy like any candidate).
    #[arg(long)]
    pub ignore_input_hierarchy: bool,
    /// Write every node whose confidence (the probability that its label, and a group's
    /// membership, is right) is below P as `unknown`, its meshes kept where they are.
    #[arg(long, value_name = "P", value_parser = parse_probability)]
    pub min_confidence: Option<f64>,
    /// Record wall-clock timing in the hierarchy file (makes outputs differ run to run).
    #[arg(long)]
    pub timing: bool,
    /// Write a USD output that names no input layer (the composed result, flattened), so
    /// it can move without its input; by default it sublayers the input by relative path.
    #[arg(long)]
    pub self_contained: bool,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Per-file limits: a file over one stops early with exit 2, naming the limit.
#[derive(Debug, Clone, Args)]
pub struct LimitArgs {
    /// Most meshes in one file (each point instance counts as a mesh).
    #[arg(long, default_value_t = Limits::default().max_meshes)]
    pub max_meshes: usize,
    /// Most triangles in one file.
    #[arg(long, default_value_t = Limits::default().max_triangles)]
    pub max_triangles: usize,
    /// Most point instances in one file.
    #[arg(long, default_value_t = Limits::default().max_instances)]
    pub max_instances: usize,
    /// Deepest prim hierarchy.
    #[arg(long, default_value_t = Limits::default().max_depth)]
    pub max_depth: usize,
    /// Most memory one parse may hold (bytes, or with a K, M or G suffix).
    #[arg(long, default_value = "4G", value_parser = parse_bytes)]
    pub max_memory: usize,
}

impl LimitArgs {
    /// The engine's limits.
    pub fn limits(&self) -> Limits {
        Limits {
            max_meshes: self.max_meshes,
            max_triangles: self.max_triangles,
            max_instances: self.max_instances,
            max_depth: self.max_depth,
            max_memory: self.max_memory,
        }
    }
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Fewer repetitions and sizes, for a quick look.
    #[arg(long)]
    pub quick: bool,
    /// Annotated clean rooms to assemble parse-benchmark scenes from.
    #[arg(long, default_value = "datasets/bedroom")]
    pub clean: PathBuf,
    /// Annotated over-segmented rooms to assemble parse-benchmark scenes from.
    #[arg(long, default_value = "datasets/bedroom-overseg")]
    pub overseg: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProtocolArg {
    /// Leave one out: each scene parsed with a grammar trained on the others.
    Loo,
    /// A seeded train/test split.
    Split,
    /// k-fold cross-validation (`--folds`, seeded): every scene parsed once.
    Kfold,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Annotated scenes: a dataset folder or manifest, stages or leaves files.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Protocol.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Loo)]
    pub protocol: ProtocolArg,
    /// Share of scenes parsed, with --protocol split.
    #[arg(long, default_value_t = 0.3)]
    pub test_share: f64,
    /// Folds, with --protocol kfold.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Methods to compare.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Method::Hierarchical, Method::Flat, Method::ShapeOnly])]
    pub methods: Vec<Method>,
    /// Share of the training scenes used (paper Figure 11).
    #[arg(long, default_value_t = 1.0)]
    pub train_fraction: f64,
    /// Seed of splits and training subsets.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Train on these scenes instead (cross-dataset transfer, paper Sec. 6.3); every
    /// input scene is then parsed.
    #[arg(long, num_args = 1..)]
    pub train: Vec<PathBuf>,
    /// Label mapping applied before scoring: a JSON object {"our_label": "their_label"}.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Parse every input scene with this grammar, without training: a grammar file, an
    /// embedded scene type, or `auto` (the embedded grammars, the lowest energy wins, as
    /// `parse` chooses; the share of scene types chosen right is reported).
    #[arg(long, conflicts_with = "train")]
    pub grammar: Option<String>,
    /// With --grammar: parse every scene once per seed of the per-leaf point sampling
    /// (instead of the grammar's own seed) and pool the scores, so a figure carries the
    /// descriptors' sampling noise, not one draw of it (docs/algorithm.md, "Evaluation").
    #[arg(long, value_delimiter = ',', requires = "grammar", value_name = "SEED")]
    pub sample_seeds: Vec<u64>,
    /// Treat this object label as outside the vocabulary (repeatable): its objects are
    /// removed from the training scenes and annotated `unknown` in the test scenes, to
    /// measure how much of them the parse leaves unknown.
    #[arg(long, value_name = "LABEL")]
    pub out_of_vocabulary: Vec<String>,
    /// What the parse is given of each scene's prim hierarchy: none (an annotated stage's
    /// hierarchy is its truth), the stage's own (one Xform per object and group), or a
    /// random one, to check that a meaningless hierarchy costs nothing.
    #[arg(long, value_enum, default_value_t = InputHierarchyArg::Ignore)]
    pub input_hierarchy: InputHierarchyArg,
    #[command(flatten)]
    pub learning: LearningArgs,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The leaves file or USD stage the hierarchy was parsed from.
    pub scene: PathBuf,
    /// The hierarchy file (from `parse -o h.json`).
    pub hierarchy: PathBuf,
    /// Output picture (.png).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Approximate width of the picture in pixels.
    #[arg(long, default_value_t = 1600)]
    pub width: u32,
    /// Do not mark wrong labels red, even when the scene is annotated.
    #[arg(long)]
    pub no_truth: bool,
}

#[derive(Debug, Args)]
pub struct CorrectArgs {
    /// A parsed stage (the USD output of `parse` or `batch`, or of an earlier `correct`).
    pub stage: PathBuf,
    /// A JSON object of prim paths to their right labels (schemas/corrections.schema.json).
    pub corrections: PathBuf,
    /// Output stage (.usda, .usdc, .usd); it sublayers the input.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write the composed result flattened, naming no input layer.
    #[arg(long)]
    pub self_contained: bool,
}

#[derive(Debug, Args)]
pub struct ReviewArgs {
    /// Parsed stages (USD outputs of `parse` or `batch`), hierarchy files (`parse -o
    /// h.json`), or folders searched for both.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output page (.html).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A folder holding the stages or leaves files the hierarchy files were parsed from
    /// (found by scene id; the hierarchy file's own folder is searched first).
    #[arg(long, value_name = "DIR")]
    pub scenes: Vec<PathBuf>,
    /// The page's title.
    #[arg(long)]
    pub title: Option<String>,
    /// Simplify the geometry shown (vertex clustering) above this many triangles in all.
    #[arg(long, default_value_t = 500_000)]
    pub max_triangles: u64,
}

/// `learned`, `off` or a finite number of nats.
fn parse_unknown_threshold(v: &str) -> Result<UnknownThreshold, String> {
    match v {
        "learned" => Ok(UnknownThreshold::Learned),
        "off" => Ok(UnknownThreshold::Off),
        _ => match v.parse::<f64>() {
            Ok(t) if t.is_finite() => Ok(UnknownThreshold::At(t)),
            _ => Err(format!("{v:?} is not `learned`, `off` or a finite number")),
        },
    }
}

/// A margin in nats a mesh, at least 0, or `off` (infinite: no margin).
fn parse_shortlist_margin(v: &str) -> Result<f64, String> {
    off_or_number(v, |m| m >= 0.0, "a number of nats, at least 0").map(|m| m.unwrap_or(f64::INFINITY))
}

/// A positive σ, or `off`.
fn parse_author_scale_sigma(v: &str) -> Result<AuthorScaleSigma, String> {
    off_or_number(v, |s| s > 0.0, "a positive number").map(AuthorScaleSigma)
}

/// `None` for `off`, else a finite number that `accept`s; `what` names what is accepted.
fn off_or_number(v: &str, accept: fn(f64) -> bool, what: &str) -> Result<Option<f64>, String> {
    match v {
        "off" => Ok(None),
        _ => match v.parse::<f64>() {
            Ok(x) if x.is_finite() && accept(x) => Ok(Some(x)),
            _ => Err(format!("{v:?} is not `off` or {what}")),
        },
    }
}

/// A probability in [0, 1].
pub(super) fn parse_probability(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        _ => Err(format!("{v:?} is not a probability in [0, 1]")),
    }
}

/// A share in [0, 1).
fn parse_share(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(s) if (0.0..1.0).contains(&s) => Ok(s),
        _ => Err(format!("{v:?} is not a share in [0, 1)")),
    }
}

/// Output format of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// Text USD.
    Usda,
    /// Binary USD.
    Usdc,
    /// A usdz package.
    Usdz,
}

#[derive(Debug, Args)]
pub struct BatchArgs {
    /// USD stages, folders (searched recursively for .usd/.usda/.usdc/.usdz) and manifests
    /// (a dataset manifest.json, or a .txt/.list file with one path per line).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder: each output mirrors its input's path relative to its folder or manifest.
    #[arg(short = 'o', long, visible_alias = "output")]
    pub out: PathBuf,
    /// Grammar: a grammar file, the name of an embedded grammar (bedroom, classroom,
    /// library), or `auto` (the embedded grammars, the lowest energy wins, as `parse`
    /// chooses).
    #[arg(long, default_value = "auto")]
    pub grammar: String,
    /// Parsing method.
    #[arg(long, value_enum, default_value_t = Method::Hierarchical)]
    pub method: Method,
    /// Output stage format.
    #[arg(long, value_enum, default_value_t = FormatArg::Usda)]
    pub format: FormatArg,
    /// Keep only files whose relative path matches (`*`, `?`, `**`; repeatable).
    #[arg(long)]
    pub include: Vec<String>,
    /// Drop files whose relative path matches (repeatable).
    #[arg(long)]
    pub exclude: Vec<String>,
    /// Files converted at once (default: all cores); each parse gets cores / jobs threads.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Per-file wall-clock limit in seconds; a file over it is killed and fails.
    #[arg(long, default_value_t = 600.0)]
    pub timeout: f64,
    /// Per-file size limit (bytes, or with a K/M/G suffix); larger inputs fail unopened.
    #[arg(long, default_value = "2G")]
    pub max_size: String,
    /// Report to append to (default: OUT/batch-report.jsonl).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Quarantine a file that failed this many times in a row with the same input and
    /// options: later runs leave it, and say so, rather than fail it again (0: no limit).
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub max_attempts: usize,
    /// Only these 1-based positions of the discovered list, e.g. `1-25` (render-farm chunks).
    #[arg(long)]
    pub items: Option<String>,
    /// List what would be done, convert nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run on Dask distributed: a scheduler address (tcp://host:8786) or `local` for a
    /// LocalCluster, through the Python package with the engine in-process.
    #[arg(long, value_name = "ADDRESS")]
    pub dask: Option<String>,
    /// Outputs that name no input layer (see `parse --self-contained`).
    #[arg(long)]
    pub self_contained: bool,
    /// As `parse --min-confidence`: every node below P is written `unknown`.
    #[arg(long, value_name = "P", value_parser = parse_probability)]
    pub min_confidence: Option<f64>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

#[derive(Debug, Args)]
pub struct WorkerArgs {
    /// As `batch --grammar`.
    #[arg(long, default_value = "auto")]
    pub grammar: String,
    /// Parsing method.
    #[arg(long, value_enum, default_value_t = Method::Hierarchical)]
    pub method: Method,
    /// As `batch --self-contained`.
    #[arg(long)]
    pub self_contained: bool,
    /// As `batch --min-confidence`.
    #[arg(long, value_name = "P", value_parser = parse_probability)]
    pub min_confidence: Option<f64>,
    #[command(flatten)]
    pub limits: LimitArgs,
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::{Cli, Command};

    #[test]
    fn the_shortlist_margin_defaults_to_the_engine_s_and_takes_off() {
        let margin = |extra: &[&str]| {
            let argv = [&["scenegrammar", "parse", "in.usda", "-o", "out.usda"], extra].concat();
            match Cli::try_parse_from(argv).expect("parses").command {
                Command::Parse(a) => a.search.shortlist_margin,
                _ => unreachable!(),
            }
        };
        assert_eq!(margin(&[]), scenegrammar::parse::select::DEFAULT_SHORTLIST_MARGIN);
        assert_eq!(margin(&["--shortlist-margin", "off"]), f64::INFINITY);
        assert_eq!(margin(&["--shortlist-margin", "1.5"]), 1.5);
        assert!(Cli::try_parse_from(["scenegrammar", "parse", "in.usda", "-o", "o.usda", "--shortlist-margin", "-1"]).is_err());
    }

    #[test]
    fn the_author_scale_sigma_defaults_to_the_engine_s_and_takes_a_number() {
        let sigma = |extra: &[&str]| {
            let argv = [&["scenegrammar", "train", "scenes/", "-o", "g.json"], extra].concat();
            match Cli::try_parse_from(argv).expect("parses").command {
                Command::Train(a) => a.learning.author_scale_sigma.0,
                _ => unreachable!(),
            }
        };
        assert_eq!(sigma(&[]), scenegrammar::grammar::LearnOptions::default().author_scale_sigma);
        assert_eq!(sigma(&["--author-scale-sigma", "off"]), None);
        assert_eq!(sigma(&["--author-scale-sigma", "0.3"]), Some(0.3));
        assert!(Cli::try_parse_from(["scenegrammar", "train", "s/", "-o", "g.json", "--author-scale-sigma", "0"]).is_err());
    }
}
