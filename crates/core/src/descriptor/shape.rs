//! The 21-d shape descriptor of Appendix A, for one leaf or any union of leaves.

use glam::DVec3;

use super::samples::LeafSamples;
use crate::mesh::Aabb;

/// Dimensions of the shape descriptor.
pub const SHAPE_DIMS: usize = 21;

/// Names of the 21 features, in order (for reports and `describe`).
pub const SHAPE_FEATURES: [&str; SHAPE_DIMS] = [
    "zmin", "zmax", "lz", "l1", "l2", "l2/l1", "lz/l1", "lz/l2", "zmean", "V1", "V2", "Vz", "V2/V1", "Vz/V1", "Vz/V2", "r",
    "1-r", "h0", "h1", "h2", "h3",
];

/// Lengths below this (1 mm) are treated as this in ratios, so flat shapes get large but
/// finite ratios.
pub const LENGTH_FLOOR_M: f64 = 1e-3;
/// Variances below this (1 mm²) are treated as this in ratios.
pub const VARIANCE_FLOOR_M2: f64 = 1e-6;

/// The descriptor of the union of `leaves` (indices into `samples`).
/// Moments are mixed with area weights (equal weights if all areas are zero).
pub fn shape_descriptor(samples: &[LeafSamples], leaves: &[usize]) -> [f64; SHAPE_DIMS] {
    let total_area: f64 = leaves.iter().map(|&i| samples[i].area_m2).sum();
    let weight = |i: usize| {
        if total_area > 0.0 {
            samples[i].area_m2 / total_area
        } else {
            1.0 / leaves.len() as f64
        }
    };
    let mut aabb = Aabb::EMPTY;
    let mut mean = DVec3::ZERO;
    let mut second = [0.0; 4];
    let mut up = 0.0;
    for &i in leaves {
        let s = &samples[i];
        let w = weight(i);
        aabb = aabb.union(&s.aabb);
        mean += s.mean * w;
        for (m, v) in second.iter_mut().zip(s.second_moments) {
            *m += v * w;
        }
        up += s.up_fraction * w;
    }
    let e = aabb.extent();
    let (l1, l2) = (e.x.max(e.y), e.x.min(e.y));
    let lz = e.z;
    let len = |v: f64| v.max(LENGTH_FLOOR_M);

    // Ground-plane covariance and its eigenvalues V1 >= V2.
    let cxx = (second[0] - mean.x * mean.x).max(0.0);
    let cxy = second[1] - mean.x * mean.y;
    let cyy = (second[2] - mean.y * mean.y).max(0.0);
    let half_trace = 0.5 * (cxx + cyy);
    let disc = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let (v1, v2) = (half_trace + disc, (half_trace - disc).max(0.0));
    let vz = (second[3] - mean.z * mean.z).max(0.0);
    let var = |v: f64| v.max(VARIANCE_FLOOR_M2);

    let hist = height_histogram(samples, leaves, aabb.min.z, aabb.max.z, weight);
    [
        aabb.min.z,
        aabb.max.z,
        lz,
        l1,
        l2,
        len(l2) / len(l1),
        len(lz) / len(l1),
        len(lz) / len(l2),
        mean.z,
        v1,
        v2,
        vz,
        var(v2) / var(v1),
        var(vz) / var(v1),
        var(vz) / var(v2),
        up,
        1.0 - up,
        hist[0],
        hist[1],
        hist[2],
        hist[3],
    ]
}

