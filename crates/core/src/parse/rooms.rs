//! Rooms of a whole floor (scale issue, item 2). A stage holding several rooms (a floor of
//! a house, an apartment) is cut into rooms before any search, each parsed on its own by
//! the grammar of its type, and the rooms joined as `house → room → groups → objects`.
//! The cut comes from architecture only: a room is the footprint of a floor, the one part
//! of a room every export has and no furniture looks like (a large, thin, horizontal
//! mesh at the bottom of the stage). Gaps alone do not make rooms: an office's areas stand
//! five metres apart in one room (docs/algorithm.md, "Rooms").
//!
//! Floors are found largest first; a slab whose inner point lies on a floor already found
//! is a rug on it, not a floor. Floors that touch (within [`RoomOptions::touching_m`]) are
//! one room, a floor split by material, unless a wall stands on the line between them;
//! floors apart are rooms apart. Every other leaf goes to the floor under the centre of
//! its box, or the nearest floor; where most leaves stand on no floor, the slabs were rugs
//! and the stage is one room.

use glam::{DVec2, DVec3};

use crate::mesh::{Aabb, TriMesh};
use crate::scene::{Content, Scene};

/// The root label of a stage of several rooms: `house → room → groups → objects`, each
/// room labeled with its scene type (`docs/formats.md`).
pub const HOUSE: &str = "house";

/// The rooms of an annotated house as scenes of their own, each with its room's tree as
/// its truth and the id `HOUSE_ID#k`; any other scene as it is. Leaves of the house in no
/// room are left out.
pub fn annotated_rooms(scene: Scene) -> Vec<Scene> {
    let rooms = match &scene.truth {
        Some(t) if t.label == HOUSE => match &t.content {
            Content::Children(rooms) => rooms.clone(),
            Content::Leaves(_) => Vec::new(),
        },
        _ => return vec![scene],
    };
    rooms
        .iter()
        .enumerate()
        .map(|(k, room)| {
            let mut leaves = room.leaf_indices();
            leaves.sort_unstable();
            let mut sub = scene.subset(&leaves);
            sub.id = format!("{}#{k}", scene.id);
            sub.truth = room.restrict(&leaves);
            sub
        })
        .collect()
}

/// How the rooms found in annotated houses compare with their true rooms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RoomsFound {
    /// Houses looked at.
    pub houses: usize,
    /// Their true rooms.
    pub true_rooms: usize,
    /// Rooms found in them.
    pub found: usize,
    /// Rooms found with exactly the meshes of a true room.
    pub exact: usize,
}

/// The rooms [`find_rooms`] finds in an annotated house, as scenes of their own (ids
/// `HOUSE_ID#k`), each with the truth over its leaves: the true room's tree where it lies
/// in one room, else the house's tree over them. Any other scene as it is. Evaluation
/// scores these, so a room is judged by the rooms the parser would cut.
pub fn found_rooms(scene: Scene, options: &RoomOptions, tally: &mut RoomsFound) -> Vec<Scene> {
    let true_rooms: Vec<Vec<usize>> = match &scene.truth {
        Some(t) if t.label == HOUSE => match &t.content {
            Content::Children(rooms) => rooms
                .iter()
                .map(|r| {
                    let mut l = r.leaf_indices();
                    l.sort_unstable();
                    l
                })
                .collect(),
            Content::Leaves(_) => Vec::new(),
        },
        _ => return vec![scene],
    };
    let found = find_rooms(&scene, options);
    tally.houses += 1;
    tally.true_rooms += true_rooms.len();
    tally.found += found.len();
    tally.exact += found.iter().filter(|f| true_rooms.contains(f)).count();
    found
        .iter()
        .enumerate()
        .map(|(k, leaves)| {
            let mut sub = scene.subset(leaves);
            sub.id = format!("{}#{k}", scene.id);
            sub.truth = sub.truth.map(|t| match t.content {
                Content::Children(mut rooms) if rooms.len() == 1 => rooms.remove(0),
                content => crate::scene::Node { label: t.label, content },
            });
            sub
        })
        .collect()
}

/// What makes a floor and a room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomOptions {
    /// A floor covers at least this much ground (m²).
    pub min_floor_m2: f64,
    /// A floor is at most this thick (m).
    pub max_floor_thickness_m: f64,
    /// A floor's bottom lies at most this far above the lowest leaf of the stage (m).
    pub floor_level_m: f64,
    /// Floors whose footprints are this close (m) touch: one room unless a wall stands
    /// between them; a wall within this distance of both floors stands between them.
    pub touching_m: f64,
    /// A wall is at least this tall (m), at most [`WALL_MAX_THICKNESS_M`] thick and twice
    /// that long.
    pub min_wall_height_m: f64,
    /// At least this share of the other leaves stands on the floors (the centre of its box
    /// on one): else the slabs are rugs, and the stage one room.
    pub min_share_on_floors: f64,
}

