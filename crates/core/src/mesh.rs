//! Triangle meshes in the canonical frame (metres, Z up, world space) and the
//! axis-aligned boxes the descriptors are built from.

use glam::DVec3;

/// An axis-aligned bounding box in metres, Z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

impl Aabb {
    /// The box that contains nothing; the identity of [`Aabb::union`].
    pub const EMPTY: Aabb = Aabb { min: DVec3::splat(f64::INFINITY), max: DVec3::splat(f64::NEG_INFINITY) };

    /// The box of a set of points.
    pub fn of_points(points: &[DVec3]) -> Aabb {
        points.iter().fold(Aabb::EMPTY, |b, &p| Aabb { min: b.min.min(p), max: b.max.max(p) })
    }

    /// The smallest box containing both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// Side lengths.
    pub fn extent(&self) -> DVec3 {
        (self.max - self.min).max(DVec3::ZERO)
    }

    /// Length of the 3-d diagonal.
    pub fn diagonal(&self) -> f64 {
        self.extent().length()
    }

    /// Area of the box's footprint on the ground plane.
    pub fn ground_area(&self) -> f64 {
        let e = self.extent();
        e.x * e.y
    }

    /// Area of the intersection of the two footprints on the ground plane.
    pub fn ground_overlap(&self, other: &Aabb) -> f64 {
        let dx = (self.max.x.min(other.max.x) - self.min.x.max(other.min.x)).max(0.0);
        let dy = (self.max.y.min(other.max.y) - self.min.y.max(other.min.y)).max(0.0);
        dx * dy
    }

    /// Distance between two boxes in 3-d (0 when they touch or overlap).
    pub fn distance(&self, other: &Aabb) -> f64 {
        (self.min - other.max).max(other.min - self.max).max(DVec3::ZERO).length()
    }

    /// Distance between the two footprints on the ground plane (0 when they touch or overlap).
    pub fn ground_distance(&self, other: &Aabb) -> f64 {
        let dx = (self.min.x - other.max.x).max(other.min.x - self.max.x).max(0.0);
        let dy = (self.min.y - other.max.y).max(other.min.y - self.max.y).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    /// Distance between the centres of the two footprints on the ground plane.
    pub fn ground_centre_distance(&self, other: &Aabb) -> f64 {
        let a = (self.min + self.max) * 0.5;
        let b = (other.min + other.max) * 0.5;
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2)).sqrt()
    }
}

/// A triangle mesh in the canonical frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, metres, Z up, world space.
    pub points_world: Vec<DVec3>,
    /// Vertex-index triples; every index is in range (checked by the reader).
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// The three corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.points_world[a as usize], self.points_world[b as usize], self.points_world[c as usize]]
    }

    /// Area of triangle `t` in square metres.
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.corners(t);
        0.5 * (b - a).cross(c - a).length()
    }

    /// Total surface area in square metres.
    pub fn area_m2(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Bounding box of the vertices that triangles use.
    pub fn aabb(&self) -> Aabb {
        Aabb::of_points(&self.points_world)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(min: DVec3, max: DVec3) -> Aabb {
        Aabb { min, max }
    }

    #[test]
    fn ground_distance_of_separated_boxes_is_the_gap() {
        let a = unit_box(DVec3::ZERO, DVec3::ONE);
        let b = unit_box(DVec3::new(4.0, 5.0, 0.0), DVec3::new(5.0, 6.0, 1.0));
        // gaps 3 in x and 4 in y: a 3-4-5 triangle
        assert!((a.ground_distance(&b) - 5.0).abs() < 1e-12);
        assert_eq!(a.ground_distance(&a), 0.0);
    }

    #[test]
    fn overlap_of_nested_footprints_is_the_smaller_area() {
        let a = unit_box(DVec3::ZERO, DVec3::new(2.0, 2.0, 1.0));
        let b = unit_box(DVec3::new(0.5, 0.5, 1.0), DVec3::new(1.5, 1.0, 2.0));
        assert!((a.ground_overlap(&b) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn area_of_a_right_triangle() {
        let m = TriMesh { points_world: vec![DVec3::ZERO, DVec3::X * 2.0, DVec3::Y * 3.0], triangles: vec![[0, 1, 2]] };
        assert!((m.area_m2() - 3.0).abs() < 1e-12);
    }
}

/// Simple meshes for tests, fixtures and benchmarks.
pub mod primitives {
    use super::TriMesh;
    use glam::DVec3;

    /// A closed axis-aligned box (12 triangles).
    pub fn cuboid(min: DVec3, max: DVec3) -> TriMesh {
        let p = |i: u32| {
            DVec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        };
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        TriMesh {
            points_world: (0..8).map(p).collect(),
            triangles: quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect(),
        }
    }

    /// A rectangle spanned by two edge vectors from `origin` (2 triangles).
    pub fn quad(origin: DVec3, u: DVec3, v: DVec3) -> TriMesh {
        TriMesh { points_world: vec![origin, origin + u, origin + u + v, origin + v], triangles: vec![[0, 1, 2], [0, 2, 3]] }
    }

    /// A box subdivided into `n`×`n` quads per face, for meshes of a chosen triangle count.
    pub fn tessellated_cuboid(min: DVec3, max: DVec3, n: u32) -> TriMesh {
        let mut mesh = TriMesh { points_world: Vec::new(), triangles: Vec::new() };
        let e = max - min;
        let faces = [
            (min, DVec3::new(e.x, 0.0, 0.0), DVec3::new(0.0, e.y, 0.0)),
            (min + DVec3::new(0.0, 0.0, e.z), DVec3::new(e.x, 0.0, 0.0), DVec3::new(0.0, e.y, 0.0)),
            (min, DVec3::new(e.x, 0.0, 0.0), DVec3::new(0.0, 0.0, e.z)),
            (min + DVec3::new(0.0, e.y, 0.0), DVec3::new(e.x, 0.0, 0.0), DVec3::new(0.0, 0.0, e.z)),
            (min, DVec3::new(0.0, e.y, 0.0), DVec3::new(0.0, 0.0, e.z)),
            (min + DVec3::new(e.x, 0.0, 0.0), DVec3::new(0.0, e.y, 0.0), DVec3::new(0.0, 0.0, e.z)),
        ];
        for (o, u, v) in faces {
            let base = mesh.points_world.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    mesh.points_world.push(o + u * (i as f64 / n as f64) + v * (j as f64 / n as f64));
                }
            }
            for j in 0..n {
                for i in 0..n {
                    let a = base + j * (n + 1) + i;
                    mesh.triangles.push([a, a + 1, a + n + 2]);
                    mesh.triangles.push([a, a + n + 2, a + n + 1]);
                }
            }
        }
        mesh
    }
}
