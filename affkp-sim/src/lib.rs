//! The FAKP-Net paper's four robot tasks (put a tomato into a bowl, cut a
//! sausage, scoop from a bowl, wrap-grasp and lift a cup) as repeatable
//! trials in a rapier3d world, judged by success rules measured in the
//! simulation.
//!
//! A trial is a thin loop:
//!
//! 1. [`TrialScene::random`]: the task's objects (affkp-data's procedural
//!    tools; see [`task_objects`]) at random poses on the table in the
//!    robot's base frame, and a camera across the table.
//! 2. Frames: [`ground_truth_frames`] from the scene's own keypoints, or a
//!    perception pipeline's frames from the image of
//!    [`TrialScene::to_data_scene`], moved into the base frame.
//! 3. [`hand_trajectory`]: affkp-franka's task waypoints for the frames,
//!    timed into a [`HandTrajectory`] (TCP pose and finger opening over
//!    time); [`HandTrajectory::from_plan`] takes a planned joint
//!    trajectory instead.
//! 4. [`run_trial`]: the table (fixed), the objects as rigid bodies of
//!    their convex pieces ([`convex_pieces`]) with masses and friction, the
//!    Franka Hand's palm and fingers as kinematic bodies driven along the
//!    trajectory; the task's rule ([`trial`] module docs) gives a
//!    [`TrialOutcome`]. [`render_trial`] draws its snapshots.
//!
//! Everything is deterministic: the same seed and inputs give the same
//! outcome. Trials are bounded ([`MAX_STEPS`]) and bad input (NaN poses,
//! empty shapes, missing frames) is a [`SimError`], never a panic.
//!
//! # Example
//!
//! ```
//! use affkp_sim::{ground_truth_frames, hand_trajectory, run_trial, PlanConfig, SceneSpec,
//!     TrialConfig, TrialScene};
//! use affkp_franka::Task;
//!
//! let scene = TrialScene::random(Task::Wrap, &SceneSpec::default(), 7)?;
//! let frames = ground_truth_frames(&scene)?;
//! let path = hand_trajectory(Task::Wrap, &frames, &scene.camera_position(), &PlanConfig::default())?;
//! let outcome = run_trial(Task::Wrap, &scene, &path, &TrialConfig::default())?;
//! assert!(outcome.success, "{:?}", outcome.reason);
//! assert!(outcome.metrics.lift_m.unwrap() >= 0.10);
//! # Ok::<(), affkp_sim::SimError>(())
//! ```

mod convex;
mod error;
mod picture;
pub mod plan;
mod scene;
mod trajectory;
pub mod trial;
mod world;

pub use convex::{ConvexPiece, SHELL_BANDS, WALL_SECTORS, convex_pieces};
pub use error::{Result, SimError};
pub use picture::{RenderConfig, render_trial, save_trial_png};
pub use plan::{
    ACROSS_FRACTION, CUT_CROSSING_RAD, FINGERTIP_TABLE_CLEARANCE_M, KNIFE_GRASP_SHIFT_M,
    PALM_RIM_CLEARANCE_M, PlanConfig, hand_trajectory, hand_waypoints,
};
pub use scene::{
    MAX_CUP_HEIGHT_M, MAX_CUP_RADIUS_M, MAX_TOMATO_RADIUS_M, Role, SCENE_REDRAWS, SceneSpec,
    SimObject, TrialScene, ground_truth_frames, task_objects,
};
pub use trajectory::{HandCommand, HandTrajectory, MotionConfig, Phase, top_down_tcp};
pub use trial::{
    MAX_STEPS, Snapshot, SuccessRules, TrialConfig, TrialMetrics, TrialOutcome, run_trial,
};
pub use world::{
    FINGER_CENTER_Z, FINGER_HALF, PALM_CENTER_Z, PALM_HALF, PhysicsConfig, SimWorld,
    TABLE_THICKNESS_M, TABLE_TOP_XY_M, hand_part_poses,
};

pub use affkp_franka::Task;
