//! A trial's scene: the task's objects on the table in the robot's base
//! frame, and the camera that sees them.
//!
//! The base frame is the table's: z up, the table top at `z = 0`, the
//! Panda's base at the origin, its workspace toward +x. The camera stands
//! across the table and looks back at the objects, in OpenCV's camera
//! convention (x right, y down, z forward), as affkp-data's scenes do.

use std::f64::consts::PI;

use affkp_core::CameraIntrinsics;
use affkp_data::{PlacedTool, Scene, Tool, ToolCategory};
use affkp_frames::{AffordanceFrame, FrameTolerance, Preference, preferred_frame};
use affkp_franka::Task;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// What an object is for in its task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The object the hand picks up (tomato, knife, spoon, cup).
    Held,
    /// The object the task acts on (the bowl, the sausage).
    Target,
}

/// One object of a trial: a procedural tool placed on the table.
#[derive(Clone, Debug, PartialEq)]
pub struct SimObject {
    /// The tool in its own frame (affkp-data's convention: z up, resting
    /// on `z = 0`).
    pub tool: Tool,
    /// Its pose in the base frame.
    pub base_from_tool: Isometry3<f64>,
    /// Its role in the task.
    pub role: Role,
}

/// The objects of a trial and the camera.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialScene {
    /// The task the scene is for.
    pub task: Task,
    /// The objects.
    pub objects: Vec<SimObject>,
    /// The camera's intrinsics.
    pub camera: CameraIntrinsics,
    /// The base frame in the camera frame.
    pub camera_from_base: Isometry3<f64>,
}

/// Where random scenes put their objects and the camera (metres, degrees).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneSpec {
    /// Centre of the placement area on the table, base frame.
    pub center_m: [f64; 2],
    /// Half extents of the placement area along base x and y.
    pub half_extent_m: [f64; 2],
    /// Least gap between two objects' bounding circles.
    pub gap_m: f64,
    /// Range of the camera's distance to the area's centre.
    pub distance_m: [f64; 2],
    /// Range of the camera's elevation above the table.
    pub elevation_deg: [f64; 2],
    /// Range of the camera's azimuth about the area's centre, from base +x
    /// (0 looks back at the robot).
    pub azimuth_deg: [f64; 2],
    /// The camera.
    pub camera: CameraIntrinsics,
}

impl Default for SceneSpec {
    fn default() -> Self {
        SceneSpec {
            center_m: [0.5, 0.0],
            half_extent_m: [0.12, 0.22],
            gap_m: 0.03,
            distance_m: [0.65, 0.8],
            elevation_deg: [50.0, 70.0],
            azimuth_deg: [-30.0, 30.0],
            camera: CameraIntrinsics::umd_kinect(),
        }
    }
}

/// Largest cup radius a wrap scene draws: the Franka Hand opens 0.08 m and
/// must pass around the cup with room to spare.
pub const MAX_CUP_RADIUS_M: f64 = 0.035;
/// Tallest cup a wrap scene draws: the tilted hand's palm clears its rim.
pub const MAX_CUP_HEIGHT_M: f64 = 0.10;
/// Largest tomato radius a tomato scene draws (the hand opens 0.08 m).
pub const MAX_TOMATO_RADIUS_M: f64 = 0.033;

/// How many times [`TrialScene::random`] draws a task's tools anew when
/// they do not fit the placement area together.
pub const SCENE_REDRAWS: usize = 20;

/// The categories of a task's objects: (held, target).
pub const fn task_objects(task: Task) -> (ToolCategory, Option<ToolCategory>) {
    match task {
        Task::Tomato => (ToolCategory::Tomato, Some(ToolCategory::Bowl)),
        Task::Cut => (ToolCategory::Knife, Some(ToolCategory::Sausage)),
        Task::Scoop => (ToolCategory::Spoon, Some(ToolCategory::Bowl)),
        Task::Wrap => (ToolCategory::Cup, None),
    }
}

/// A camera at `eye` looking at `target`, world z up, OpenCV convention.
fn look_at(eye: &Point3<f64>, target: &Point3<f64>) -> Isometry3<f64> {
    let f = (target - eye).try_normalize(1e-12).unwrap_or(-Vector3::z());
    let x = f
        .cross(&Vector3::z())
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let y = f.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, f]));
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    )
    .inverse()
}

