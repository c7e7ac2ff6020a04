//! The `bench` subcommand's measurements: figures printed, never asserted.
//! Descriptor throughput on synthetic meshes; parse time and DP memory against leaf count
//! on scenes assembled from a dataset (shifted copies of its rooms side by side, cut to
//! the leaf count), on one thread and on all.

use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use scenegrammar::descriptor::{shape_descriptor, LeafSamples};
use scenegrammar::grammar::{learn, LearnOptions};
use scenegrammar::mesh::primitives::tessellated_cuboid;
use scenegrammar::parse::{mark_confidence, parse_scene, DpOptions};
use scenegrammar::scene::{Leaf, Scene, Source};

/// Leaf counts of the parse benchmark.
pub const SIZES: [usize; 6] = [10, 25, 50, 100, 150, 300];

/// Descriptor throughput.
#[derive(Debug, Clone, Serialize)]
pub struct DescriptorFigures {
    /// Triangles of each synthetic leaf.
    pub triangles_per_leaf: usize,
    /// Leaves sampled per second, on one thread.
    pub leaves_per_sec: f64,
    /// Group descriptors per second, by group size.
    pub groups: Vec<GroupRate>,
}

/// Group descriptors of one size per second.
#[derive(Debug, Clone, Serialize)]
pub struct GroupRate {
    /// Leaves per group.
    pub size: usize,
    /// Groups described per second.
    pub groups_per_sec: f64,
}

impl std::fmt::Display for DescriptorFigures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "leaf sampling, {} triangles/leaf, 1 thread: {:.0} leaves/s", self.triangles_per_leaf, self.leaves_per_sec)?;
        for g in &self.groups {
            writeln!(f, "group descriptors, {:>2} leaves: {:.0} groups/s", g.size, g.groups_per_sec)?;
        }
        Ok(())
    }
}

/// Descriptor throughput on synthetic meshes.
pub fn descriptors(quick: bool) -> DescriptorFigures {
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
    let leaves_per_sec = leaves as f64 / started.elapsed().as_secs_f64();
    let groups = [2usize, 10, 50]
        .into_iter()
        .map(|size| {
            let groups = if quick { 2_000 } else { 20_000 };
            let started = Instant::now();
            for g in 0..groups {
                let members: Vec<usize> = (0..size).map(|k| (g * 7 + k * 13) % leaves).collect();
                std::hint::black_box(shape_descriptor(&samples, &members));
            }
            GroupRate { size, groups_per_sec: groups as f64 / started.elapsed().as_secs_f64() }
        })
        .collect();
    DescriptorFigures { triangles_per_leaf: meshes[0].triangles.len(), leaves_per_sec, groups }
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

/// Parse time and DP memory against leaf count, on scenes assembled from one dataset.
#[derive(Debug, Clone, Serialize)]
pub struct ParseFigures {
    /// What the rooms are.
    pub name: String,
    /// Rooms the grammar was learned from and the scenes assembled from.
    pub rooms: usize,
    /// Threads of the multi-threaded runs.
    pub threads: usize,
    /// One row per scene size.
    pub rows: Vec<ParseRow>,
}

/// One scene size of [`ParseFigures`].
#[derive(Debug, Clone, Serialize)]
pub struct ParseRow {
    /// Leaves of the scene.
    pub leaves: usize,
    /// Candidate groups proposed.
    pub candidates: usize,
    /// Parse seconds on one thread.
    pub one_thread_secs: f64,
    /// Parse seconds on all threads.
    pub all_threads_secs: f64,
    /// Seconds of the parse's per-node confidence (`parse/confidence.rs`), one thread.
    pub confidence_secs: f64,
    /// Peak DP state, MiB.
    pub dp_state_mib: f64,
    /// Energy of the parse.
    pub energy: f64,
}

impl std::fmt::Display for ParseFigures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "\nparse, {} (grammar from {} rooms), release build:", self.name, self.rooms)?;
        let all = format!("{} threads s", self.threads);
        writeln!(
            f,
            "{:>7} {:>11} {:>12} {all:>13} {:>13} {:>14} {:>12}",
            "leaves", "candidates", "1 thread s", "confidence s", "DP state MiB", "energy"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:>7} {:>11} {:>12.3} {:>13.3} {:>13.4} {:>14.1} {:>12.2}",
                r.leaves, r.candidates, r.one_thread_secs, r.all_threads_secs, r.confidence_secs, r.dp_state_mib, r.energy
            )?;
        }
        Ok(())
    }
}

/// Parse time and DP memory for each of `sizes`, with a grammar learned from `rooms`.
pub fn parse_times(name: &str, rooms: &[Scene], sizes: &[usize]) -> anyhow::Result<ParseFigures> {
    let g = learn(rooms, None, &LearnOptions::default())?;
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let mut rows = Vec::with_capacity(sizes.len());
    for &n in sizes {
        let scene = assemble(rooms, n);
        // Warm-up: tabulates the layout densities this scene reaches (done once per grammar).
        parse_scene(&g, &scene, &DpOptions::default())?;
        let started = Instant::now();
        let mut p = one.install(|| parse_scene(&g, &scene, &DpOptions::default()))?;
        let one_thread_secs = started.elapsed().as_secs_f64();
        let started = Instant::now();
        one.install(|| mark_confidence(&g, &scene, &mut p, None));
        let confidence_secs = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let q = parse_scene(&g, &scene, &DpOptions::default())?;
        let all_threads_secs = started.elapsed().as_secs_f64();
        assert_eq!(p.energy, q.energy, "thread count changed the parse");
        rows.push(ParseRow {
            leaves: n,
            candidates: p.stats.candidates,
            one_thread_secs,
            all_threads_secs,
            confidence_secs,
            dp_state_mib: p.stats.peak_state_bytes as f64 / (1 << 20) as f64,
            energy: p.energy.total(),
        });
    }
    Ok(ParseFigures { name: name.to_owned(), rooms: rooms.len(), threads: rayon::current_num_threads(), rows })
}

/// Peak resident memory of this process so far, from /proc (Linux), in MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}