/// A wall between two rooms is at most this thick (m).
const WALL_MAX_THICKNESS_M: f64 = 0.5;

impl Default for RoomOptions {
    fn default() -> Self {
        RoomOptions {
            min_floor_m2: 2.0,
            max_floor_thickness_m: 0.3,
            floor_level_m: 0.5,
            touching_m: 0.05,
            min_wall_height_m: 1.5,
            min_share_on_floors: 0.5,
        }
    }
}

/// The rooms of `scene`: a partition of its leaves, each room's leaves ascending, rooms in
/// the order of their first leaf. One room (every leaf) when the stage has fewer than two
/// separate floors.
pub fn find_rooms(scene: &Scene, options: &RoomOptions) -> Vec<Vec<usize>> {
    let everything = || vec![(0..scene.leaves.len()).collect::<Vec<usize>>()];
    let boxes: Vec<Aabb> = scene.leaves.iter().map(|l| l.mesh.aabb()).collect();
    let floors = floors(scene, &boxes, options);
    if floors.len() < 2 {
        return everything();
    }
    let rooms = join_adjacent(&floors, &boxes, options);
    if rooms.iter().max().map_or(0, |&r| r + 1) < 2 {
        return everything();
    }
    let footprints: Vec<Footprint> = floors.iter().map(|&f| Footprint::of(&scene.leaves[f].mesh)).collect();
    // Floors carry their rooms: where most of the rest stands on none of them, the slabs
    // are rugs of a room with no floor mesh (a clean bedroom's two rugs).
    let others = boxes.len() - floors.len();
    let on_floors =
        (0..boxes.len()).filter(|i| !floors.contains(i) && footprints.iter().any(|fp| fp.contains(centre(&boxes[*i])))).count();
    if (on_floors as f64) < options.min_share_on_floors * others as f64 {
        return everything();
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); rooms.iter().max().map_or(0, |&r| r + 1)];
    for (leaf, b) in boxes.iter().enumerate() {
        let floor = match floors.iter().position(|&f| f == leaf) {
            Some(i) => i,
            None => {
                let c = centre(b);
                footprints.iter().position(|fp| fp.contains(c)).unwrap_or_else(|| {
                    // Off every floor: the nearest one, by ground distance, then centres.
                    (0..floors.len())
                        .min_by(|&i, &j| {
                            let key =
                                |k: usize| (boxes[floors[k]].ground_distance(b), boxes[floors[k]].ground_centre_distance(b));
                            key(i).partial_cmp(&key(j)).unwrap_or(std::cmp::Ordering::Equal)
                        })
                        .expect("two floors or more")
                })
            }
        };
        members[rooms[floor]].push(leaf);
    }
    members.retain(|m| !m.is_empty());
    members.sort_by_key(|m| m[0]);
    members
}

/// The leaves that are floors, largest first: large, thin, level slabs at the bottom of
/// the stage, none lying on another.
fn floors(scene: &Scene, boxes: &[Aabb], options: &RoomOptions) -> Vec<usize> {
    let lowest = boxes.iter().map(|b| b.min.z).fold(f64::INFINITY, f64::min);
    let mut slabs: Vec<usize> = (0..boxes.len())
        .filter(|&i| {
            let (b, e) = (&boxes[i], boxes[i].extent());
            b.ground_area() >= options.min_floor_m2
                && e.z <= options.max_floor_thickness_m
                && b.min.z <= lowest + options.floor_level_m
        })
        .collect();
    slabs.sort_by(|&a, &b| boxes[b].ground_area().total_cmp(&boxes[a].ground_area()).then(a.cmp(&b)));
    let mut found: Vec<(usize, Footprint)> = Vec::new();
    for s in slabs {
        let footprint = Footprint::of(&scene.leaves[s].mesh);
        let Some(inner) = footprint.inner_point() else { continue };
        if found.iter().any(|(_, f)| f.contains(inner)) {
            continue; // a rug on a floor
        }
        found.push((s, footprint));
    }
    found.into_iter().map(|(s, _)| s).collect()
}

