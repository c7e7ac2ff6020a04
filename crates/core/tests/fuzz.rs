//! A mutation fuzzer of the engine's readers, on the stable toolchain: leaves files,
//! grammar files and hierarchy files. It is not coverage-guided (cargo-fuzz and AFL need
//! nightly or their own toolchains); it makes up for that by knowing JSON: besides byte
//! flips, insertions, deletions and truncations, it parses a seed and replaces a random
//! value with an extreme one (±1e308, 5e-324, u64::MAX, -1, "", a control character, a
//! 10,000-character string, a deep array), drops or adds keys, repeats array entries, and
//! splices values between seeds. Every reader must return `Ok` or `Err`: a panic or an input
//! taking over two seconds is a finding. A leaves file the reader accepts is also parsed
//! with a small grammar, whose energies must be finite and whose hierarchy must serialise.
//!
//! The tests are `#[ignore]`d: `scripts/fuzz` runs them for `SCENEGRAMMAR_FUZZ_SECS`
//! seconds each (default here: 5) and writes findings to `target/fuzz-found/`, to be turned
//! into `tests/fixtures/bad/` cases.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenegrammar::grammar::file as grammar_file;
use scenegrammar::interchange::{hierarchy, leaves};
use scenegrammar::parse::{parse_scene, DpOptions};
use serde_json::Value;

/// The checkout: fixtures, examples and schemas are shared with the Python tests.
fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn seeds(names: &[&str]) -> Vec<String> {
    names.iter().map(|n| std::fs::read_to_string(repo().join(n)).unwrap()).collect()
}

fn seeds_in(dir: &str, prefix: &str) -> Vec<String> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(repo().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .collect();
    names.sort();
    names.iter().map(|p| std::fs::read_to_string(p).unwrap_or_default()).collect()
}

fn budget() -> Duration {
    let secs = std::env::var("SCENEGRAMMAR_FUZZ_SECS").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(5.0);
    Duration::from_secs_f64(secs)
}

const EXTREMES: &[f64] = &[0.0, -0.0, -1.0, 1.5, 1e308, -1e308, 5e-324, 1e-300, 1e7, 1e9, 4294967296.0];

fn extreme(rng: &mut ChaCha8Rng) -> Value {
    match rng.random_range(0..10) {
        0 => Value::from(EXTREMES[rng.random_range(0..EXTREMES.len())]),
        1 => Value::from(u64::MAX),
        2 => Value::from(i64::MIN),
        3 => Value::from(""),
        4 => Value::from("\u{0}\u{1b}[2J\n"),
        5 => Value::from("x".repeat(10_000)),
        6 => Value::Null,
        7 => Value::Bool(rng.random()),
        8 => (0..100).fold(Value::from(1), |v, _| Value::Array(vec![v])),
        _ => Value::Object(Default::default()),
    }
}

/// Applies `f` to node number `k` of `v` in pre-order; false if `v` has fewer nodes.
fn at_node(v: &mut Value, k: &mut usize, f: &mut dyn FnMut(&mut Value)) -> bool {
    if *k == 0 {
        f(v);
        return true;
    }
    *k -= 1;
    match v {
        Value::Array(a) => a.iter_mut().any(|c| at_node(c, k, f)),
        Value::Object(o) => o.values_mut().any(|c| at_node(c, k, f)),
        _ => false,
    }
}

fn nth_node(v: &Value, k: &mut usize) -> Option<Value> {
    if *k == 0 {
        return Some(v.clone());
    }
    *k -= 1;
    match v {
        Value::Array(a) => a.iter().find_map(|c| nth_node(c, k)),
        Value::Object(o) => o.values().find_map(|c| nth_node(c, k)),
        _ => None,
    }
}

fn count(v: &Value) -> usize {
    1 + match v {
        Value::Array(a) => a.iter().map(count).sum(),
        Value::Object(o) => o.values().map(count).sum(),
        _ => 0,
    }
}

fn mutate_json(seed: &str, other: &str, rng: &mut ChaCha8Rng) -> Option<String> {
    let mut v: Value = serde_json::from_str(seed).ok()?;
    let donor: Value = serde_json::from_str(other).ok()?;
    for _ in 0..rng.random_range(1..4) {
        let mut k = rng.random_range(0..count(&v));
        let replacement = match rng.random_range(0..6) {
            0 | 1 => Some(extreme(rng)),
            5 => nth_node(&donor, &mut rng.random_range(0..count(&donor))),
            _ => None,
        };
        let (choice, times, pick, extra) =
            (rng.random_range(0..3), [2, 50, 1000][rng.random_range(0..3)], rng.random_range(0..64usize), extreme(rng));
        at_node(&mut v, &mut k, &mut |node| match (&replacement, node) {
            (Some(r), node) => *node = r.clone(),
            (None, Value::Object(o)) if choice == 0 && !o.is_empty() => {
                let key = o.keys().nth(pick % o.len()).cloned().unwrap_or_default();
                o.remove(&key);
            }
            (None, Value::Object(o)) => {
                o.insert("unexpected".into(), extra.clone());
            }
            (None, Value::Array(a)) => {
                if let Some(first) = a.first().cloned() {
                    a.extend(std::iter::repeat_n(first, times));
                }
            }
            _ => {}
        });
    }
    Some(v.to_string())
}

