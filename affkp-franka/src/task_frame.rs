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
        for &v in &raw.origin {
            check_coordinate("origin", v)?;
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
        let point3 = |what: &'static str, v: Option<[f64; 3]>| -> Result<Option<Point3<f64>>> {
            if let Some(a) = v {
                for x in a {
                    check_coordinate(what, x)?;
                }
            }
            Ok(v.map(Point3::from))
        };
        let direction = match finite3("direction", raw.direction)? {
            Some(d) => {
                // Scaled by its largest component first, so that a huge
                // (finite) vector normalises instead of overflowing to inf.
                let v = Vector3::from(d);
                let m = v.amax();
                let v = if m > 0.0 { v / m } else { v };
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
        if let Some(sizes) = raw.opening_size_m {
            for w in sizes {
                if !(w.is_finite() && w > 0.0 && w <= 1.0) {
                    return Err(FrankaError::InvalidParameter {
                        name: "opening_size_m",
                        value: w,
                        reason: "must be in (0, 1] m",
                    });
                }
            }
        }
        Ok(Self {
            affordance: raw.affordance,
            pose,
            width_m: raw.width_m,
            contact: point3("contact", raw.contact)?,
            direction,
            opening_center: point3("opening_center", raw.opening_center)?,
            opening_size_m: raw.opening_size_m,
        })
    }
}

/// Largest magnitude of a frame coordinate (m), as affkp-core's
/// `MAX_COORDINATE_M`.
const MAX_COORDINATE_M: f64 = 1.0e4;

fn check_coordinate(what: &'static str, v: f64) -> Result<()> {
    crate::error::check_finite(what, v)?;
    if v.abs() > MAX_COORDINATE_M {
        return Err(FrankaError::InvalidParameter {
            name: what,
            value: v,
            reason: "must be within 1e4 m of the base",
        });
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(extra: &str) -> String {
        format!(
            r#"[{{"affordance": "cut", "origin": [0.5, 0, 0.1], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]{extra}}}]"#
        )
    }

    #[test]
    fn a_huge_finite_direction_normalises_instead_of_vanishing() {
        let f = parse_frames(&frame(r#", "direction": [1e300, 1e300, 0]"#)).unwrap();
        let d = f[0].direction.unwrap();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((d - Vector3::new(h, h, 0.0)).norm() < 1e-12, "{d}");
    }

    #[test]
    fn absurd_extras_are_rejected() {
        for (extra, needle) in [
            (r#", "opening_size_m": [-0.1, 0.2]"#, "opening_size_m"),
            (r#", "opening_size_m": [0.1, 0]"#, "opening_size_m"),
            (r#", "contact": [1e200, 0, 0]"#, "contact"),
            (r#", "direction": [0, 0, 0]"#, "direction"),
        ] {
            let e = parse_frames(&frame(extra)).unwrap_err().to_string();
            assert!(e.contains(needle), "{extra}: {e}");
        }
    }
}