/// Shares of the union's samples in four equal height bins over [zmin, zmax].
fn height_histogram(samples: &[LeafSamples], leaves: &[usize], zmin: f64, zmax: f64, weight: impl Fn(usize) -> f64) -> [f64; 4] {
    let mut hist = [0.0; 4];
    let lz = zmax - zmin;
    if lz <= 0.0 {
        hist[0] = 1.0;
        return hist;
    }
    for &i in leaves {
        let z = &samples[i].z_sorted;
        let n = z.len() as f64;
        let w = weight(i);
        let below = |edge: f64| z.partition_point(|&v| f64::from(v) < edge) as f64;
        let mut previous = 0.0;
        for (b, h) in hist.iter_mut().enumerate() {
            let upto = if b == 3 { n } else { below(zmin + lz * (b + 1) as f64 / 4.0) };
            *h += w * (upto - previous) / n;
            previous = upto;
        }
    }
    hist
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::primitives::{cuboid, quad};
    use crate::mesh::TriMesh;

    fn describe(meshes: &[TriMesh]) -> [f64; SHAPE_DIMS] {
        let samples: Vec<_> = meshes.iter().enumerate().map(|(i, m)| LeafSamples::of_mesh(m, &format!("/leaf{i}"), 7)).collect();
        let all: Vec<usize> = (0..meshes.len()).collect();
        shape_descriptor(&samples, &all)
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn box_features() {
        // 2 x 1 x 0.5 m box standing on the floor.
        let d = describe(&[cuboid(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5))]);
        // exact bounding-box features
        assert_eq!(&d[0..5], &[0.0, 0.5, 0.5, 2.0, 1.0]);
        assert_eq!((d[5], d[6], d[7]), (0.5, 0.25, 0.5));
        // surface area: top+bottom 4, front+back 2, sides 1; total 7 m².
        // Up-facing share = 4/7.
        assert!(close(d[15], 4.0 / 7.0, 0.05), "r = {}", d[15]);
        assert!(close(d[15] + d[16], 1.0, 1e-12));
        // zmean of a box surface symmetric about z = 0.25 (1024 samples: σ ≈ 0.007)
        assert!(close(d[8], 0.25, 0.03), "zmean = {}", d[8]);
        // Vz by hand: top/bottom (area 4) at z = ±0.25 give 0.0625; the sides (area 3) are
        // uniform over height 0.5, variance 0.5²/12.  Vz = (4·0.0625 + 3·0.5²/12)/7.
        let vz = (4.0 * 0.0625 + 3.0 * 0.25 / 12.0) / 7.0;
        assert!(close(d[11], vz, 0.1 * vz), "Vz = {} vs {vz}", d[11]);
        // V1 along x: top/bottom uniform in x (4·(4/12)), front/back uniform in x
        // (2·(4/12)), the x-faces (area 1) at x = ±1.  V1 = (6·4/12 + 1·1)/7.
        let v1 = (6.0 * 4.0 / 12.0 + 1.0) / 7.0;
        assert!(close(d[9], v1, 0.1 * v1), "V1 = {} vs {v1}", d[9]);
        // V2 along y: top/bottom uniform in y (4·1/12), x-faces uniform (1·1/12),
        // y-faces at ±0.5 (2·0.25).
        let v2 = (5.0 / 12.0 + 0.5) / 7.0;
        assert!(close(d[10], v2, 0.1 * v2), "V2 = {} vs {v2}", d[10]);
        // a box's height histogram: the top and bottom faces put mass in the end bins
        let h: f64 = d[17..21].iter().sum();
        assert!(close(h, 1.0, 1e-9));
        assert!(d[17] > d[18] && d[20] > d[19]);
    }

    #[test]
    fn horizontal_square_is_all_upright_and_flat() {
        let d = describe(&[quad(DVec3::new(0.0, 0.0, 0.7), DVec3::X, DVec3::Y)]);
        assert_eq!((d[0], d[1], d[2]), (0.7, 0.7, 0.0));
        assert_eq!(d[15], 1.0, "every point up-facing");
        assert_eq!(d[16], 0.0);
        assert_eq!(d[17], 1.0, "zero height: all in the first bin");
        assert!(close(d[9], 1.0 / 12.0, 0.01) && close(d[10], 1.0 / 12.0, 0.01));
        assert!(d[11] < 1e-12);
        assert_eq!(d[6], LENGTH_FLOOR_M / 1.0, "lz/l1 uses the length floor");
    }

    #[test]
    fn vertical_panel_is_not_upright() {
        // 1 m wide (x), 2 m tall panel in the plane y = 0
        let d = describe(&[quad(DVec3::ZERO, DVec3::X, DVec3::Z * 2.0)]);
        assert_eq!(d[15], 0.0);
        assert_eq!((d[3], d[4]), (1.0, 0.0));
        assert_eq!(d[7], 2.0 / LENGTH_FLOOR_M, "lz/l2 with a zero-width panel");
        // uniform heights: a quarter of the points per bin
        for (b, share) in d[17..21].iter().enumerate() {
            assert!(close(*share, 0.25, 0.05), "bin {b} = {share}");
        }
        assert!(close(d[11], 4.0 / 12.0, 0.03), "Vz of uniform [0, 2]");
    }

    #[test]
    fn union_of_leaves_matches_sampling_the_union() {
        // Two stacked boxes described as one union and as one merged mesh agree within
        // sampling noise (two independent 1024-point samples: a few per cent).
        let a = cuboid(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.5));
        let b = cuboid(DVec3::new(0.0, 0.0, 0.5), DVec3::new(1.0, 1.0, 1.5));
        let union = describe(&[a.clone(), b.clone()]);
        let mut merged = a.clone();
        let offset = merged.points_world.len() as u32;
        merged.points_world.extend(&b.points_world);
        merged.triangles.extend(b.triangles.iter().map(|t| t.map(|i| i + offset)));
        let single = describe(&[merged]);
        for i in 0..SHAPE_DIMS {
            assert!(close(union[i], single[i], 0.05 + 0.05 * single[i].abs()), "feature {i}: {} vs {}", union[i], single[i]);
        }
    }

    #[test]
    fn samples_are_deterministic_and_seeded_by_id() {
        let m = cuboid(DVec3::ZERO, DVec3::ONE);
        assert_eq!(LeafSamples::of_mesh(&m, "/a", 1), LeafSamples::of_mesh(&m, "/a", 1));
        assert_ne!(LeafSamples::of_mesh(&m, "/a", 1).z_sorted, LeafSamples::of_mesh(&m, "/b", 1).z_sorted);
    }
}
