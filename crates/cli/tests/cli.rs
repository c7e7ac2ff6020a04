//! The `scenegrammar` binary's contract with its users: exit codes (0 success, 2 bad
//! input), messages that name the file and the problem, no panics, no partial outputs,
//! byte-identical outputs across runs. Runs the real binary on the fixtures in
//! `tests/fixtures/`; the tests that need the usd-core bridge skip when `.venv` is absent.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Every malformed leaves file and the fragment its error must contain (also listed in
/// `tests/fixtures/bad/README.md`).
const BAD_LEAVES: &[(&str, &str)] = &[
    ("leaves_bad_up_axis.json", r#"at source.up_axis: must be "Y" or "Z", got "X""#),
    ("leaves_coordinate_too_large.json", "at leaves[0].points[3]: coordinate 1e308 m is beyond ±1e7 m"),
    ("leaves_duplicate_leaf_id.json", r#"at leaves[1].id: duplicate leaf id "/room/mesh_1""#),
    ("leaves_empty_file.json", "not valid JSON: EOF while parsing"),
    ("leaves_empty_leaves.json", "at leaves: no leaves"),
    ("leaves_empty_mesh.json", r#"at leaves[0].triangles: leaf "/room/mesh_1" has an empty mesh"#),
    ("leaves_huge_number.json", "not valid JSON: number out of range"),
    ("leaves_infinite_coordinate.json", "a NaN or infinite number"),
    ("leaves_missing_format.json", "at format: missing field"),
    ("leaves_nan_coordinate.json", "a NaN or infinite number: every coordinate must be finite"),
    ("leaves_negative_area.json", "at leaves[0].area_m2: must be a finite non-negative number"),
    ("leaves_negative_triangle_index.json", "at leaves[0].triangles[1]: invalid value"),
    ("leaves_node_with_children_and_leaves.json", r#"at truth: node "bedroom" must have either non-empty children"#),
    ("leaves_not_json.json", "at line 1 column 2: not valid JSON"),
    ("leaves_points_not_triples.json", "at leaves[0].points: length 8 is not a multiple of 3"),
    ("leaves_top_level_array.json", "at $: expected a JSON object"),
    ("leaves_triangle_index_out_of_range.json", "at leaves[0].triangles[2]: vertex index 3 out of range"),
    ("leaves_triangles_not_triples.json", "at leaves[0].triangles: length 2 is not a multiple of 3"),
    ("leaves_truncated.json", "not valid JSON: EOF while parsing"),
    ("leaves_truth_empty_children.json", r#"at truth: node "bedroom" must have either non-empty children"#),
    ("leaves_truth_control_character_label.json", r#"at truth.label: "bed\u{7}room" holds a control character"#),
    ("leaves_truth_empty_label.json", "at truth.label: is empty"),
    ("leaves_truth_leaf_twice.json", r#"at truth.children[1].leaves[0]: leaf "/room/mesh_1" appears twice"#),
    ("leaves_truth_missing_leaf.json", "at truth: 1 of 2 leaves are not in the hierarchy"),
    ("leaves_truth_unknown_leaf.json", r#"at truth.children[1].leaves[0]: unknown leaf id "/room/ghost""#),
    ("leaves_unknown_field.json", "at leaves[0].normals: unknown field"),
    ("leaves_unknown_format_version.json", r#"format "scenegrammar.leaves/2" is not "scenegrammar.leaves/1""#),
    ("leaves_wrong_kind_of_file.json", r#"format "scenegrammar.hierarchy/1" is not "scenegrammar.leaves/1""#),
    ("leaves_wrong_type_points.json", "at leaves[0].points: invalid type: string"),
    ("leaves_zero_meters_per_unit.json", "at source.meters_per_unit: must be a positive number"),
];

/// Every malformed grammar file and the fragment its error must contain.
const BAD_GRAMMARS: &[(&str, &str)] = &[
    ("grammar_axiom_not_axiom_kind.json", r#"axiom "bedside" is not of kind axiom"#),
    ("grammar_cardinality_zero.json", "rules[1]: cardinality probability 0 out of range"),
    ("grammar_control_character_label.json", r#"labels[2]: label "night\u{1b}[2Jstand" holds a control character"#),
    ("grammar_duplicate_label.json", r#"labels[3]: duplicate label "nightstand""#),
    ("grammar_exemplar_wrong_length.json", "at spatial[0].exemplars[0]: too many values"),
    ("grammar_format_1.json", r#"format "scenegrammar.grammar/1" records no descriptor id"#),
    ("grammar_leaves_file_instead.json", r#"format "scenegrammar.leaves/1" is not "scenegrammar.grammar/2""#),
    ("grammar_missing_geometry.json", "3 geometry attributes for 4 labels"),
    ("grammar_other_descriptor.json", r#"learned with descriptor "0000000000000000", but this build computes descriptor"#),
    ("grammar_probability_out_of_range.json", "rules[1]: p_nt 1.5 out of range"),
    ("grammar_recursive.json", "recursive rules through"),
    ("grammar_unknown_label.json", r#"rules[1].rhs: unknown label "lava_lamp""#),
    ("grammar_unknown_option.json", "at options.beam_width: unknown field"),
    ("grammar_wrong_descriptor_length.json", "geometry[2]: mean and std need 21 values"),
    ("grammar_wrong_version.json", r#"format "scenegrammar.grammar/99" is not "scenegrammar.grammar/2""#),
    ("grammar_zero_bandwidth.json", "spatial[0]: exemplars must be finite and bandwidths positive"),
];

/// The checkout: fixtures, examples and schemas are shared with the Python tests.
fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn fixture(rel: &str) -> PathBuf {
    repo().join("tests/fixtures").join(rel)
}

fn two_boxes() -> PathBuf {
    fixture("leaves/two_boxes.leaves.json")
}

fn tiny_bedroom() -> PathBuf {
    fixture("leaves/tiny_bedroom.leaves.json")
}

fn minimal_grammar() -> PathBuf {
    fixture("grammars/minimal_bedroom.grammar.json")
}

/// Runs the binary in `cwd` (the repo by default, so relative paths in messages are short).
fn run_in(cwd: &Path, args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scenegrammar")).args(args).current_dir(cwd).output().expect("the binary starts")
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_ref()).collect();
    run_in(&repo(), &args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Asserts the bad-input contract: exit 2, one `error: ` message naming `file` and
/// containing `fragment`, no panic. Returns stderr for further checks.
fn assert_bad_input(o: &Output, file: &str, fragment: &str, what: &str) -> String {
    let err = stderr(o);
    assert!(!err.contains("panicked"), "{what}: panicked:\n{err}");
    assert_eq!(o.status.code(), Some(2), "{what}: exit code\n{err}");
    assert!(err.starts_with("error: "), "{what}: stderr must start with `error: `:\n{err}");
    assert!(err.contains(file), "{what}: message must name {file}:\n{err}");
    assert!(err.contains(fragment), "{what}: message must contain {fragment:?}:\n{err}");
    err
}

fn assert_success(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: exit {:?}\n{}", o.status.code(), stderr(o));
}

/// The usd-core bridge of the checkout, if `scripts/setup` has made it.
/// An executable found on PATH.
fn which(name: &str) -> Result<PathBuf, ()> {
    let path = std::env::var_os("PATH").ok_or(())?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file()).ok_or(())
}

fn bridge_available() -> bool {
    let ok = repo().join(".venv/bin/python").is_file();
    if !ok {
        eprintln!("skipped: no .venv with usd-core (run scripts/setup)");
    }
    ok
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

#[test]
fn every_bad_leaves_file_is_refused_by_describe_with_exit_2() {
    for (name, fragment) in BAD_LEAVES {
        let rel = format!("tests/fixtures/bad/{name}");
        let o = run(&[&"describe", &rel]);
        assert_bad_input(&o, &rel, fragment, name);
        assert!(stdout(&o).is_empty(), "{name}: nothing on stdout for a refused file");
    }
}

#[test]
fn every_bad_leaves_file_is_refused_by_parse_without_an_output_file() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, fragment) in BAD_LEAVES {
        let rel = format!("tests/fixtures/bad/{name}");
        let out = tmp.path().join("h.json");
        let o = run(&[&"parse", &rel, &"--scene-type", &"bedroom", &"-o", &out]);
        assert_bad_input(&o, &rel, fragment, name);
    }
    assert!(files_in(tmp.path()).is_empty(), "no output, partial or temporary, is left: {:?}", files_in(tmp.path()));
}

#[test]
fn every_bad_grammar_file_is_refused_by_grammar_show_with_exit_2() {
    for (name, fragment) in BAD_GRAMMARS {
        let rel = format!("tests/fixtures/bad/{name}");
        let o = run(&[&"grammar", &"show", &rel]);
        assert_bad_input(&o, &rel, fragment, name);
    }
}

/// Regression: `JobError`'s transparent variants hid the grammar error from the chain, so
/// a bad `--grammar` file exited 1 (failure) instead of 2 (bad input).
#[test]
fn bad_grammar_file_given_to_parse_exits_2_not_1() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("h.json");
    for (name, fragment) in BAD_GRAMMARS {
        let rel = format!("tests/fixtures/bad/{name}");
        let o = run(&[&"parse", &two_boxes(), &"--grammar", &rel, &"-o", &out]);
        assert_bad_input(&o, &rel, fragment, name);
        assert!(!out.exists(), "{name}: no output");
    }
}

#[test]
fn the_bad_fixture_tables_and_the_folder_agree() {
    let dir = fixture("bad");
    let listed: Vec<&str> = BAD_LEAVES.iter().chain(BAD_GRAMMARS).map(|(n, _)| *n).collect();
    let on_disk: Vec<String> = files_in(&dir).into_iter().filter(|n| n.ends_with(".json")).collect();
    let mut sorted = listed.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, on_disk, "every file in tests/fixtures/bad/ has a row in this test, and no row lacks its file");
    assert!(BAD_LEAVES.len() >= 12 && BAD_GRAMMARS.len() >= 4);
    // README rows read `| `file` | defect | `fragment` |`.
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    let rows: Vec<(String, String)> = readme
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(|c| c.trim()).collect();
            (cells[0].trim_matches('`').to_owned(), cells[cells.len() - 1].trim_matches('`').to_owned())
        })
        .collect();
    let table: Vec<(String, String)> =
        BAD_LEAVES.iter().chain(BAD_GRAMMARS).map(|(n, f)| ((*n).to_owned(), (*f).to_owned())).collect();
    assert_eq!(rows, table, "tests/fixtures/bad/README.md lists the same files and fragments, in the same order");
}

#[test]
fn every_bad_file_is_tiny() {
    for name in files_in(&fixture("bad")).into_iter().filter(|n| n.ends_with(".json")) {
        let len = std::fs::metadata(fixture("bad").join(&name)).unwrap().len();
        let limit = if name.starts_with("grammar_") { 8_000 } else { 2_000 };
        assert!(len <= limit, "{name} is {len} bytes; a defect fixture should show one defect at a glance");
    }
}

/// Regression: I/O errors were printed twice (`cannot read: Is a directory (os error 21):
/// Is a directory (os error 21)`), once in the message and once from the error chain.
#[test]
fn io_errors_are_printed_once() {
    let o = run(&[&"describe", &"tests/fixtures"]);
    let err = assert_bad_input(&o, "tests/fixtures", "cannot read", "a folder given as a leaves file");
    assert_eq!(err.matches("os error").count(), 1, "{err}");
}

#[test]
fn help_and_version() {
    let o = run(&[&"--help"]);
    assert_success(&o, "--help");
    let help = stdout(&o);
    for command in ["parse", "train", "describe", "energy", "grammar"] {
        assert!(help.contains(command), "--help lists {command}:\n{help}");
    }
    assert!(help.contains("Exit codes"), "--help documents the exit codes");
    let o = run(&[&"-V"]);
    assert_success(&o, "-V");
    assert_eq!(stdout(&o).trim(), format!("scenegrammar {}", env!("CARGO_PKG_VERSION")));
    let o = run(&[&"parse", &"--help"]);
    assert_success(&o, "parse --help");
}

#[test]
fn bad_usage_exits_2() {
    for args in [&["frobnicate"][..], &["parse"], &["describe"], &["parse", "x.json", "-o", "y.json", "--method", "magic"]] {
        let args: Vec<&dyn AsRef<std::ffi::OsStr>> = args.iter().map(|a| a as &dyn AsRef<std::ffi::OsStr>).collect();
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{:?}\n{}", o.status, stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn describe_prints_a_row_per_leaf() {
    let o = run(&[&"describe", &two_boxes()]);
    assert_success(&o, "describe");
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 1 + 2, "a header and one row per leaf:\n{out}");
    assert!(lines[0].starts_with("leaf") && lines[0].contains("zmin") && lines[0].contains("h3"), "{}", lines[0]);
    for (line, (id, area)) in lines[1..].iter().zip([("/room/cube", "1.5000"), ("/room/slab", "1.7500")]) {
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cells[0], id);
        assert_eq!(cells[1], area, "area in m²");
        assert_eq!(cells.len(), 2 + 2 + 21, "id, area, box min, box max and 21 features: {line}");
    }
}

#[test]
fn describe_json_parses_and_has_21_features_per_leaf() {
    let o = run(&[&"describe", &"--json", &two_boxes()]);
    assert_success(&o, "describe --json");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("describe --json prints JSON");
    assert_eq!(v["scene_id"], "two_boxes");
    let leaves = v["leaves"].as_array().unwrap();
    assert_eq!(leaves.iter().map(|l| l["id"].as_str().unwrap()).collect::<Vec<_>>(), ["/room/cube", "/room/slab"]);
    for l in leaves {
        let d = l["descriptor"].as_object().unwrap();
        assert_eq!(d.len(), 21);
        assert!(d.values().all(|x| x.as_f64().is_some_and(f64::is_finite)), "{d:?}");
    }
    // The slab spans x 1..2, y 0..0.5, z 0..0.25 (hand-written fixture).
    assert_eq!(leaves[1]["aabb"]["min"], serde_json::json!([1.0, 0.0, 0.0]));
    assert_eq!(leaves[1]["aabb"]["max"], serde_json::json!([2.0, 0.5, 0.25]));
    assert_eq!(leaves[1]["area_m2"], 1.75);
}

fn leaf_ids(node: &serde_json::Value, out: &mut Vec<String>) {
    if let Some(leaves) = node["leaves"].as_array() {
        out.extend(leaves.iter().map(|l| l.as_str().unwrap().to_owned()));
    }
    for c in node["children"].as_array().into_iter().flatten() {
        leaf_ids(c, out);
    }
}

#[test]
fn parse_a_leaves_file_to_a_hierarchy_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("tiny.hierarchy.json");
    let o = run(&[&"parse", &tiny_bedroom(), &"--scene-type", &"bedroom", &"-o", &out]);
    assert_success(&o, "parse");
    let h: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(h["format"], "scenegrammar.hierarchy/1");
    assert_eq!(h["scene_id"], "tiny_bedroom");
    assert_eq!(h["method"], "hierarchical");
    assert_eq!(h["root"]["label"], "bedroom");
    assert!(h["energy"]["total"].as_f64().is_some_and(f64::is_finite));
    assert!(h.get("timing").is_none(), "no timing unless asked for");
    let mut ids = Vec::new();
    leaf_ids(&h["root"], &mut ids);
    ids.sort();
    let leaves: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(tiny_bedroom()).unwrap()).unwrap();
    let mut expected: Vec<String> =
        leaves["leaves"].as_array().unwrap().iter().map(|l| l["id"].as_str().unwrap().to_owned()).collect();
    expected.sort();
    assert_eq!(ids, expected, "every leaf exactly once");
    assert_eq!(files_in(tmp.path()), ["tiny.hierarchy.json"], "no temporary file left behind");
}

/// The tiny bedroom twice, 20 m apart, each on a floor of its own with a wall along it:
/// a floor of two rooms, as a leaves file.
fn tiny_house(dir: &Path) -> PathBuf {
    use scenegrammar::interchange::leaves;
    use scenegrammar::mesh::primitives::cuboid;
    let room = leaves::read(&tiny_bedroom()).unwrap();
    let mut house = room.clone();
    house.id = "tiny_house".into();
    house.leaves.clear();
    house.truth = None;
    let bounds = room.leaves.iter().map(|l| l.mesh.aabb()).reduce(|a, b| a.union(&b)).unwrap();
    for k in 0..2 {
        let shift = glam::DVec3::new(20.0 * k as f64, 0.0, 0.0);
        for leaf in &room.leaves {
            let mut leaf = leaf.clone();
            leaf.id = format!("/house/room_{k}{}", leaf.id);
            leaf.mesh.points_world.iter_mut().for_each(|p| *p += shift);
            house.leaves.push(leaf);
        }
        let (lo, hi) =
            (bounds.min + shift - glam::DVec3::new(1.0, 1.0, 0.0), bounds.max + shift + glam::DVec3::new(1.0, 1.0, 0.0));
        let floor = cuboid(glam::DVec3::new(lo.x, lo.y, bounds.min.z - 0.1), glam::DVec3::new(hi.x, hi.y, bounds.min.z));
        let wall = cuboid(glam::DVec3::new(lo.x, hi.y, bounds.min.z), glam::DVec3::new(hi.x, hi.y + 0.15, bounds.min.z + 2.5));
        for (name, mesh) in [("floor", floor), ("wall", wall)] {
            house.leaves.push(scenegrammar::scene::Leaf { id: format!("/house/room_{k}/{name}"), area_m2: mesh.area_m2(), mesh });
        }
    }
    let file = dir.join("tiny_house.leaves.json");
    leaves::write(&file, &house).unwrap();
    file
}

#[test]
fn the_shape_only_baseline_parses_without_confidences() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("shape.hierarchy.json");
    let o = run(&[&"parse", &tiny_bedroom(), &"--scene-type", &"bedroom", &"--method", &"shape-only", &"-o", &out]);
    assert_success(&o, "parse --method shape-only");
    let h: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(h["method"], "shape-only");
    assert!(h["root"]["children"].as_array().unwrap().iter().all(|c| c.get("confidence").is_none()));
}

#[test]
fn a_floor_of_two_rooms_parses_as_a_house_of_two_rooms() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tiny_house(tmp.path());
    let out = tmp.path().join("house.hierarchy.json");
    let o = run(&[&"parse", &input, &"--scene-type", &"bedroom", &"-o", &out, &"--json"]);
    assert_success(&o, "parse");
    let result: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(result["scene_type"], "house");
    assert!(stderr(&o).contains("as house of 2 rooms"), "{}", stderr(&o));
    let h: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(h["root"]["label"], "house");
    let rooms = h["root"]["children"].as_array().unwrap();
    assert_eq!(rooms.iter().map(|r| r["label"].as_str().unwrap()).collect::<Vec<_>>(), ["bedroom", "bedroom"]);
    for (k, room) in rooms.iter().enumerate() {
        let mut ids = Vec::new();
        leaf_ids(room, &mut ids);
        assert!(ids.iter().all(|id| id.starts_with(&format!("/house/room_{k}/"))), "room {k} holds its own meshes: {ids:?}");
    }
    let grammar_id = h["grammar_id"].as_str().unwrap();
    assert!(!grammar_id.contains('+'), "both rooms parsed by the one bedroom grammar: {grammar_id}");
}

#[test]
fn parse_twice_gives_byte_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    for (input, grammar) in [(tiny_bedroom(), None), (two_boxes(), None), (tiny_bedroom(), Some(minimal_grammar()))] {
        let outputs: Vec<Vec<u8>> = (0..2)
            .map(|i| {
                let out = tmp.path().join(format!("h{i}.json"));
                let o = match &grammar {
                    None => run(&[&"parse", &input, &"--scene-type", &"bedroom", &"-o", &out]),
                    Some(g) => run(&[&"parse", &input, &"--grammar", g, &"-o", &out]),
                };
                assert_success(&o, "parse");
                std::fs::read(&out).unwrap()
            })
            .collect();
        assert!(outputs[0] == outputs[1], "{} with {grammar:?}: two runs differ", input.display());
    }
}

#[test]
fn parse_of_a_missing_input_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("h.json");
    let o = run(&[&"parse", &"no/such/scene.leaves.json", &"--scene-type", &"bedroom", &"-o", &out]);
    assert_bad_input(&o, "no/such/scene.leaves.json", "no such file", "missing input");
    assert!(!out.exists());
}

#[test]
fn parse_to_an_output_with_a_bad_extension_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["h.txt", "h", "h.usdx"] {
        let out = tmp.path().join(name);
        let o = run(&[&"parse", &two_boxes(), &"--scene-type", &"bedroom", &"-o", &out]);
        assert_bad_input(&o, name, "output must be .usda, .usdc, .usdz or .json", name);
    }
    assert!(files_in(tmp.path()).is_empty(), "{:?}", files_in(tmp.path()));
}

#[test]
fn parse_with_an_unknown_scene_type_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&[&"parse", &two_boxes(), &"--scene-type", &"garage", &"-o", &tmp.path().join("h.json")]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: ") && err.contains("\"garage\"") && err.contains("bedroom"), "{err}");
}

#[test]
fn parse_into_a_missing_folder_exits_with_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("missing/h.json");
    let o = run(&[&"parse", &two_boxes(), &"--scene-type", &"bedroom", &"-o", &out]);
    let err = stderr(&o);
    assert!(!o.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: ") && err.contains("cannot write") && err.contains("missing"), "{err}");
}

fn energy_total(out: &str) -> f64 {
    let last = out.lines().last().unwrap_or_default();
    let total = last.strip_prefix("total ").and_then(|r| r.split_whitespace().next()).unwrap_or_else(|| panic!("{out}"));
    total.parse().unwrap()
}

#[test]
fn energy_of_an_annotation_is_finite() {
    let tmp = tempfile::tempdir().unwrap();
    let trained = tmp.path().join("g.json");
    assert_success(&run(&[&"train", &tiny_bedroom(), &"-o", &trained]), "train on a leaves file");
    for grammar in [trained, repo().join("grammars/bedroom.json")] {
        let o = run(&[&"energy", &"--grammar", &grammar, &tiny_bedroom()]);
        assert_success(&o, "energy");
        let total = energy_total(&stdout(&o));
        assert!(total.is_finite(), "{total}");
        let o = run(&[&"energy", &"--grammar", &grammar, &"--json", &tiny_bedroom()]);
        assert_success(&o, "energy --json");
        let h: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(h["method"], "truth");
        let json_total = h["energy"]["total"].as_f64().unwrap();
        assert!((json_total - total).abs() < 1e-3, "table {total} vs json {json_total}");
    }
}

#[test]
fn energy_under_a_grammar_without_the_annotations_labels_exits_2() {
    let o = run(&[&"energy", &"--grammar", &minimal_grammar(), &tiny_bedroom()]);
    assert_bad_input(&o, "tiny_bedroom.leaves.json", "label \"sleeping_area\" is not in the grammar", "energy");
}

#[test]
fn energy_of_an_unannotated_scene_exits_2() {
    let o = run(&[&"energy", &"--grammar", &minimal_grammar(), &two_boxes()]);
    assert_bad_input(&o, "two_boxes.leaves.json", "has no annotated hierarchy", "energy");
}

#[test]
fn grammar_show_of_the_minimal_grammar() {
    let o = run(&[&"grammar", &"show", &minimal_grammar()]);
    assert_success(&o, "grammar show");
    let out = stdout(&o);
    assert!(out.contains("bedroom → (3 instances)") && out.contains("bedside → (4 instances)"), "{out}");
    assert!(out.contains("4 labels") && out.contains("2 rules"), "{out}");
}

#[test]
fn train_on_a_folder_skips_an_unannotated_leaves_file_and_strict_refuses_it() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::copy(tiny_bedroom(), data.join("a.leaves.json")).unwrap();
    std::fs::copy(two_boxes(), data.join("b.leaves.json")).unwrap();
    let out = tmp.path().join("g.json");
    let o = run(&[&"--strict", &"train", &data, &"-o", &out]);
    assert_bad_input(&o, "b.leaves.json", "not annotated", "train");
    assert!(!out.exists(), "no grammar written");
    let o = run(&[&"train", &data, &"-o", &out]);
    assert_success(&o, "train");
    let err = stderr(&o);
    assert!(err.contains("b.leaves.json: skipped: not annotated"), "{err}");
    assert!(err.contains("train: 1 of 2 scenes skipped"), "{err}");
    assert!(err.contains("on 1 scenes"), "{err}");
}

#[test]
fn train_on_a_folder_skips_a_raw_stage_and_strict_refuses_it() {
    if !bridge_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::copy(fixture("scenes/library_small_raw.usda"), data.join("raw.usda")).unwrap();
    std::fs::copy(fixture("scenes/library_small_annotated.usda"), data.join("annotated.usda")).unwrap();
    let out = tmp.path().join("g.json");
    let o = run(&[&"train", &"--strict", &data, &"-o", &out]);
    let err = assert_bad_input(&o, "raw.usda", "not annotated (no label in any convention", "train");
    assert!(!err.contains("annotated.usda:"), "only the raw stage is blamed: {err}");
    assert!(!out.exists(), "no grammar written");
    let o = run(&[&"train", &data, &"-o", &out]);
    assert_success(&o, "train");
    assert!(stderr(&o).contains("raw.usda: skipped: not annotated"), "{}", stderr(&o));
}

#[test]
fn train_then_parse_with_the_trained_grammar() {
    let tmp = tempfile::tempdir().unwrap();
    let g = tmp.path().join("g.json");
    assert_success(&run(&[&"train", &tiny_bedroom(), &"-o", &g]), "train");
    let o = run(&[&"grammar", &"show", &g]);
    assert_success(&o, "grammar show");
    assert!(stdout(&o).contains("1 training scenes"), "{}", stdout(&o));
    let out = tmp.path().join("h.json");
    assert_success(&run(&[&"parse", &tiny_bedroom(), &"--grammar", &g, &"-o", &out]), "parse with the trained grammar");
    let h: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let grammar: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&g).unwrap()).unwrap();
    assert_eq!(h["grammar_id"], grammar["id"], "the hierarchy names the grammar it came from");
}

