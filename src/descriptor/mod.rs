//! Shape and layout descriptors (paper Appendices A and B).
//!
//! Each leaf is sampled once ([`samples::LeafSamples`]); the 21-d shape descriptor of any
//! union of leaves (an object, a group) is computed from those samples without touching
//! triangles again ([`shape`]); the 7-d layout descriptor of an ordered pair of nodes needs
//! only their bounding boxes ([`layout`]).

pub mod layout;
pub mod samples;
pub mod shape;

pub use layout::{layout_descriptor, LAYOUT_DIMS};
pub use samples::{sample_scene, LeafSamples, SAMPLES_PER_LEAF};
pub use shape::{shape_descriptor, SHAPE_DIMS};
