//! Mean-shift voting: from per-point keypoint offsets to affordance regions
//! with four keypoints each.
//!
//! This crate is a placeholder until its issue lands.
