//! Random table-top scenes: 1 to 4 tools on a table plane in front of a
//! camera.

use std::f64::consts::PI;

use affkp_core::CameraIntrinsics;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::noise::DepthNoise;
use crate::sample::Sample;
use crate::tool::{Tool, ToolCategory};

/// What a synthetic scene may contain and how it is seen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// The camera (default: the UMD Kinect, 640x480).
    pub camera: CameraIntrinsics,
    /// Fewest tools in a scene (at least 1).
    pub min_tools: usize,
    /// Most tools in a scene.
    pub max_tools: usize,
    /// The categories drawn from, uniformly (default
    /// [`ToolCategory::SCENE_DEFAULT`]).
    pub categories: Vec<ToolCategory>,
    /// Range of the camera's distance to the table point it looks at, metres.
    pub distance_m: [f64; 2],
    /// Range of the camera's elevation above the table plane, degrees
    /// (90 looks straight down).
    pub elevation_deg: [f64; 2],
    /// Tools are centred within this radius of the looked-at point, metres.
    pub placement_radius_m: f64,
    /// Probability that a flat tool whose footprint meets others' is laid
    /// across them instead of being placed elsewhere.
    pub stack_probability: f64,
    /// Probability that a mug or cup lies on its side instead of standing.
    pub tip_probability: f64,
    /// The depth sensor's noise model.
    pub noise: DepthNoise,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            camera: CameraIntrinsics::umd_kinect(),
            min_tools: 1,
            max_tools: 4,
            categories: ToolCategory::SCENE_DEFAULT.to_vec(),
            distance_m: [0.55, 0.85],
            elevation_deg: [50.0, 80.0],
            placement_radius_m: 0.14,
            stack_probability: 0.35,
            tip_probability: 0.2,
            noise: DepthNoise::default(),
        }
    }
}

impl SceneConfig {
    /// The default scene seen by a camera of `width` x `height` pixels with
    /// the UMD Kinect's field of view (handy for small test images).
    pub fn with_size(width: u32, height: u32) -> Result<Self> {
        let k = CameraIntrinsics::umd_kinect();
        let s = width as f64 / 640.0;
        let camera = CameraIntrinsics::new(
            k.fx * s,
            k.fy * s,
            k.cx * s,
            height as f64 * 0.5,
            width,
            height,
        )?;
        Ok(SceneConfig {
            camera,
            ..Default::default()
        })
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`DataError::InvalidConfig`] naming the bad field; camera errors.
    pub fn validate(&self) -> Result<()> {
        self.camera.validate()?;
        let bad = |m: String| Err(DataError::InvalidConfig(m));
        if self.min_tools == 0 || self.min_tools > self.max_tools {
            return bad(format!(
                "tools {}..={} (need 1 <= min <= max)",
                self.min_tools, self.max_tools
            ));
        }
        if self.max_tools > 254 {
            return bad(format!(
                "max_tools {} (instance ids are u8)",
                self.max_tools
            ));
        }
        if self.categories.is_empty() {
            return bad("no tool categories".into());
        }
        let ordered = |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && r[0] <= r[1];
        if !ordered(self.distance_m) || self.distance_m[0] <= 0.05 {
            return bad(format!("distance_m {:?}", self.distance_m));
        }
        if !ordered(self.elevation_deg)
            || self.elevation_deg[0] < 20.0
            || self.elevation_deg[1] > 90.0
        {
            return bad(format!(
                "elevation_deg {:?} (must lie in 20..=90)",
                self.elevation_deg
            ));
        }
        if !(0.0..=1.0).contains(&self.tip_probability) {
            return bad(format!(
                "tip_probability {} (must lie in [0, 1])",
                self.tip_probability
            ));
        }
        if !(0.0..=1.0).contains(&self.stack_probability) {
            return bad(format!(
                "stack_probability {} (must lie in [0, 1])",
                self.stack_probability
            ));
        }
        if !(self.placement_radius_m.is_finite() && self.placement_radius_m >= 0.0) {
            return bad(format!("placement_radius_m {}", self.placement_radius_m));
        }
        self.noise.validate()
    }
}

/// A tool placed in the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedTool {
    /// The tool, in its own frame.
    pub tool: Tool,
    /// Its pose in the camera frame.
    pub camera_from_tool: Isometry3<f64>,
}

/// A scene: tools on the table `z = 0` of a world frame, and a camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The camera's intrinsics.
    pub camera: CameraIntrinsics,
    /// The world (table) frame in the camera frame.
    pub camera_from_world: Isometry3<f64>,
    /// The tools; tool `k` has instance id `k + 1`.
    pub tools: Vec<PlacedTool>,
    /// Unit direction toward the light, camera frame.
    pub light: Vector3<f64>,
    /// Table colour (linear RGB) and its stripe frequency (1/m).
    pub table_color: [f32; 3],
    /// Stripe frequency of the table's wood texture, cycles per metre.
    pub table_stripes: f64,
}

