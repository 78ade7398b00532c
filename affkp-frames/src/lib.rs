//! From a keypoint quadruplet to an executable SE(3) frame per affordance
//! region (the paper's frame rules).
//!
//! This crate is a placeholder until its issue lands.
