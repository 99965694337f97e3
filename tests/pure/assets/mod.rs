//! The asset layer, `bumpmap::asset`, without a GPU: the loaders on the shipped
//! assets and small fixtures, every class of bad input, MikkTSpace against tangents
//! worked out by hand, the frame conventions, textures and the sampler against
//! hand-computed values, and the BVH against brute force.

use crate::common;

mod bad_input;
mod bvh;
mod frames;
mod loaders;
mod support;
mod textures;
