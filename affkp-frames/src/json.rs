//! The frame JSON form shared by `affkp frames` and `affkp plan`.
//!
//! Written: `{"affordance": "grasp", "origin": [x,y,z], "rotation":
//! [[r00,r01,r02],[r10,r11,r12],[r20,r21,r22]], "quaternion": [x,y,z,w]}`
//! (`rotation` row-major, `rotation[i][j]` row i, column j; its columns are
//! the frame's x, y, z axes in the parent frame; `origin` in metres;
//! `quaternion` in `[x, y, z, w]` order), followed by the extras that are present: `"width_m"`,
//! `"contact": [x,y,z]`, `"direction": [x,y,z]` (unit),
//! `"opening_center": [x,y,z]`, `"opening_size_m": [long, short]`.
//!
//! Read: unknown fields are ignored; `affordance` must be one of the six
//! foreground names exactly (`"wrap-grasp"` with a hyphen; `"wrap_grasp"`
//! is an error naming the valid ones). At least one of `rotation` and
//! `quaternion` must be present; when both are, the quaternion gives the
//! pose (it is what [`AffordanceFrame`] stores, so a written frame reads
//! back to within the float parser's last bit) and the rotation must agree
//! with it within
//! [`RIGID_TOLERANCE`] radians. `rotation` must be a rotation within
//! [`RIGID_TOLERANCE`] (see [`rotation_from_rows`]); `quaternion` must have
//! a norm within [`RIGID_TOLERANCE`] of 1 and is renormalised (both read by
//! affkp-core, the one rigid-transform reader of affkp); `direction`
//! is renormalised and must not be zero; `origin`, `contact` and
//! `opening_center` must lie within [`MAX_COORDINATE_M`] of the parent's
//! origin; `width_m` must be >= 0 and `opening_size_m` > 0 (a frame from
//! [`frame_from`](crate::frame_from) always has both).

use affkp_core::Affordance;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::error::FrameError;
use crate::frame::AffordanceFrame;
use crate::pose::{RIGID_TOLERANCE, not_rigid, rotation_from_rows};
use crate::rules::MAX_COORDINATE_M;

/// The on-disk form of an [`AffordanceFrame`] (field for field the JSON
/// object). Public only so that serde can name it; use
/// [`AffordanceFrame`]'s own serde.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameJson {
    /// The affordance name.
    pub affordance: Affordance,
    /// The origin, `[x, y, z]`.
    pub origin: [f64; 3],
    /// The rotation matrix, row-major.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<[[f64; 3]; 3]>,
    /// The rotation as `[x, y, z, w]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion: Option<[f64; 4]>,
    /// See [`AffordanceFrame::width_m`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_m: Option<f64>,
    /// See [`AffordanceFrame::contact`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<[f64; 3]>,
    /// See [`AffordanceFrame::direction`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f64; 3]>,
    /// See [`AffordanceFrame::opening_center`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_center: Option<[f64; 3]>,
    /// See [`AffordanceFrame::opening_size_m`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_size_m: Option<[f64; 2]>,
}

fn arr(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

impl From<AffordanceFrame> for FrameJson {
    fn from(f: AffordanceFrame) -> Self {
        FrameJson {
            affordance: f.affordance,
            origin: arr(&f.origin()),
            rotation: Some(f.rotation_rows()),
            quaternion: Some(f.quaternion_xyzw()),
            width_m: f.width_m,
            contact: f.contact.as_ref().map(arr),
            direction: f.direction.map(|d| [d.x, d.y, d.z]),
            opening_center: f.opening_center.as_ref().map(arr),
            opening_size_m: f.opening_size_m,
        }
    }
}

fn finite_point(what: &str, v: [f64; 3]) -> Result<Point3<f64>, FrameError> {
    if !v.iter().all(|x| x.is_finite()) {
        return Err(FrameError::NotRigid {
            reason: format!("{what} {v:?} is not finite"),
        });
    }
    if let Some(&x) = v.iter().find(|x| x.abs() > MAX_COORDINATE_M) {
        return Err(FrameError::InvalidParameter {
            name: coordinate_name(what),
            value: x,
            expected: "a coordinate within 1e4 m",
        });
    }
    Ok(Point3::from(v))
}

fn coordinate_name(what: &str) -> &'static str {
    match what {
        "origin" => "origin",
        "contact" => "contact",
        _ => "opening_center",
    }
}

impl TryFrom<FrameJson> for AffordanceFrame {
    type Error = FrameError;

    fn try_from(j: FrameJson) -> Result<Self, FrameError> {
        let origin = finite_point("origin", j.origin)?;
        let from_matrix = j.rotation.as_ref().map(rotation_from_rows).transpose()?;
        let from_quat = j.quaternion.map(quaternion_from_xyzw).transpose()?;
        let rotation = match (from_quat, from_matrix) {
            (Some(q), Some(r)) => {
                let angle = q.angle_to(&r);
                if angle > RIGID_TOLERANCE {
                    return Err(FrameError::NotRigid {
                        reason: format!("rotation and quaternion disagree by {angle:e} rad"),
                    });
                }
                q
            }
            (Some(q), None) | (None, Some(q)) => q,
            (None, None) => {
                return Err(FrameError::NotRigid {
                    reason: "a frame needs \"rotation\" or \"quaternion\"".to_owned(),
                });
            }
        };
        let direction = match j.direction {
            Some(d) => {
                if !d.iter().all(|x| x.is_finite()) {
                    return Err(FrameError::NotRigid {
                        reason: format!("direction {d:?} is not finite"),
                    });
                }
                // Scaled by its largest component first, so that a huge
                // (finite) vector normalises instead of overflowing to inf.
                let v = nalgebra::Vector3::from(d);
                let m = v.amax();
                let v = if m > 0.0 { v / m } else { v };
                Some(Unit::try_new(v, 1e-12).ok_or_else(|| FrameError::NotRigid {
                    reason: format!("direction {d:?} has no length"),
                })?)
            }
            None => None,
        };
        if let Some(w) = j.width_m.filter(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(FrameError::InvalidParameter {
                name: "width_m",
                value: w,
                expected: "finite and >= 0",
            });
        }
        if let Some(s) = j
            .opening_size_m
            .and_then(|s| s.into_iter().find(|v| !(v.is_finite() && *v > 0.0)))
        {
            return Err(FrameError::InvalidParameter {
                name: "opening_size_m",
                value: s,
                expected: "finite and > 0",
            });
        }
        Ok(AffordanceFrame {
            affordance: j.affordance,
            pose: Isometry3::from_parts(Translation3::from(origin.coords), rotation),
            width_m: j.width_m,
            contact: j.contact.map(|p| finite_point("contact", p)).transpose()?,
            direction,
            opening_center: j
                .opening_center
                .map(|p| finite_point("opening_center", p))
                .transpose()?,
            opening_size_m: j.opening_size_m,
        })
    }
}

fn quaternion_from_xyzw(q: [f64; 4]) -> Result<UnitQuaternion<f64>, FrameError> {
    affkp_core::quaternion_from_xyzw(&q).map_err(not_rigid)
}
