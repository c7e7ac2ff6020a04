//! Per-leaf point samples: 1024 points uniformly by area, seeded by the leaf id, reduced to
//! the moments and sorted heights that the shape descriptor of any union needs.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::mesh::{Aabb, TriMesh};
use crate::scene::Scene;

/// Points sampled per leaf (Appendix A).
pub const SAMPLES_PER_LEAF: usize = 1024;

/// What the shape descriptor needs of one leaf's samples. Moments are means over the
/// samples, so a union's moments are the area-weighted mixture of its leaves' moments:
/// exactly what sampling the union uniformly by area estimates.
#[derive(Debug, Clone, PartialEq)]
pub struct LeafSamples {
    /// Surface area, the leaf's weight in a union.
    pub area_m2: f64,
    /// Bounding box of the leaf's vertices (exact, not sampled).
    pub aabb: Aabb,
    /// Mean sample position.
    pub mean: DVec3,
    /// Mean of x², xy, y² and z² over the samples.
    pub second_moments: [f64; 4],
    /// Share of samples whose surface normal points mainly along the vertical axis.
    pub up_fraction: f64,
    /// Sample heights, ascending, for height histograms over any z range.
    pub z_sorted: Vec<f32>,
}

/// A stable 64-bit FNV-1a hash, so seeds do not depend on the platform or Rust version.
pub fn stable_hash(seed: u64, text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in seed.to_le_bytes().iter().chain(text.as_bytes()) {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Whether a triangle normal counts as "up" (Appendix A's uprightness): its largest
/// component is the vertical one. The sign is ignored because exported meshes often
/// have inconsistent winding.
fn is_upright(normal: DVec3) -> bool {
    let a = normal.abs();
    a.z > 0.0 && a.z >= a.x && a.z >= a.y
}

impl LeafSamples {
    /// Samples one leaf; `seed` is combined with `id` so every leaf gets its own stream.
    pub fn of_mesh(mesh: &TriMesh, id: &str, seed: u64) -> LeafSamples {
        let n_tri = mesh.triangles.len();
        let mut cumulative = Vec::with_capacity(n_tri);
        let mut total = 0.0;
        for t in 0..n_tri {
            total += mesh.triangle_area(t);
            cumulative.push(total);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(stable_hash(seed, id));
        let mut points = Vec::with_capacity(SAMPLES_PER_LEAF);
        let mut upright = 0usize;
        for s in 0..SAMPLES_PER_LEAF {
            if total <= 0.0 {
                // Degenerate mesh: no area to sample, so cycle through its vertices.
                points.push(mesh.points_world[s % mesh.points_world.len()]);
                continue;
            }
            let u: f64 = rng.random::<f64>() * total;
            let t = cumulative.partition_point(|&c| c <= u).min(n_tri - 1);
            let [a, b, c] = mesh.corners(t);
            let (r1, r2): (f64, f64) = (rng.random::<f64>().sqrt(), rng.random());
            points.push(a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2));
            if is_upright((b - a).cross(c - a)) {
                upright += 1;
            }
        }
        let n = points.len() as f64;
        let mean = points.iter().copied().sum::<DVec3>() / n;
        let mut second = [0.0; 4];
        for p in &points {
            second[0] += p.x * p.x;
            second[1] += p.x * p.y;
            second[2] += p.y * p.y;
            second[3] += p.z * p.z;
        }
        second.iter_mut().for_each(|m| *m /= n);
        let mut z_sorted: Vec<f32> = points.iter().map(|p| p.z as f32).collect();
        z_sorted.sort_by(f32::total_cmp);
        LeafSamples { area_m2: total, aabb: mesh.aabb(), mean, second_moments: second, up_fraction: upright as f64 / n, z_sorted }
    }
}

/// Samples every leaf of a scene, in parallel; the result does not depend on the thread count.
pub fn sample_scene(scene: &Scene, seed: u64) -> Vec<LeafSamples> {
    scene.leaves.par_iter().map(|l| LeafSamples::of_mesh(&l.mesh, &l.id, seed)).collect()
}