/// A camera at `eye` looking at `target` with the world z axis up, in
/// OpenCV's convention (x right, y down, z forward): z = forward,
/// x = z cross up, y = z cross x (the usual look-at construction).
fn look_at(eye: &Point3<f64>, target: &Point3<f64>) -> Isometry3<f64> {
    let f = (target - eye).normalize();
    let x = f
        .cross(&Vector3::z())
        .try_normalize(1e-9)
        .unwrap_or(Vector3::x());
    let y = f.cross(&x);
    let world_from_camera_rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, f]));
    let world_from_camera = Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&world_from_camera_rot),
    );
    world_from_camera.inverse()
}

/// Whether two footprints (corners in the world xy plane, counter-clockwise)
/// overlap, by the separating-axis test (Gottschalk, Lin and Manocha,
/// SIGGRAPH 1996, "OBBTree": convex polygons are disjoint iff some edge
/// normal separates their projections).
fn overlap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> bool {
    for poly in [a, b] {
        for i in 0..4 {
            let (p, q) = (poly[i], poly[(i + 1) % 4]);
            let axis = [q[1] - p[1], p[0] - q[0]];
            let proj = |s: &[[f64; 2]; 4]| {
                s.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                        let d = c[0] * axis[0] + c[1] * axis[1];
                        (lo.min(d), hi.max(d))
                    })
            };
            let (a0, a1) = proj(a);
            let (b0, b1) = proj(b);
            if a1 < b0 || b1 < a0 {
                return false;
            }
        }
    }
    true
}

impl Scene {
    /// Draws a random scene.
    ///
    /// # Errors
    /// [`DataError::InvalidConfig`] for a bad configuration;
    /// [`DataError::Generation`] when not even one tool fits in the view.
    pub fn random(config: &SceneConfig, seed: u64) -> Result<Scene> {
        config.validate()?;
        let mut rng = StdRng::seed_from_u64(seed);
        let cam = config.camera;
        let dist = rng.random_range(config.distance_m[0]..=config.distance_m[1]);
        let el = rng
            .random_range(config.elevation_deg[0]..=config.elevation_deg[1])
            .to_radians();
        let az = rng.random_range(0.0..2.0 * PI);
        let target = Point3::new(
            rng.random_range(-0.03..0.03),
            rng.random_range(-0.03..0.03),
            0.0,
        );
        let eye = target + Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin()) * dist;
        let camera_from_world = look_at(&eye, &target);
        let n_tools = rng.random_range(config.min_tools..=config.max_tools);
        let mut tools: Vec<PlacedTool> = Vec::new();
        // Footprint, top height (world z) and whether the tool lies on another.
        let mut footprints: Vec<([[f64; 2]; 4], f64, bool)> = Vec::new();
        let margin = 0.005;
        for _ in 0..n_tools {
            for _attempt in 0..60 {
                let category = config.categories[rng.random_range(0..config.categories.len())];
                let mut tool = Tool::random(category, &mut rng);
                let cup = matches!(category, ToolCategory::Mug | ToolCategory::Cup);
                if cup && rng.random_bool(config.tip_probability) {
                    tool = tool.tipped_over(if rng.random_bool(0.5) { 1.0 } else { -1.0 });
                }
                let yaw = rng.random_range(0.0..2.0 * PI);
                let r = config.placement_radius_m * rng.random_range(0.0f64..1.0).sqrt();
                let phi = rng.random_range(0.0..2.0 * PI);
                let [lo, hi] = tool.bounds();
                // Centre the footprint on the drawn point.
                let c = Vector3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, 0.0);
                let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
                let mut world_from_tool = Isometry3::from_parts(
                    Translation3::from(
                        target.coords + Vector3::new(r * phi.cos(), r * phi.sin(), 0.0) - rot * c,
                    ),
                    rot,
                );
                let (x0, y0, x1, y1) = (lo.x - margin, lo.y - margin, hi.x + margin, hi.y + margin);
                let corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]].map(|[x, y]| {
                    let p = world_from_tool * Point3::new(x, y, 0.0);
                    [p.x, p.y]
                });
                // A flat tool may lie across tools that lie on the table
                // (resting on their bounding boxes), for clutter and
                // occlusion; otherwise footprints must not overlap.
                let under: Vec<&([[f64; 2]; 4], f64, bool)> = footprints
                    .iter()
                    .filter(|f| overlap(&f.0, &corners))
                    .collect();
                let mut stacked = false;
                if !under.is_empty() {
                    let may_stack = !category.is_upright()
                        && under.iter().all(|f| !f.2)
                        && rng.random_bool(config.stack_probability);
                    if !may_stack {
                        continue;
                    }
                    let top = under.iter().map(|f| f.1).fold(0.0, f64::max);
                    world_from_tool.translation.vector.z += top - lo.z.min(0.0);
                    stacked = true;
                }
                let top_z = world_from_tool.translation.vector.z + hi.z;
                let camera_from_tool = camera_from_world * world_from_tool;
                let in_view = (0..8).all(|k| {
                    let p = Point3::new(
                        if k & 1 == 0 { lo.x } else { hi.x },
                        if k & 2 == 0 { lo.y } else { hi.y },
                        if k & 4 == 0 { lo.z.max(0.0) } else { hi.z },
                    );
                    cam.project(&(camera_from_tool * p)).is_some_and(|uv| {
                        uv.x >= 1.0
                            && uv.y >= 1.0
                            && uv.x <= cam.width as f64 - 2.0
                            && uv.y <= cam.height as f64 - 2.0
                    })
                });
                if !in_view {
                    continue;
                }
                footprints.push((corners, top_z, stacked));
                tools.push(PlacedTool {
                    tool,
                    camera_from_tool,
                });
                break;
            }
        }
        if tools.is_empty() {
            return Err(DataError::Generation(format!(
                "no tool fits in the {}x{} view after 60 tries (seed {seed})",
                cam.width, cam.height
            )));
        }
        // Light from above, tilted toward a random side (world frame).
        let la = rng.random_range(0.0..2.0 * PI);
        let light_world = Vector3::new(0.5 * la.cos(), 0.5 * la.sin(), 1.0).normalize();
        const TABLES: [[f32; 3]; 4] = [
            [0.62, 0.45, 0.30],
            [0.45, 0.30, 0.18],
            [0.75, 0.72, 0.66],
            [0.35, 0.36, 0.38],
        ];
        let t = TABLES[rng.random_range(0..TABLES.len())];
        let k: f32 = rng.random_range(0.85..1.15);
        Ok(Scene {
            camera: cam,
            camera_from_world,
            tools,
            light: camera_from_world * light_world,
            table_color: t.map(|v| (v * k).min(1.0)),
            table_stripes: rng.random_range(8.0..30.0),
        })
    }
}

