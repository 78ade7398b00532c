//! Data sets: a synthetic RGB-D affordance generator with ground truth, and
//! readers for the UMD part-affordance and AffKp keypoint layouts.
//!
//! This crate is a placeholder until its issue lands.
