//! Subdivision of coarse meshes (being written).
