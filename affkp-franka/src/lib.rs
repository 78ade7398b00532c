//! Franka Emika Panda and FR3 kinematics, inverse kinematics and the paper's
//! manipulation tasks as joint trajectories.
//!
//! This crate is a placeholder until its issue lands.
