//! Evaluation metrics of FAKP-Net: the weighted F-measure (Margolin et al.,
//! CVPR 2014) of affordance maps, and NMSE / PCK3D of affordance keypoints.
//!
//! This crate is a placeholder until its issue lands.