/// Bytes that change JSON's structure or numbers.
const JSON_BYTES: &[u8] = b"{}[]\",:-.0e9 \\nN";

fn mutate_bytes(seed: &str, rng: &mut ChaCha8Rng) -> String {
    let mut b = seed.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..8) {
        if b.is_empty() {
            b.push(b'{');
        }
        let i = rng.random_range(0..b.len());
        match rng.random_range(0..5) {
            0 => b[i] ^= 1 << rng.random_range(0..8),
            1 => b.insert(i, JSON_BYTES[rng.random_range(0..JSON_BYTES.len())]),
            2 => {
                let end = (i + rng.random_range(1..16)).min(b.len());
                b.drain(i..end);
            }
            3 => b.truncate(i),
            _ => {
                let end = (i + rng.random_range(1..64)).min(b.len());
                let piece = b[i..end].to_vec();
                b.splice(i..i, piece);
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// Runs `target` (true when the reader accepts the input) on mutants of `seeds` for the
/// time budget, and fails with the findings.
fn fuzz(name: &str, seeds: &[String], target: impl Fn(&str) -> bool) {
    let found = repo().join("target/fuzz-found");
    let mut rng =
        ChaCha8Rng::seed_from_u64(std::env::var("SCENEGRAMMAR_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(1));
    let (start, budget) = (Instant::now(), budget());
    let (mut runs, mut accepted, mut findings) = (0usize, 0usize, Vec::new());
    // The seeds themselves first, then mutants.
    let mut inputs = seeds.iter().cloned();
    while start.elapsed() < budget {
        let input = inputs.next().unwrap_or_else(|| {
            let seed = &seeds[rng.random_range(0..seeds.len())];
            let other = &seeds[rng.random_range(0..seeds.len())];
            if rng.random_bool(0.7) {
                mutate_json(seed, other, &mut rng).unwrap_or_else(|| mutate_bytes(seed, &mut rng))
            } else {
                mutate_bytes(seed, &mut rng)
            }
        });
        let t0 = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| target(&input)));
        let slow = t0.elapsed() > Duration::from_secs(2);
        runs += 1;
        accepted += usize::from(outcome.as_ref().is_ok_and(|&ok| ok));
        if outcome.is_err() || slow {
            std::fs::create_dir_all(&found).unwrap();
            let file = found.join(format!("{name}-{runs}{}.json", if slow { "-slow" } else { "" }));
            std::fs::write(&file, &input).unwrap();
            findings.push(file);
        }
    }
    eprintln!(
        "fuzz {name}: {runs} inputs ({accepted} accepted) in {:.0} s ({:.0}/s), {} findings",
        start.elapsed().as_secs_f64(),
        runs as f64 / start.elapsed().as_secs_f64(),
        findings.len()
    );
    assert!(findings.is_empty(), "fuzz {name}: inputs that panicked or hung, saved: {findings:?}");
}

fn small_grammar() -> scenegrammar::grammar::Grammar {
    grammar_file::load(&repo().join("tests/fixtures/grammars/minimal_bedroom.grammar.json")).unwrap()
}

#[test]
#[ignore = "a fuzzer: run by scripts/fuzz"]
fn fuzz_leaves_reader_and_the_parse_of_what_it_accepts() {
    let mut s = seeds(&["tests/fixtures/leaves/tiny_bedroom.leaves.json", "tests/fixtures/leaves/two_boxes.leaves.json"]);
    s.extend(seeds_in("tests/fixtures/bad", "leaves_"));
    let g = small_grammar();
    let path = Path::new("fuzz.leaves.json");
    fuzz("leaves", &s, |text| {
        let Ok(scene) = leaves::parse_str(text, path) else { return false };
        if scene.leaves.len() > 40 {
            return true;
        }
        let p = parse_scene(&g, &scene, &DpOptions::default()).expect("the minimal grammar parses any scene");
        assert!(p.energy.total().is_finite(), "energy {:?} of an accepted scene", p.energy);
        let h = scenegrammar::job::wire::to_wire(&g, &scene, &p, "hierarchical", None);
        serde_json::to_string(&h).expect("the hierarchy serialises");
        true
    });
}

#[test]
#[ignore = "a fuzzer: run by scripts/fuzz"]
fn fuzz_grammar_reader() {
    let mut s = seeds(&["tests/fixtures/grammars/minimal_bedroom.grammar.json", "grammars/bedroom.json"]);
    s.extend(seeds_in("tests/fixtures/bad", "grammar_"));
    fuzz("grammar", &s, |text| {
        let Ok(g) = grammar_file::load_str(text, "fuzz.grammar.json") else { return false };
        let _ = scenegrammar::grammar::show::render(&g);
        true
    });
}

#[test]
#[ignore = "a fuzzer: run by scripts/fuzz"]
fn fuzz_hierarchy_reader() {
    let g = small_grammar();
    let scene = leaves::read(&repo().join("tests/fixtures/leaves/tiny_bedroom.leaves.json")).unwrap();
    let p = parse_scene(&g, &scene, &DpOptions::default()).unwrap();
    let h = scenegrammar::job::wire::to_wire(&g, &scene, &p, "hierarchical", None);
    let s = vec![serde_json::to_string_pretty(&h).unwrap()];
    fuzz("hierarchy", &s, |text| hierarchy::parse_str(text, Path::new("fuzz.hierarchy.json")).is_ok());
}