#[test]
fn render_draws_a_parse_and_refuses_bad_input_with_exit_2() {
    if !bridge_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let h = tmp.path().join("h.json");
    assert_success(&run(&[&"parse", &tiny_bedroom(), &"--scene-type", &"bedroom", &"-o", &h]), "parse");
    let png = tmp.path().join("tiny.png");
    let o = run(&[&"render", &tiny_bedroom(), &h, &"-o", &png, &"--width", &"600"]);
    assert_success(&o, "render");
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    let missing = tmp.path().join("missing.json");
    assert_bad_input(&run(&[&"render", &tiny_bedroom(), &missing, &"-o", &png]), "missing.json", "no such file", "missing");
    let jpg = tmp.path().join("out.jpg");
    assert_bad_input(&run(&[&"render", &tiny_bedroom(), &h, &"-o", &jpg]), "out.jpg", ".png", "extension");
    let other = tmp.path().join("other.png");
    let o = run(&[&"render", &two_boxes(), &h, &"-o", &other]);
    assert_bad_input(&o, "h.json", "is not in the scene", "hierarchy of another scene");
    assert_eq!(files_in(tmp.path()), ["h.json", "tiny.png"], "nothing else written");
}

/// Regression: `--scene-type` was silently ignored when `--grammar` was given.
#[test]
fn scene_type_and_grammar_together_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("h.json");
    let grammar = fixture("grammars/minimal_bedroom.grammar.json");
    let o = run(&[&"parse", &two_boxes(), &"--grammar", &grammar, &"--scene-type", &"library", &"-o", &out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("'--grammar <GRAMMAR>' cannot be used with '--scene-type <SCENE_TYPE>'"), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn grammar_names_an_embedded_scene_type_auto_or_a_file_on_every_command() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["bedroom", "auto"] {
        let out = tmp.path().join(format!("{name}.json"));
        assert_success(&run(&[&"parse", &two_boxes(), &"--grammar", &name, &"-o", &out]), &format!("parse --grammar {name}"));
    }
    assert_success(&run(&[&"energy", &"--grammar", &"bedroom", &tiny_bedroom()]), "energy --grammar bedroom");
    let o = run(&[&"energy", &"--grammar", &"auto", &tiny_bedroom()]);
    assert_eq!(o.status.code(), Some(2), "energy scores under one grammar: {}", stderr(&o));
    let o = run(&[&"parse", &two_boxes(), &"--grammar", &"garage", &"-o", &tmp.path().join("k.json")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no embedded grammar for scene type \"garage\""), "{}", stderr(&o));
    let o = run(&[&"parse", &two_boxes(), &"--grammar", &"missing.json", &"-o", &tmp.path().join("m.json")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing.json"), "a file name stays a file: {}", stderr(&o));
}

#[test]
#[cfg(unix)]
fn a_closed_stdout_ends_the_command_quietly_without_a_panic() {
    use std::io::Read;
    use std::process::Stdio;
    // Close the pipe before the command writes to it.
    let mut child = Command::new(env!("CARGO_BIN_EXE_scenegrammar"))
        .args(["grammar", "show", "bedroom"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    drop(child.stdout.take());
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(status.code().is_none_or(|c| c == 0), "ended by SIGPIPE or exit 0, got {status:?}");
}

#[test]
fn version_names_every_embedded_grammar_and_the_usd_core_in_use() {
    let o = run(&[&"--version"]);
    assert_success(&o, "--version");
    let out = stdout(&o);
    assert!(out.starts_with(&format!("scenegrammar {}\n", env!("CARGO_PKG_VERSION"))), "{out}");
    for t in scenegrammar::defaults::scene_types() {
        let id = scenegrammar::defaults::grammar(t).unwrap().unwrap().id;
        assert!(out.contains(&format!("grammar {t} {id}\n")), "{t} {id} missing: {out}");
    }
    if bridge_available() {
        assert!(out.lines().last().unwrap().starts_with("usd-core "), "{out}");
    }
    // Without an interpreter it still answers, and says why.
    let o = Command::new(env!("CARGO_BIN_EXE_scenegrammar"))
        .arg("--version")
        .env("SCENEGRAMMAR_PYTHON", "/nonexistent/python")
        .output()
        .unwrap();
    assert_success(&o, "--version without Python");
    assert!(stdout(&o).lines().last().unwrap().starts_with("bridge unavailable: "), "{}", stdout(&o));
    // -V stays the short one-liner, with no Python started.
    assert_eq!(stdout(&run(&[&"-V"])), format!("scenegrammar {}\n", env!("CARGO_PKG_VERSION")));
}

#[test]
fn a_long_parse_draws_a_progress_bar_on_a_terminal_and_none_on_a_pipe() {
    if !bridge_available() {
        return;
    }
    let Ok(script) = which("script") else {
        eprintln!("skipped: no `script` (util-linux) to give the parse a terminal");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let input = fixture("scenes/bedroom_overseg.usda");
    let out = tmp.path().join("h.json");
    // On a pipe (stderr here): the summary line only, no carriage return or escape.
    let o = run(&[&"parse", &input, &"--scene-type", &"bedroom", &"-o", &out]);
    assert_success(&o, "parse on a pipe");
    let err = stderr(&o);
    assert!(err.starts_with("parsed ") && !err.contains('\r') && !err.contains('\x1b'), "{err:?}");
    // On a terminal (a pseudo-terminal from `script`), a parse of more than a second (the
    // stage read through usd-core, then the over-segmented room) draws its phases in
    // place, and clears them before the summary line.
    let quote = |p: &std::path::Path| format!("'{}'", p.display());
    let command = format!(
        "{} parse {} --scene-type bedroom -o {}",
        quote(Path::new(env!("CARGO_BIN_EXE_scenegrammar"))),
        quote(&input),
        quote(&out)
    );
    let o = Command::new(script).args(["-qec", &command, "/dev/null"]).current_dir(repo()).output().unwrap();
    assert_success(&o, "parse on a terminal");
    let shown = stdout(&o);
    assert!(shown.contains('\r') && (shown.contains("reading ") || shown.contains("parsing")), "{shown:?}");
    assert!(shown.trim_end().lines().last().unwrap().contains("parsed "), "{shown:?}");
}

#[test]
fn quiet_leaves_only_results_and_verbose_names_each_bridge_call() {
    let tmp = tempfile::tempdir().unwrap();
    let g = tmp.path().join("g.json");
    let o = run(&[&"-q", &"train", &tiny_bedroom(), &"-o", &g]);
    assert_success(&o, "train -q");
    assert_eq!(stderr(&o), "", "no summary line");
    let o = run(&[&"parse", &tiny_bedroom(), &"--grammar", &g, &"-o", &tmp.path().join("h.json"), &"--quiet"]);
    assert_success(&o, "parse --quiet");
    assert_eq!(stderr(&o), "");
    let o = run(&[&"-q", &"-v", &"grammar", &"show", &g]);
    assert_eq!(o.status.code(), Some(2), "-q with -v is a usage error");
    assert!(stderr(&o).contains("cannot be used with"), "{}", stderr(&o));
    if !bridge_available() {
        return;
    }
    let o = run(&[&"-v", &"describe", &fixture("scenes/library_small_annotated.usda")]);
    assert_success(&o, "describe -v");
    let err = stderr(&o);
    assert!(err.contains("-m scenegrammar.bridge export --manifest=") && err.contains("(exit 0, "), "{err}");
}