/// Whether a drawn tool fits its task's hand (see the size limits above).
fn fits(task: Task, tool: &Tool) -> bool {
    let [lo, hi] = tool.bounds();
    match (task, tool.category) {
        (Task::Wrap, ToolCategory::Cup) => {
            (hi.x - lo.x) / 2.0 <= MAX_CUP_RADIUS_M && hi.z - lo.z <= MAX_CUP_HEIGHT_M
        }
        (Task::Tomato, ToolCategory::Tomato) => (hi.x - lo.x) / 2.0 <= MAX_TOMATO_RADIUS_M,
        _ => true,
    }
}

fn check_range(name: &'static str, r: [f64; 2], lo: f64, hi: f64) -> Result<()> {
    if r.iter().all(|v| v.is_finite()) && r[0] <= r[1] && r[0] >= lo && r[1] <= hi {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name,
            value: if r[0].is_finite() { r[1] } else { r[0] },
            expected: "an ordered, finite range within its documented bounds",
        })
    }
}

impl SceneSpec {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_range("center_m", [self.center_m[0], self.center_m[0]], -1.0, 1.0)?;
        check_range("center_m", [self.center_m[1], self.center_m[1]], -1.0, 1.0)?;
        check_range("half_extent_m", [0.0, self.half_extent_m[0]], 0.0, 0.5)?;
        check_range("half_extent_m", [0.0, self.half_extent_m[1]], 0.0, 0.5)?;
        check_range("gap_m", [0.0, self.gap_m], 0.0, 0.3)?;
        check_range("distance_m", self.distance_m, 0.2, 3.0)?;
        check_range("elevation_deg", self.elevation_deg, 10.0, 90.0)?;
        check_range("azimuth_deg", self.azimuth_deg, -180.0, 180.0)?;
        self.camera
            .validate()
            .map_err(|_| SimError::InvalidParameter {
                name: "camera",
                value: self.camera.fx,
                expected: "valid intrinsics",
            })
    }
}

