//! The `bench` subcommand's measurements: figures printed, never asserted.

use std::fmt::Write;
use std::time::Instant;

use glam::DVec3;

use crate::descriptor::{shape_descriptor, LeafSamples};
use crate::mesh::primitives::tessellated_cuboid;

/// Runs the benchmarks and returns their report.
pub fn run(quick: bool) -> anyhow::Result<String> {
    let mut out = String::new();
    descriptors(quick, &mut out);
    Ok(out)
}

fn descriptors(quick: bool, out: &mut String) {
    // ~1,000-triangle leaves: a box with 13 × 13 quads per face has 2,028 triangles, 9 × 9
    // has 972.
    let leaves = if quick { 200 } else { 2000 };
    let meshes: Vec<_> = (0..leaves)
        .map(|i| {
            let x = (i % 50) as f64;
            let y = (i / 50) as f64;
            tessellated_cuboid(DVec3::new(x, y, 0.0), DVec3::new(x + 0.5, y + 0.4, 0.3 + (i % 7) as f64 * 0.1), 9)
        })
        .collect();
    let started = Instant::now();
    let samples: Vec<LeafSamples> =
        meshes.iter().enumerate().map(|(i, m)| LeafSamples::of_mesh(m, &format!("/l{i}"), 0)).collect();
    let secs = started.elapsed().as_secs_f64();
    let _ = writeln!(
        out,
        "leaf sampling ({} triangles/leaf, 1 thread): {:.0} leaves/s",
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
}
