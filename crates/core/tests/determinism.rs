//! Same inputs, same options → the same numbers, whatever the thread count.

use scenegrammar::defaults;
use scenegrammar::descriptor::{sample_scene, shape_descriptor};
use scenegrammar::interchange::leaves;
use scenegrammar::parse::{parse_scene, DpOptions};

fn fixture() -> scenegrammar::scene::Scene {
    leaves::read(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/fixtures/leaves/tiny_bedroom.leaves.json"
    )))
    .unwrap()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn descriptors_do_not_depend_on_the_thread_count_or_the_run() {
    let scene = fixture();
    let describe = || {
        let samples = sample_scene(&scene, 0);
        let all: Vec<usize> = (0..scene.leaves.len()).collect();
        let mut out: Vec<[f64; 21]> = (0..scene.leaves.len()).map(|i| shape_descriptor(&samples, &[i])).collect();
        out.push(shape_descriptor(&samples, &all));
        out
    };
    let one = in_pool(1, describe);
    assert_eq!(one, in_pool(2, describe));
    assert_eq!(one, in_pool(4, describe));
    assert_eq!(one, describe());
}

#[test]
fn parses_do_not_depend_on_the_thread_count() {
    let scene = fixture();
    let g = defaults::grammar("bedroom").unwrap().unwrap();
    let parse = || parse_scene(&g, &scene, &DpOptions::default()).unwrap();
    let (a, b) = (in_pool(1, parse), in_pool(3, parse));
    assert_eq!(a.tree, b.tree);
    assert_eq!(a.energy, b.energy);
    assert_eq!(a.stats, b.stats);
}