/// Generates one synthetic sample: a random scene, ray-cast to RGB, noisy
/// depth, label and instance images, with ground-truth regions. The same
/// `(config, seed)` gives the same sample, bit for bit.
///
/// # Errors
/// As [`Scene::random`].
///
/// ```
/// use affkp_data::{generate, SceneConfig};
/// let config = SceneConfig::with_size(64, 48).unwrap();
/// let a = generate(&config, 5).unwrap();
/// assert_eq!(a.depth.size(), (64, 48));
/// assert!(!a.regions.is_empty());
/// assert_eq!(a, generate(&config, 5).unwrap());
/// ```
pub fn generate(config: &SceneConfig, seed: u64) -> Result<Sample> {
    let scene = Scene::random(config, seed)?;
    Ok(scene.render(&config.noise, seed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_is_opencv() {
        // A camera 1 m above the origin looking down with x toward +y world
        // would be ambiguous; look along +y from (0,-1,0): right is +x,
        // down is -z.
        let c = look_at(&Point3::new(0.0, -1.0, 0.0), &Point3::origin());
        let p = c * Point3::new(0.1, 0.0, -0.2);
        assert!((p - Point3::new(0.1, 0.2, 1.0)).norm() < 1e-12, "{p}");
    }

    #[test]
    fn separating_axis_by_hand() {
        let sq = |x: f64, y: f64| [[x, y], [x + 1.0, y], [x + 1.0, y + 1.0], [x, y + 1.0]];
        assert!(overlap(&sq(0.0, 0.0), &sq(0.5, 0.5)));
        assert!(!overlap(&sq(0.0, 0.0), &sq(1.5, 0.0)));
        // A diamond whose corner points between two squares' corners.
        let diamond = [[2.0, 0.5], [2.6, 1.1], [2.0, 1.7], [1.4, 1.1]];
        assert!(!overlap(&sq(0.0, 0.0), &diamond));
        assert!(overlap(&sq(0.5, 0.5), &diamond));
    }

    #[test]
    fn scenes_fit_and_respect_counts() {
        let mut config = SceneConfig::with_size(64, 48).unwrap();
        config.min_tools = 2;
        config.max_tools = 3;
        for seed in 0..20 {
            let s = Scene::random(&config, seed).unwrap();
            assert!((1..=3).contains(&s.tools.len()));
            for t in &s.tools {
                let [lo, hi] = t.tool.bounds();
                let c = t.camera_from_tool * Point3::from((lo.coords + hi.coords) / 2.0);
                assert!(c.z > 0.2 && c.z < 1.5, "tool in front of the camera at {c}");
            }
        }
        config.min_tools = 0;
        assert!(matches!(
            Scene::random(&config, 0),
            Err(DataError::InvalidConfig(_))
        ));
    }
}
