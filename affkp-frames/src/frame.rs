//! The executable frame of one affordance region: an SE(3) pose plus the
//! quantities its task needs.

use affkp_core::Affordance;
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::axis::Axis;
use crate::error::{FrameError, Result};

/// The frame of one affordance region (paper, Sec. VI "Keypoint
/// Interpretation"), in the frame of the keypoints it was built from (the
/// camera frame for voted keypoints; the robot base after
/// [`AffordanceFrame::transformed`]).
///
/// `pose` maps frame coordinates to parent coordinates: its translation is
/// the frame's origin and the columns of its rotation matrix are the x, y, z
/// axes. Right-handed and orthonormal by construction. The extras are
/// `Some` exactly for the affordances listed at each field, as
/// [`frame_from`](crate::frame_from) fills them.
///
/// JSON (the frame form that `affkp frames` writes and `affkp plan`
/// reads): `{"affordance": "grasp", "origin": [x,y,z], "rotation":
/// [[r00,r01,r02],[r10,r11,r12],[r20,r21,r22]], "quaternion": [x,y,z,w],
/// "width_m": 0.02}` with `rotation` row-major, followed by whichever extras
/// are present; see [`crate::json`] for the rules when reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "crate::json::FrameJson", try_from = "crate::json::FrameJson")]
pub struct AffordanceFrame {
    /// The region's affordance (never background).
    pub affordance: Affordance,
    /// Frame -> parent transform: origin and axes.
    pub pose: Isometry3<f64>,
    /// Gripper opening, metres: grasp `|kp3 - kp4|` (the contact points
    /// across the handle), wrap-grasp `|kp1 - kp2|` (paper, Sec. VI
    /// "Wrap-grasp a cup"). A pipeline that has the region's points may
    /// measure a grasp's width from them instead ([`crate::width_across_axis`];
    /// `affkp::pipeline::detect` does).
    pub width_m: Option<f64>,
    /// The point where the part meets its target: cut kp2, the blade's
    /// contact point (paper, Sec. VI "Cut sausage"); pound kp2, the centre
    /// of the striking face.
    pub contact: Option<Point3<f64>>,
    /// The unit task direction, equal to the y axis: cut's cutting direction
    /// kp1 -> kp2, pound's striking direction kp1 -> kp2.
    pub direction: Option<Unit<Vector3<f64>>>,
    /// Contain and scoop: the centre of the opening (the quadruplet's mean,
    /// equal to the origin).
    pub opening_center: Option<Point3<f64>>,
    /// Contain and scoop: the rim diameters `[|kp1 - kp2|, |kp3 - kp4|]`,
    /// metres; by the keypoint convention ([`affkp_core::Keypoints`]) the
    /// long diameter comes first. This extent is what tells a bowl from a spoon (paper, Sec. I).
    pub opening_size_m: Option<[f64; 2]>,
}

impl AffordanceFrame {
    /// A frame with a pose and no extras.
    pub fn new(affordance: Affordance, pose: Isometry3<f64>) -> Self {
        AffordanceFrame {
            affordance,
            pose,
            width_m: None,
            contact: None,
            direction: None,
            opening_center: None,
            opening_size_m: None,
        }
    }

    /// The frame's origin in the parent frame.
    pub fn origin(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }

