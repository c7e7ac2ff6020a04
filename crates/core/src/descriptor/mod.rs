//! Shape and layout descriptors (paper Appendices A and B).
//!
//! Each leaf is sampled once ([`samples::LeafSamples`]); the 21-d shape descriptor of any
//! union of leaves (an object, a group) is computed from those samples without touching
//! triangles again ([`shape`]); the 7-d layout descriptor of an ordered pair of nodes needs
//! only their bounding boxes ([`layout`]).

pub mod layout;
pub mod samples;
pub mod shape;

pub use layout::{layout_descriptor, reversed, LAYOUT_DIMS};
pub use samples::{sample_scene, LeafSamples, SAMPLES_PER_LEAF};
pub use shape::{shape_descriptor, SHAPE_DIMS};

/// A fingerprint of the descriptors (one-pipeline issue, item 6): the hash of the shape and layout descriptors this build computes on a
/// fixed probe (a table of five boxes, a slanted panel, a tessellated box). A grammar
/// records the id it was learned with, and one learned with other descriptors (another
/// sampling, another feature) refuses to load instead of scoring shapes it cannot read.
/// Any change to sampling or to a feature changes it; changes elsewhere do not.
pub fn descriptor_id() -> &'static str {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        use crate::mesh::primitives::{cuboid, quad, tessellated_cuboid};
        use crate::scene::{Leaf, Scene};
        use glam::DVec3;
        use sha2::{Digest, Sha256};
        let v = DVec3::new;
        let mut meshes = vec![cuboid(v(0.0, 0.0, 0.7), v(1.2, 0.6, 0.75))];
        for (x, y) in [(0.0, 0.0), (1.15, 0.0), (0.0, 0.55), (1.15, 0.55)] {
            meshes.push(cuboid(v(x, y, 0.0), v(x + 0.05, y + 0.05, 0.7)));
        }
        meshes.push(quad(v(2.0, 0.0, 0.0), v(0.3, 0.1, 0.0), v(0.0, 0.2, 1.5)));
        meshes.push(tessellated_cuboid(v(-1.0, 2.0, 0.0), v(-0.2, 2.4, 1.8), 3));
        let leaves = meshes
            .into_iter()
            .enumerate()
            .map(|(i, mesh)| Leaf { id: format!("/probe/leaf_{i}"), area_m2: mesh.area_m2(), mesh })
            .collect();
        let probe = Scene { id: "probe".into(), source: Default::default(), leaves, truth: None };
        let samples = sample_scene(&probe, 0);
        let n = probe.leaves.len();
        let mut values: Vec<f64> = vec![SAMPLES_PER_LEAF as f64, SHAPE_DIMS as f64, LAYOUT_DIMS as f64];
        for i in 0..n {
            values.extend(shape_descriptor(&samples, &[i]));
        }
        values.extend(shape_descriptor(&samples, &(0..5).collect::<Vec<_>>()));
        values.extend(shape_descriptor(&samples, &(0..n).collect::<Vec<_>>()));
        for i in 0..n {
            for j in 0..n {
                values.extend(layout_descriptor(&samples[i].aabb, &samples[j].aabb));
            }
        }
        // Six significant digits: far above floating-point noise, far below any change of
        // what is computed.
        let text: String = values.iter().map(|x| format!("{x:.5e};")).collect();
        Sha256::digest(text.as_bytes()).iter().take(8).map(|b| format!("{b:02x}")).collect()
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_descriptor_id_is_a_stable_short_hash() {
        let id = super::descriptor_id();
        assert_eq!(id.len(), 16);
        assert!(id.chars().all(|c| c.is_ascii_hexdigit()));
        assert_eq!(id, super::descriptor_id());
    }
}
