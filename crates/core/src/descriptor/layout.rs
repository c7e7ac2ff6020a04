//! The 7-d layout descriptor of an ordered pair of nodes (Appendix B).

use crate::mesh::Aabb;

/// Dimensions of the layout descriptor.
pub const LAYOUT_DIMS: usize = 7;

/// Names of the 7 features, in order.
pub const LAYOUT_FEATURES: [&str; LAYOUT_DIMS] =
    ["dzmin", "x.zmin-y.zmax", "x.zmax-y.zmin", "centre_dist", "box_dist", "overlap/x", "overlap/y"];

/// Footprints smaller than this (1 cm²) count as this in overlap ratios, so a pole or a
/// flat vertical panel still gets a finite ratio.
pub const FOOTPRINT_FLOOR_M2: f64 = 1e-4;

/// `D_s(x, y)`: vertical offsets (support), ground-plane separations, footprint overlaps.
pub fn layout_descriptor(x: &Aabb, y: &Aabb) -> [f64; LAYOUT_DIMS] {
    let overlap = x.ground_overlap(y);
    [
        x.min.z - y.min.z,
        x.min.z - y.max.z,
        x.max.z - y.min.z,
        x.ground_centre_distance(y),
        x.ground_distance(y),
        overlap / x.ground_area().max(FOOTPRINT_FLOOR_M2),
        overlap / y.ground_area().max(FOOTPRINT_FLOOR_M2),
    ]
}

/// `D_s(y, x)` from `D_s(x, y)`, exactly: the vertical offsets negated (the second
/// and third swapped), the distances kept, the two overlap ratios swapped. The parser
/// scores every pair in both orders, and this halves the box arithmetic.
pub fn reversed(d: &[f64; LAYOUT_DIMS]) -> [f64; LAYOUT_DIMS] {
    [-d[0], -d[2], -d[1], d[3], d[4], d[6], d[5]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn aabb(min: [f64; 3], max: [f64; 3]) -> Aabb {
        Aabb { min: DVec3::from(min), max: DVec3::from(max) }
    }

    #[test]
    fn the_reversed_descriptor_is_the_descriptor_of_the_reversed_pair() {
        let stand = aabb([0.0, 0.0, 0.0], [0.5, 0.4, 0.6]);
        let lamp = aabb([0.1, 0.13, 0.6], [0.3, 0.3, 1.07]);
        let far = aabb([3.3, -1.7, 0.2], [4.1, 0.0, 2.9]);
        for (x, y) in [(&lamp, &stand), (&stand, &far), (&far, &lamp), (&lamp, &lamp)] {
            let (forward, back) = (layout_descriptor(x, y), layout_descriptor(y, x));
            // Exactly equal (a zero offset may come back as −0, which is equal).
            assert_eq!(reversed(&forward), back, "{x:?} {y:?}");
        }
    }

    #[test]
    fn lamp_on_a_nightstand() {
        // nightstand 0.5 x 0.4 x 0.6 m, lamp 0.2 x 0.2 x 0.4 m standing on it.
        let stand = aabb([0.0, 0.0, 0.0], [0.5, 0.4, 0.6]);
        let lamp = aabb([0.1, 0.1, 0.6], [0.3, 0.3, 1.0]);
        let d = layout_descriptor(&lamp, &stand);
        assert!((d[0] - 0.6).abs() < 1e-12, "zmin offset");
        assert!(d[1].abs() < 1e-12, "support offset: lamp bottom on stand top");
        assert!((d[2] - 1.0).abs() < 1e-12);
        let centre = ((0.2f64 - 0.25).powi(2) + (0.2f64 - 0.2).powi(2)).sqrt();
        assert!((d[3] - centre).abs() < 1e-12);
        assert_eq!(d[4], 0.0, "footprints overlap");
        assert!((d[5] - 1.0).abs() < 1e-12, "lamp footprint fully over the stand");
        assert!((d[6] - 0.04 / 0.2).abs() < 1e-12, "share of the stand's footprint");
    }

    #[test]
    fn two_boxes_apart_have_the_exact_gap() {
        let a = aabb([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        let b = aabb([3.0, 0.0, 0.0], [4.0, 1.0, 2.0]);
        let d = layout_descriptor(&a, &b);
        assert_eq!(d[0], 0.0);
        assert_eq!(d[1], -2.0);
        assert_eq!(d[2], 1.0);
        assert!((d[3] - 3.0).abs() < 1e-12);
        assert!((d[4] - 2.0).abs() < 1e-12);
        assert_eq!((d[5], d[6]), (0.0, 0.0));
    }

    #[test]
    fn stacked_boxes_support_and_overlap() {
        // same footprint, one on top of the other
        let bottom = aabb([0.0, 0.0, 0.0], [1.0, 2.0, 0.5]);
        let top = aabb([0.0, 0.0, 0.5], [1.0, 2.0, 0.7]);
        let d = layout_descriptor(&top, &bottom);
        assert_eq!(d[1], 0.0, "support offset 0");
        assert_eq!((d[5], d[6]), (1.0, 1.0), "overlap ratios 1");
        // a smaller box on top: overlap ratios 1 and the area ratio
        let small = aabb([0.0, 0.0, 0.5], [0.5, 1.0, 0.7]);
        let d = layout_descriptor(&small, &bottom);
        assert_eq!(d[1], 0.0);
        assert!((d[5] - 1.0).abs() < 1e-12);
        assert!((d[6] - 0.25).abs() < 1e-12);
    }
}