    /// The rotation matrix; its columns are the x, y, z axes.
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        *self.pose.rotation.to_rotation_matrix().matrix()
    }

    /// The rotation as three rows `[[r00, r01, r02], ...]` (the JSON form).
    pub fn rotation_rows(&self) -> [[f64; 3]; 3] {
        let m = self.rotation_matrix();
        [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
    }

    /// The rotation as a unit quaternion `[x, y, z, w]` (the JSON form).
    pub fn quaternion_xyzw(&self) -> [f64; 4] {
        let q = self.pose.rotation.quaternion();
        [q.i, q.j, q.k, q.w]
    }

    /// One axis of the frame, as a unit vector in the parent frame.
    pub fn axis(&self, axis: Axis) -> Unit<Vector3<f64>> {
        let e = match axis {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        };
        Unit::new_unchecked(self.pose.rotation * e)
    }

    /// The x, y, z axes as plain vectors (the columns of
    /// [`Self::rotation_matrix`]).
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        [Axis::X, Axis::Y, Axis::Z].map(|a| self.axis(a).into_inner())
    }

    /// The x axis: the part's principal axis.
    pub fn x_axis(&self) -> Unit<Vector3<f64>> {
        self.axis(Axis::X)
    }

    /// The y axis: the task axis (gripper closing, cutting or striking
    /// direction; the cross diameter of an opening).
    pub fn y_axis(&self) -> Unit<Vector3<f64>> {
        self.axis(Axis::Y)
    }

    /// The z axis.
    pub fn z_axis(&self) -> Unit<Vector3<f64>> {
        self.axis(Axis::Z)
    }

    /// The frame seen from another parent: `base_t_camera * self`. The pose
    /// is composed, `contact` and `opening_center` move as points,
    /// `direction` turns with the rotation; widths and sizes are unchanged
    /// (rigid transforms keep lengths).
    ///
    /// With `base_t_camera` from a hand-eye calibration this turns camera
    /// frames into robot-base frames; frames commute with it
    /// (`frame_from(T * kp) == T * frame_from(kp)`, tested).
    pub fn transformed(&self, base_t_camera: &Isometry3<f64>) -> Self {
        AffordanceFrame {
            affordance: self.affordance,
            pose: base_t_camera * self.pose,
            width_m: self.width_m,
            contact: self.contact.map(|p| base_t_camera * p),
            direction: self
                .direction
                .map(|d| Unit::new_unchecked(base_t_camera.rotation * d.into_inner())),
            opening_center: self.opening_center.map(|p| base_t_camera * p),
            opening_size_m: self.opening_size_m,
        }
    }

    /// Which axis a hand should come from for this affordance, pointing from
    /// the part toward the approaching hand: x (the opening's axis) for
    /// contain and scoop, z (the normal of the plane of the task axis and
    /// the principal axis) for the others.
    ///
    /// This is also the axis that [`preferred_frame`](crate::preferred_frame)
    /// turns toward the camera or upward.
    pub fn approach_axis(&self) -> Axis {
        approach_axis(self.affordance)
    }

    /// The unit approach direction ([`Self::approach_axis`]) in the parent
    /// frame.
    pub fn approach_direction(&self) -> Unit<Vector3<f64>> {
        self.axis(self.approach_axis())
    }

    /// A hand pose at the frame's origin in the Franka Hand TCP convention
    /// ([`crate::hand`]: the TCP's z points out of the flange toward the
    /// object, the fingers close along its y):
    /// `z_tcp = -approach direction`, `y_tcp = y` (the frame's task axis,
    /// e.g. the grasp's kp3 -> kp4 closing direction, paper Sec. VI),
    /// `x_tcp = y_tcp x z_tcp`.
    ///
    /// For grasp and wrap-grasp this is the grasp pose itself; for the other
    /// affordances it is a hand pose touching the frame's origin, which a
    /// task may rotate about `z_tcp`.
    ///
    /// ```
    /// use affkp_core::{Affordance, Keypoints};
    /// use affkp_frames::frame_from;
    /// // A handle along camera x, closing along camera y, seen from -z.
    /// let kp = Keypoints::from_arrays([
    ///     [-0.05, 0.0, 0.5], [0.05, 0.0, 0.5], [0.0, -0.01, 0.5], [0.0, 0.01, 0.5],
    /// ]);
    /// let f = frame_from(Affordance::Grasp, &kp).unwrap();
    /// let tcp = f.tcp_pose();
    /// let z_tcp = tcp.rotation * nalgebra::Vector3::z();
    /// assert!((z_tcp - (-f.z_axis().into_inner())).norm() < 1e-12);
    /// ```
    pub fn tcp_pose(&self) -> Isometry3<f64> {
        crate::hand::hand_pose_of_axes(
            &self.origin(),
            &self.y_axis().into_inner(),
            &-self.approach_direction().into_inner(),
        )
    }

    /// The pre-contact pose: [`Self::tcp_pose`] moved back by `standoff_m`
    /// along the approach direction (toward the approaching hand), from
    /// which a planner moves in a straight line onto the part.
    ///
    /// # Errors
    /// [`FrameError::InvalidParameter`] when `standoff_m` is not finite.
    pub fn approach_pose(&self, standoff_m: f64) -> Result<Isometry3<f64>> {
        if !standoff_m.is_finite() {
            return Err(FrameError::InvalidParameter {
                name: "standoff_m",
                value: standoff_m,
                expected: "finite",
            });
        }
        let tcp = self.tcp_pose();
        let shift = Translation3::from(self.approach_direction().into_inner() * standoff_m);
        Ok(shift * tcp)
    }
}

/// The approach axis of an affordance's frame (see
/// [`AffordanceFrame::approach_axis`]).
pub const fn approach_axis(affordance: Affordance) -> Axis {
    match affordance {
        Affordance::Contain | Affordance::Scoop => Axis::X,
        _ => Axis::Z,
    }
}
