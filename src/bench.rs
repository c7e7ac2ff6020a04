//! The `bench` subcommand's measurements: figures printed, never asserted.
//! Descriptor throughput on synthetic meshes; parse time and DP memory against leaf count
//! on scenes assembled from a dataset (shifted copies of its rooms side by side, cut to
//! the leaf count), on one thread and on all.

use std::fmt::Write;
use std::time::Instant;

use glam::DVec3;

use crate::descriptor::{shape_descriptor, LeafSamples};
use crate::grammar::{learn, LearnOptions};
use crate::mesh::primitives::tessellated_cuboid;
use crate::parse::{parse_scene, DpOptions};
use crate::scene::{Leaf, Scene, Source};

/// Leaf counts of the parse benchmark.
pub const SIZES: [usize; 6] = [10, 25, 50, 100, 150, 300];

/// Descriptor throughput.
pub fn descriptors(quick: bool) -> String {
    let mut out = String::new();
    // 9 × 9 quads per face: 972 triangles per leaf.
    let leaves = if quick { 200 } else { 2000 };
    let meshes: Vec<_> = (0..leaves)
        .map(|i| {
            let (x, y) = ((i % 50) as f64, (i / 50) as f64);
            tessellated_cuboid(DVec3::new(x, y, 0.0), DVec3::new(x + 0.5, y + 0.4, 0.3 + (i % 7) as f64 * 0.1), 9)
        })
        .collect();
    let started = Instant::now();
    let samples: Vec<LeafSamples> =
        meshes.iter().enumerate().map(|(i, m)| LeafSamples::of_mesh(m, &format!("/l{i}"), 0)).collect();
    let secs = started.elapsed().as_secs_f64();
    let _ = writeln!(
        out,
        "leaf sampling, {} triangles/leaf, 1 thread: {:.0} leaves/s",
        meshes[0].triangles.len(),
        leaves as f64 / secs
    );
    for size in [2usize, 10, 50] {
        let groups = if quick { 2_000 } else { 20_000 };
        let started = Instant::now();
        let mut checksum = 0.0;
        for g in 0..groups {
            let members: Vec<usize> = (0..size).map(|k| (g * 7 + k * 13) % leaves).collect();
            checksum += shape_descriptor(&samples, &members)[0];
        }
        let secs = started.elapsed().as_secs_f64();
        let _ =
            writeln!(out, "group descriptors, {size:>2} leaves: {:.0} groups/s (checksum {checksum:.1})", groups as f64 / secs);
    }
    out
}

/// A scene of exactly `n` leaves: copies of `rooms` side by side (10 m apart), the last
/// one cut to the leaves nearest its origin.
pub fn assemble(rooms: &[Scene], n: usize) -> Scene {
    let mut leaves: Vec<Leaf> = Vec::with_capacity(n);
    let mut copy = 0;
    while leaves.len() < n {
        let room = &rooms[copy % rooms.len()];
        let shift = DVec3::new(copy as f64 * 12.0, 0.0, 0.0);
        let mut order: Vec<&Leaf> = room.leaves.iter().collect();
        let origin = |l: &Leaf| l.mesh.aabb().min.truncate().length();
        order.sort_by(|a, b| origin(a).total_cmp(&origin(b)));
        for l in order.into_iter().take(n - leaves.len()) {
            let mut leaf = l.clone();
            leaf.id = format!("/copy{copy}{}", l.id);
            leaf.mesh.points_world.iter_mut().for_each(|p| *p += shift);
            leaves.push(leaf);
        }
        copy += 1;
    }
    Scene { id: format!("bench_{n}"), source: Source::default(), leaves, truth: None }
}

/// Parse time and DP memory for each of [`SIZES`], with a grammar learned from `rooms`.
pub fn parse_times(name: &str, rooms: &[Scene], sizes: &[usize], out: &mut String) -> anyhow::Result<()> {
    let g = learn(rooms, None, &LearnOptions::default())?;
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let all = rayon::current_num_threads();
    let _ = writeln!(out, "\nparse, {name} (grammar from {} rooms), release build:", rooms.len());
    let _ = writeln!(
        out,
        "{:>7} {:>11} {:>12} {:>13} {:>14} {:>12}",
        "leaves",
        "candidates",
        "1 thread s",
        format!("{all} threads s"),
        "DP state MiB",
        "energy"
    );
    for &n in sizes {
        let scene = assemble(rooms, n);
        // Warm-up: tabulates the layout densities this scene reaches (done once per grammar).
        parse_scene(&g, &scene, &DpOptions::default())?;
        let started = Instant::now();
        let p = one.install(|| parse_scene(&g, &scene, &DpOptions::default()))?;
        let single = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let q = parse_scene(&g, &scene, &DpOptions::default())?;
        let multi = started.elapsed().as_secs_f64();
        assert_eq!(p.energy, q.energy, "thread count changed the parse");
        let _ = writeln!(
            out,
            "{n:>7} {:>11} {single:>12.3} {multi:>13.3} {:>14.1} {:>12.2}",
            p.stats.candidates,
            p.stats.peak_state_bytes as f64 / (1 << 20) as f64,
            p.energy.total()
        );
    }
    Ok(())
}

/// Peak resident memory of this process so far, from /proc (Linux), in MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
