//! Data sets for affkp: a synthetic RGB-D affordance generator with
//! ground truth, and readers for the UMD part-affordance and AffKp keypoint
//! layouts.

mod error;
mod render;
mod rng;
mod sample;
mod scene;
mod shape;
mod tool;

pub use error::{DataError, Result};
pub use render::DepthNoise;
pub use rng::mix;
pub use sample::{GtRegion, Sample, SamplePaths, parse_keypoints_json, parse_split};
pub use scene::{PlacedTool, Scene, SceneConfig, generate};
pub use shape::{Convex, Hit, Solid};
pub use tool::{KeypointRule, Part, RegionSpec, Tool, ToolCategory};