impl TrialScene {
    /// A scene for `task` with its objects (see [`task_objects`]) drawn
    /// from affkp-data's catalogue and placed at random positions and yaws
    /// in the placement area, apart by `spec.gap_m`; the camera at a random
    /// distance, elevation and azimuth. The same `(task, spec, seed)` gives
    /// the same scene.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad spec; [`SimError::Scene`]
    /// when the objects do not fit the area after 200 tries each.
    pub fn random(task: Task, spec: &SceneSpec, seed: u64) -> Result<TrialScene> {
        spec.validate()?;
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5117_7a5c_0bb1_e575);
        let (held, target) = task_objects(task);
        // A large pair (a long spoon beside a wide bowl) may not fit the
        // area together: then the whole set is drawn again.
        let mut objects: Vec<SimObject> = Vec::new();
        let mut missing = None;
        for _ in 0..SCENE_REDRAWS {
            objects.clear();
            missing = Self::place(task, spec, held, target, &mut rng, &mut objects);
            if missing.is_none() {
                break;
            }
        }
        if let Some(category) = missing {
            return Err(SimError::Scene {
                task: task.name(),
                reason: format!(
                    "no room for the {category} after {SCENE_REDRAWS} draws of 200 tries (seed {seed})"
                ),
            });
        }
        let target = Point3::new(spec.center_m[0], spec.center_m[1], 0.0);
        let d = rng.random_range(spec.distance_m[0]..=spec.distance_m[1]);
        let el = rng
            .random_range(spec.elevation_deg[0]..=spec.elevation_deg[1])
            .to_radians();
        let az = rng
            .random_range(spec.azimuth_deg[0]..=spec.azimuth_deg[1])
            .to_radians();
        let eye = target + Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * d;
        Ok(TrialScene {
            task,
            objects,
            camera: spec.camera,
            camera_from_base: look_at(&eye, &target),
        })
    }

    /// Draws the task's tools and places them in the area (200 tries
    /// each) into `objects`; the category that found no room, if any.
    fn place(
        task: Task,
        spec: &SceneSpec,
        held: ToolCategory,
        target: Option<ToolCategory>,
        rng: &mut StdRng,
        objects: &mut Vec<SimObject>,
    ) -> Option<ToolCategory> {
        let mut circles: Vec<([f64; 2], f64)> = Vec::new();
        for (category, role) in [(Some(held), Role::Held), (target, Role::Target)] {
            let Some(category) = category else { continue };
            let mut tool = Tool::random(category, rng);
            for _ in 0..200 {
                if fits(task, &tool) {
                    break;
                }
                tool = Tool::random(category, rng);
            }
            let [lo, hi] = tool.bounds();
            let c = Vector3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, 0.0);
            let radius = (hi.x - lo.x).hypot(hi.y - lo.y) / 2.0;
            let mut placed = false;
            for _ in 0..200 {
                let p = [
                    spec.center_m[0] + spec.half_extent_m[0] * rng.random_range(-1.0..=1.0),
                    spec.center_m[1] + spec.half_extent_m[1] * rng.random_range(-1.0..=1.0),
                ];
                if circles
                    .iter()
                    .any(|(q, r)| (p[0] - q[0]).hypot(p[1] - q[1]) < r + radius + spec.gap_m)
                {
                    continue;
                }
                let yaw = rng.random_range(0.0..2.0 * PI);
                let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
                let t = Vector3::new(p[0], p[1], 0.0) - rot * c;
                objects.push(SimObject {
                    tool: tool.clone(),
                    base_from_tool: Isometry3::from_parts(Translation3::from(t), rot),
                    role,
                });
                circles.push((p, radius));
                placed = true;
                break;
            }
            if !placed {
                return Some(category);
            }
        }
        None
    }

    /// A scene from hand-placed objects, with the camera of
    /// [`SceneSpec::default`] at its middle distance, elevation 60 degrees
    /// and azimuth 0.
    pub fn new(task: Task, objects: Vec<SimObject>) -> TrialScene {
        let spec = SceneSpec::default();
        let target = Point3::new(spec.center_m[0], spec.center_m[1], 0.0);
        let el = 60f64.to_radians();
        let eye = target + Vector3::new(el.cos(), 0.0, el.sin()) * 0.72;
        TrialScene {
            task,
            objects,
            camera: spec.camera,
            camera_from_base: look_at(&eye, &target),
        }
    }

    /// The camera's centre in the base frame.
    pub fn camera_position(&self) -> Point3<f64> {
        Point3::from(self.camera_from_base.inverse().translation.vector)
    }

    /// The first object with this role.
    pub fn object(&self, role: Role) -> Option<&SimObject> {
        self.objects.iter().find(|o| o.role == role)
    }

    /// The scene as affkp-data's [`Scene`], to render the RGB-D image that
    /// perception sees (`scene.render(&noise, seed)`); light from above and
    /// a plain table.
    pub fn to_data_scene(&self) -> Scene {
        Scene {
            camera: self.camera,
            camera_from_world: self.camera_from_base,
            tools: self
                .objects
                .iter()
                .map(|o| PlacedTool {
                    tool: o.tool.clone(),
                    camera_from_tool: self.camera_from_base * o.base_from_tool,
                })
                .collect(),
            light: self.camera_from_base * Vector3::new(0.3, 0.2, 1.0).normalize(),
            table_color: [0.62, 0.45, 0.30],
            table_stripes: 15.0,
        }
    }
}

/// The ground-truth affordance frames of a scene, in the base frame: every
/// region of every object, its keypoints resolved for the scene's camera
/// (affkp-data's rules), the frame by affkp-frames' rule with the ordering
/// of symmetric pairs whose approach axis faces the camera
/// ([`preferred_frame`], the choice a perception pipeline makes), moved into
/// the base frame. Objects in scene order, regions in catalogue order.
///
/// # Errors
/// [`SimError::Frame`] for degenerate keypoints (none in the catalogue).
pub fn ground_truth_frames(scene: &TrialScene) -> Result<Vec<AffordanceFrame>> {
    let base_from_camera = scene.camera_from_base.inverse();
    let mut out = Vec::new();
    for o in &scene.objects {
        let camera_from_tool = scene.camera_from_base * o.base_from_tool;
        for r in &o.tool.regions {
            let kp = affkp_core::Keypoints(r.keypoints.map(|k| k.resolve(&camera_from_tool)));
            let f = preferred_frame(
                r.affordance,
                &kp,
                r.symmetry,
                &Preference::default(),
                &FrameTolerance::default(),
            )?;
            out.push(f.transformed(&base_from_camera));
        }
    }
    Ok(out)
}
