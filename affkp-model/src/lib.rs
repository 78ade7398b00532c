//! FAKP-Net: a backend-generic network that predicts per-point affordance
//! labels and offsets to four keypoints, with its losses and training loop.
//!
//! This crate is a placeholder until its issue lands.