/// The room of each floor: floors that touch share a room unless a wall stands between
/// them (a wall-like leaf whose box touches both floors' boxes).
fn join_adjacent(floors: &[usize], boxes: &[Aabb], options: &RoomOptions) -> Vec<usize> {
    let walls: Vec<&Aabb> = boxes
        .iter()
        .filter(|b| {
            let e = b.extent();
            e.z >= options.min_wall_height_m && e.x.min(e.y) <= WALL_MAX_THICKNESS_M && e.x.max(e.y) >= 2.0 * WALL_MAX_THICKNESS_M
        })
        .collect();
    let touch = |a: &Aabb, b: &Aabb| a.ground_distance(b) <= options.touching_m;
    let mut room: Vec<usize> = (0..floors.len()).collect();
    fn root(room: &mut [usize], mut i: usize) -> usize {
        while room[i] != i {
            room[i] = room[room[i]];
            i = room[i];
        }
        i
    }
    for i in 0..floors.len() {
        for j in i + 1..floors.len() {
            let (a, b) = (&boxes[floors[i]], &boxes[floors[j]]);
            if !touch(a, b) || walls.iter().any(|w| touch(w, a) && touch(w, b)) {
                continue;
            }
            let (ri, rj) = (root(&mut room, i), root(&mut room, j));
            room[ri.max(rj)] = ri.min(rj);
        }
    }
    // Dense room numbers in floor order.
    let mut number = vec![usize::MAX; floors.len()];
    let mut next = 0;
    (0..floors.len())
        .map(|i| {
            let r = root(&mut room, i);
            if number[r] == usize::MAX {
                number[r] = next;
                next += 1;
            }
            number[r]
        })
        .collect()
}

fn centre(b: &Aabb) -> DVec2 {
    let c: DVec3 = (b.min + b.max) / 2.0;
    DVec2::new(c.x, c.y)
}

/// A floor's ground footprint: its triangles seen from above (the faces of a slab that
/// stand on edge project to nothing and are left out).
struct Footprint {
    triangles: Vec<[DVec2; 3]>,
}

impl Footprint {
    fn of(mesh: &TriMesh) -> Footprint {
        let flat = |p: DVec3| DVec2::new(p.x, p.y);
        let triangles = (0..mesh.triangles.len())
            .map(|t| mesh.corners(t).map(flat))
            .filter(|[a, b, c]| (*b - *a).perp_dot(*c - *a).abs() > 1e-9)
            .collect();
        Footprint { triangles }
    }

    /// Whether `p` is on the footprint (edges included).
    fn contains(&self, p: DVec2) -> bool {
        self.triangles.iter().any(|&[a, b, c]| {
            let (d1, d2, d3) = ((b - a).perp_dot(p - a), (c - b).perp_dot(p - b), (a - c).perp_dot(p - c));
            let eps = 1e-9;
            !((d1 < -eps || d2 < -eps || d3 < -eps) && (d1 > eps || d2 > eps || d3 > eps))
        })
    }

    /// A point surely inside: the centroid of the largest triangle (the centre of an
    /// L-shaped floor's box may lie on its neighbour).
    fn inner_point(&self) -> Option<DVec2> {
        self.triangles.iter().max_by(|x, y| area(x).total_cmp(&area(y))).map(|&[a, b, c]| (a + b + c) / 3.0)
    }
}

