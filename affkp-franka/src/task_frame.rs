//! Affordance frames as the tasks read them: the shared frame JSON that
//! `affkp frames` prints (DESIGN.md "A frame"), parsed here so that this
//! crate does not depend on affkp-frames.
//!
//! `{"affordance": "grasp", "origin": [x,y,z], "rotation": [[r00,r01,r02],
//! [r10,r11,r12],[r20,r21,r22]], "quaternion": [x,y,z,w], ...extras}`:
//! `rotation` is row-major and its columns are the frame's x, y, z axes in
//! the robot base frame. Extras: `width_m` (grasp, wrap-grasp), `contact` and
//! `direction` (cut; pound's `direction`), `opening_center` and
//! `opening_size_m` (contain, scoop). Unknown fields are ignored; the
//! quaternion is not needed (the rotation is authoritative).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Deserializer};

use crate::error::{FrankaError, Result};

/// One affordance frame in the robot base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFrame {
    /// Affordance name as in DESIGN.md (`grasp`, `cut`, `scoop`, `contain`,
    /// `pound`, `wrap-grasp`).
    pub affordance: String,
    /// Origin and axes (x the part's principal axis).
    pub pose: Isometry3<f64>,
    /// Gripper width (m): grasp |kp3 - kp4|, wrap-grasp |kp1 - kp2|.
    pub width_m: Option<f64>,
    /// Blade contact point (cut: kp2).
    pub contact: Option<Point3<f64>>,
    /// Unit task direction (cut: cutting direction; pound: striking direction).
    pub direction: Option<Vector3<f64>>,
    /// Centre of the opening (contain, scoop).
    pub opening_center: Option<Point3<f64>>,
    /// Rim diameters `[long, short]` (m) of the opening (contain, scoop).
    pub opening_size_m: Option<[f64; 2]>,
}

#[derive(Deserialize)]
struct RawFrame {
    affordance: String,
    origin: [f64; 3],
    rotation: [[f64; 3]; 3],
    #[serde(default)]
    width_m: Option<f64>,
    #[serde(default)]
    contact: Option<[f64; 3]>,
    #[serde(default)]
    direction: Option<[f64; 3]>,
    #[serde(default)]
    opening_center: Option<[f64; 3]>,
    #[serde(default)]
    opening_size_m: Option<[f64; 2]>,
}

impl TaskFrame {
    /// A frame without extras.
    pub fn new(affordance: &str, pose: Isometry3<f64>) -> Self {
        Self {
            affordance: affordance.to_string(),
            pose,
            width_m: None,
            contact: None,
            direction: None,
            opening_center: None,
            opening_size_m: None,
        }
    }

    /// The frame's x, y, z axes in the base frame.
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        let r = self.pose.rotation.to_rotation_matrix();
        [
            r.matrix().column(0).into_owned(),
            r.matrix().column(1).into_owned(),
            r.matrix().column(2).into_owned(),
        ]
    }

    /// The origin.
    pub fn origin(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }

    fn from_raw(raw: RawFrame) -> Result<Self> {
        let all = raw.origin.iter().chain(raw.rotation.iter().flatten());
        for &v in all {
            crate::error::check_finite("frame entry", v)?;
        }
        let r = Matrix3::from_fn(|i, j| raw.rotation[i][j]);
        let err = (r.transpose() * r - Matrix3::identity()).abs().max();
        if err > 1e-6 || r.determinant() < 0.0 {
            return Err(FrankaError::NotRigid {
                reason: format!(
                    "frame {:?}: rotation is not a right-handed orthonormal matrix (max |R^T R - I| = {err:.2e})",
                    raw.affordance
                ),
            });
        }
        let pose = Isometry3::from_parts(
            Translation3::new(raw.origin[0], raw.origin[1], raw.origin[2]),
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)),
        );
        let finite3 = |what: &'static str, v: Option<[f64; 3]>| -> Result<Option<[f64; 3]>> {
            if let Some(a) = v {
                for x in a {
                    crate::error::check_finite(what, x)?;
                }
            }
            Ok(v)
        };
        let direction = match finite3("direction", raw.direction)? {
            Some(d) => {
                let v = Vector3::from(d);
                if v.norm() < 1e-9 {
                    return Err(FrankaError::InvalidParameter {
                        name: "direction",
                        value: v.norm(),
                        reason: "must be a non-zero vector",
                    });
                }
                Some(v.normalize())
            }
            None => None,
        };
        if let Some(w) = raw.width_m
            && !(w.is_finite() && w >= 0.0)
        {
            return Err(FrankaError::InvalidParameter {
                name: "width_m",
                value: w,
                reason: "must be finite and >= 0",
            });
        }
        Ok(Self {
            affordance: raw.affordance,
            pose,
            width_m: raw.width_m,
            contact: finite3("contact", raw.contact)?.map(Point3::from),
            direction,
            opening_center: finite3("opening_center", raw.opening_center)?.map(Point3::from),
            opening_size_m: raw.opening_size_m,
        })
    }
}

impl<'de> Deserialize<'de> for TaskFrame {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let raw = RawFrame::deserialize(d)?;
        TaskFrame::from_raw(raw).map_err(serde::de::Error::custom)
    }
}

/// Parses a JSON array of frames (what `affkp frames` prints).
///
/// # Errors
/// [`FrankaError::TaskInput`] with serde's message (missing `origin`, a
/// rotation that is not orthonormal, ...).
pub fn parse_frames(json: &str) -> Result<Vec<TaskFrame>> {
    serde_json::from_str(json).map_err(|e| FrankaError::TaskInput {
        task: "frames",
        reason: e.to_string(),
    })
}