fn area(&[a, b, c]: &[DVec2; 3]) -> f64 {
    (b - a).perp_dot(c - a).abs() / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Leaf, Scene, Source};

    fn scene(meshes: Vec<TriMesh>) -> Scene {
        let leaves = meshes
            .into_iter()
            .enumerate()
            .map(|(i, mesh)| Leaf { id: format!("/m{i}"), area_m2: mesh.area_m2(), mesh })
            .collect();
        Scene { id: "t".into(), source: Source::default(), leaves, truth: None }
    }

    fn cuboid(min: [f64; 3], max: [f64; 3]) -> TriMesh {
        crate::mesh::primitives::cuboid(DVec3::from(min), DVec3::from(max))
    }

    /// An L-shaped floor of zero thickness, as ProcTHOR writes them: a fan of triangles.
    fn l_floor(origin: [f64; 2]) -> TriMesh {
        let [x, y] = origin;
        let corners = [[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [2.0, 2.0], [2.0, 4.0], [0.0, 4.0]];
        let points_world = corners.iter().map(|[a, b]| DVec3::new(x + a, y + b, 0.0)).collect();
        TriMesh { points_world, triangles: vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]] }
    }

    #[test]
    fn two_rooms_side_by_side_are_cut_at_their_wall_and_furniture_goes_with_its_floor() {
        let s = scene(vec![
            cuboid([0.0, 0.0, -0.1], [4.0, 4.0, 0.0]), // 0: floor of room A
            cuboid([4.2, 0.0, -0.1], [8.0, 4.0, 0.0]), // 1: floor of room B, 0.2 m away
            cuboid([4.0, 0.0, 0.0], [4.2, 4.0, 2.5]),  // 2: a wall between them
            cuboid([1.0, 1.0, 0.0], [3.0, 3.0, 0.01]), // 3: a rug in A, a slab lying on A
            cuboid([1.0, 1.0, 0.0], [2.0, 3.0, 0.5]),  // 4: a bed in A
            cuboid([6.0, 1.0, 0.0], [7.0, 2.0, 0.8]),  // 5: a table in B
            cuboid([8.5, 1.0, 0.0], [9.0, 1.5, 1.0]),  // 6: a plant just outside B
        ]);
        let rooms = find_rooms(&s, &RoomOptions::default());
        // The wall stands on neither floor and touches both: it goes with the nearer centre.
        assert_eq!(rooms, vec![vec![0, 3, 4], vec![1, 2, 5, 6]]);
    }

    #[test]
    fn touching_floors_are_two_rooms_where_a_wall_stands_on_the_line_between() {
        let s = scene(vec![
            cuboid([0.0, 0.0, -0.1], [4.0, 4.0, 0.0]),
            cuboid([4.0, 0.0, -0.1], [8.0, 4.0, 0.0]),
            cuboid([3.95, 0.0, 0.0], [4.05, 4.0, 2.5]), // the wall on their shared edge
            cuboid([1.0, 1.0, 0.0], [2.0, 3.0, 0.5]),
            cuboid([0.0, 0.0, 0.0], [0.1, 4.0, 2.5]), // A's outer wall, touching A only
        ]);
        assert_eq!(find_rooms(&s, &RoomOptions::default()), vec![vec![0, 2, 3, 4], vec![1]]);
    }

    #[test]
    fn a_floor_split_by_material_with_no_wall_between_is_one_room() {
        let s = scene(vec![
            cuboid([0.0, 0.0, -0.1], [4.0, 4.0, 0.0]), // wood
            cuboid([4.0, 0.0, -0.1], [7.0, 4.0, 0.0]), // tiles, touching
            cuboid([1.0, 1.0, 0.0], [2.0, 3.0, 0.5]),
            cuboid([5.0, 1.0, 0.0], [6.0, 2.0, 0.8]),
        ]);
        assert_eq!(find_rooms(&s, &RoomOptions::default()), vec![vec![0, 1, 2, 3]]);
    }

    #[test]
    fn two_rugs_in_a_room_with_no_floor_mesh_are_not_two_rooms() {
        let s = scene(vec![
            cuboid([0.0, 0.0, 0.0], [2.0, 1.5, 0.01]), // a rug under the bed
            cuboid([4.0, 0.0, 0.0], [6.0, 1.5, 0.01]), // a rug by the sofa
            cuboid([0.5, 0.2, 0.0], [1.5, 1.3, 0.5]),  // the bed, on the first
            cuboid([2.5, 3.0, 0.0], [3.5, 3.5, 1.8]),  // a closet, on neither
            cuboid([6.5, 3.0, 0.0], [7.0, 3.5, 0.6]),  // a nightstand, on neither
            cuboid([0.0, 3.0, 0.0], [1.0, 3.5, 0.8]),  // a desk, on neither
        ]);
        assert_eq!(find_rooms(&s, &RoomOptions::default()), vec![vec![0, 1, 2, 3, 4, 5]]);
    }

    #[test]
    fn no_floor_or_one_floor_is_one_room() {
        let furniture = vec![cuboid([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]), cuboid([20.0, 0.0, 0.0], [21.0, 1.0, 1.0])];
        // Twenty metres apart, but no architecture says they are two rooms.
        assert_eq!(find_rooms(&scene(furniture.clone()), &RoomOptions::default()), vec![vec![0, 1]]);
        let mut one = furniture;
        one.push(cuboid([-1.0, -1.0, -0.1], [5.0, 5.0, 0.0]));
        assert_eq!(find_rooms(&scene(one), &RoomOptions::default()), vec![vec![0, 1, 2]]);
    }

    #[test]
    fn l_shaped_floors_take_what_stands_on_their_own_triangles() {
        // Two L-shaped rooms: A over [0,4]² but its corner [2,4]², which B fills; B over
        // [2,6]² but its corner [4,6]². B's box overlaps A's, and A's box holds B's corner.
        let s = scene(vec![
            l_floor([0.0, 0.0]),                        // 0: A
            l_floor([2.0, 2.0]),                        // 1: B
            cuboid([2.0, 1.95, 0.0], [4.0, 2.05, 2.5]), // 2: a wall between them
            cuboid([0.5, 0.5, 0.0], [1.0, 1.0, 1.0]),   // 3: on A
            cuboid([5.0, 2.5, 0.0], [5.5, 3.0, 1.0]),   // 4: on B
            cuboid([3.6, 3.6, 0.0], [3.9, 3.9, 1.0]),   // 5: in A's box, on B
        ]);
        // The wall's centre is on both floors' edges: it goes with the first floor found.
        assert_eq!(find_rooms(&s, &RoomOptions::default()), vec![vec![0, 2, 3], vec![1, 4, 5]]);
    }
}
