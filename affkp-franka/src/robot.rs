//! The Panda / FR3 model: modified DH chain, flange, TCP, forward kinematics,
//! geometric Jacobian and manipulability.
//!
//! Modified DH after Craig, `T_{i-1,i} = Rx(alpha) Tx(a) Rz(q) Tz(d)`, with the
//! table of the Franka FCI docs (`frankaemika/docs`,
//! `source/control_parameters.rst`; restated in the crate docs); the Panda and the FR3 share it. The Franka Hand TCP is
//! `F_T_EE = Rz(-pi/4) Tz(0.1034)` (`franka_ros` `franka_hand.xacro`).

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use std::fmt;
use std::str::FromStr;

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Matrix6x1, Rotation3, SMatrix, Translation3, UnitQuaternion,
    Vector3,
};

/// The 6x7 geometric Jacobian (rows vx vy vz wx wy wz, base frame).
pub type Jacobian = SMatrix<f64, 6, 7>;
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::limits::{JointLimits, Joints};

/// Modified DH parameters `(a, d, alpha)` of joints 1..7 (m, m, rad).
pub const DH: [(f64, f64, f64); 7] = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -FRAC_PI_2),
    (0.0, 0.316, FRAC_PI_2),
    (0.0825, 0.0, FRAC_PI_2),
    (-0.0825, 0.384, -FRAC_PI_2),
    (0.0, 0.0, FRAC_PI_2),
    (0.088, 0.0, FRAC_PI_2),
];

/// Distance from joint 7's frame to the flange along its z axis (m).
pub const FLANGE_D: f64 = 0.107;

/// Distance from the flange to the Franka Hand TCP along z (m).
pub const HAND_TCP_D: f64 = 0.1034;

/// The "ready" configuration `(0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4)` used by
/// Franka's examples; the default current configuration.
pub const Q_READY: Joints = [
    0.0,
    -FRAC_PI_4,
    0.0,
    -3.0 * FRAC_PI_4,
    0.0,
    FRAC_PI_2,
    FRAC_PI_4,
];

/// Which Franka arm. Both share the kinematics and differ in limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RobotKind {
    /// Franka Emika Panda.
    Panda,
    /// Franka Research 3.
    Fr3,
}

impl RobotKind {
    /// Lower-case name (`panda`, `fr3`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Panda => "panda",
            Self::Fr3 => "fr3",
        }
    }
}

impl fmt::Display for RobotKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RobotKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "panda" => Ok(Self::Panda),
            "fr3" => Ok(Self::Fr3),
            _ => Err(format!("unknown robot {s:?} (expected panda or fr3)")),
        }
    }
}

/// The frame a pose refers to: the flange (`O_T_F`) or the TCP (`O_T_EE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EndFrame {
    /// The flange, 0.107 m beyond joint 7's frame.
    Flange,
    /// The tool centre point (the Franka Hand's by default).
    #[default]
    Tcp,
}

impl FromStr for EndFrame {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "flange" => Ok(Self::Flange),
            "tcp" | "ee" => Ok(Self::Tcp),
            _ => Err(format!("unknown frame {s:?} (expected flange or tcp)")),
        }
    }
}

/// A rigid transform as rotation matrix and translation: the fast internal
/// form of the kinematics (no quaternion normalisation in the chain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rt {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Rt {
    pub fn identity() -> Self {
        Self {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }

    pub fn from_isometry(t: &Isometry3<f64>) -> Self {
        Self {
            r: *t.rotation.to_rotation_matrix().matrix(),
            p: t.translation.vector,
        }
    }

    pub fn to_isometry(self) -> Isometry3<f64> {
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.r));
        Isometry3::from_parts(Translation3::from(self.p), rot)
    }

    pub fn mul(&self, o: &Rt) -> Rt {
        Rt {
            r: self.r * o.r,
            p: self.p + self.r * o.p,
        }
    }

    pub fn inverse(&self) -> Rt {
        let rt = self.r.transpose();
        Rt {
            r: rt,
            p: -(rt * self.p),
        }
    }
}

/// `Rx(alpha)` with exact entries for the table's multiples of pi/2.
fn rot_x_exact(alpha: f64) -> Matrix3<f64> {
    let (s, c) = if alpha == 0.0 {
        (0.0, 1.0)
    } else if alpha == FRAC_PI_2 {
        (1.0, 0.0)
    } else if alpha == -FRAC_PI_2 {
        (-1.0, 0.0)
    } else {
        alpha.sin_cos()
    };
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// A Franka arm: kinematics, limits and the TCP in use.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    kind: RobotKind,
    limits: JointLimits,
    flange_t_tcp: Isometry3<f64>,
    // Cached fast forms.
    tcp_rt: Rt,
    alpha_sign: [i8; 7],
    offsets: [Vector3<f64>; 7],
}

impl Robot {
    /// A model with the Franka Hand TCP and the limits of `kind`.
    pub fn new(kind: RobotKind) -> Self {
        let limits = match kind {
            RobotKind::Panda => JointLimits::panda(),
            RobotKind::Fr3 => JointLimits::fr3(),
        };
        let rx = DH.map(|(_, _, alpha)| rot_x_exact(alpha));
        // Translation of Rx(alpha) Tx(a) Rz(q) Tz(d) does not depend on q:
        // (a, 0, 0) + d Rx(alpha) e_z.
        let mut offsets = [Vector3::zeros(); 7];
        for (i, (a, d, _)) in DH.iter().enumerate() {
            offsets[i] = Vector3::new(*a, 0.0, 0.0) + rx[i].column(2) * *d;
        }
        // The chain step in `step` relies on alpha being 0 or +-pi/2.
        let alpha_sign = DH.map(|(_, _, alpha)| {
            if alpha > 0.0 {
                1
            } else if alpha < 0.0 {
                -1
            } else {
                0
            }
        });
        let flange_t_tcp = Self::hand_tcp();
        Self {
            kind,
            limits,
            flange_t_tcp,
            tcp_rt: Rt::from_isometry(&flange_t_tcp),
            alpha_sign,
            offsets,
        }
    }

    /// The Panda with the Franka Hand.
    pub fn panda() -> Self {
        Self::new(RobotKind::Panda)
    }

    /// The FR3 with the Franka Hand.
    pub fn fr3() -> Self {
        Self::new(RobotKind::Fr3)
    }

    /// The Franka Hand TCP relative to the flange, `Rz(-pi/4) Tz(0.1034)`.
    pub fn hand_tcp() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, HAND_TCP_D),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -FRAC_PI_4),
        )
    }

    /// The same robot with a user TCP `flange_t_tcp` (the TCP pose in the
    /// flange frame, like libfranka's `F_T_EE`).
    ///
    /// # Errors
    /// [`FrankaError::NonFinite`] for a non-finite transform.
    pub fn with_tcp(mut self, flange_t_tcp: Isometry3<f64>) -> Result<Self> {
        crate::pose::check_isometry(&flange_t_tcp)?;
        self.flange_t_tcp = flange_t_tcp;
        self.tcp_rt = Rt::from_isometry(&flange_t_tcp);
        Ok(self)
    }

    /// The same robot with other joint limits (e.g. a conservative subset).
    pub fn with_limits(mut self, limits: JointLimits) -> Self {
        self.limits = limits;
        self
    }

    /// Which arm.
    pub fn kind(&self) -> RobotKind {
        self.kind
    }

    /// The joint limits.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The TCP in the flange frame (`F_T_EE`).
    pub fn tcp(&self) -> &Isometry3<f64> {
        &self.flange_t_tcp
    }

    /// One DH step on a frame held as columns: `T * Rx(alpha) Tx(a) Rz(q) Tz(d)`.
    /// `R Rx(+-pi/2)` only permutes and negates columns, so no matrix product
    /// is needed for this table.
    #[inline(always)]
    fn step(&self, i: usize, cols: &mut [Vector3<f64>; 3], p: &mut Vector3<f64>, q: f64) {
        let (sq, cq) = q.sin_cos();
        *p +=
            cols[0] * self.offsets[i].x + cols[1] * self.offsets[i].y + cols[2] * self.offsets[i].z;
        let (c0, c1, c2) = match self.alpha_sign[i] {
            0 => (cols[0], cols[1], cols[2]),
            sgn => {
                let s = f64::from(sgn);
                (cols[0], cols[2] * s, cols[1] * -s)
            }
        };
        cols[0] = c0 * cq + c1 * sq;
        cols[1] = c1 * cq - c0 * sq;
        cols[2] = c2;
    }

    /// Frames 1..7 (in the base frame) into `out[0..7]` and the flange into `out[7]`.
    #[inline]
    pub(crate) fn chain_rt(&self, q: &Joints, out: &mut [Rt; 8]) {
        let mut cols = [Vector3::x(), Vector3::y(), Vector3::z()];
        let mut p = Vector3::zeros();
        for i in 0..7 {
            self.step(i, &mut cols, &mut p, q[i]);
            out[i] = Rt {
                r: Matrix3::from_columns(&cols),
                p,
            };
        }
        out[7] = Rt {
            p: p + cols[2] * FLANGE_D,
            r: out[6].r,
        };
    }

    #[inline]
    pub(crate) fn end_rt(&self, q: &Joints, frame: EndFrame) -> Rt {
        let mut cols = [Vector3::x(), Vector3::y(), Vector3::z()];
        let mut p = Vector3::zeros();
        for i in 0..7 {
            self.step(i, &mut cols, &mut p, q[i]);
        }
        let flange = Rt {
            p: p + cols[2] * FLANGE_D,
            r: Matrix3::from_columns(&cols),
        };
        match frame {
            EndFrame::Flange => flange,
            EndFrame::Tcp => flange.mul(&self.tcp_rt),
        }
    }

    /// Forward kinematics of every link: frames 1..7 of the DH chain, then the
    /// flange, then the TCP (9 poses in the base frame). Frame i's z axis is
    /// joint i's axis.
    pub fn fk_links(&self, q: &Joints) -> [Isometry3<f64>; 9] {
        let mut out = [Rt::identity(); 8];
        self.chain_rt(q, &mut out);
        let tcp = out[7].mul(&self.tcp_rt);
        std::array::from_fn(|i| {
            if i < 8 {
                out[i].to_isometry()
            } else {
                tcp.to_isometry()
            }
        })
    }

    /// Pose of the flange (`O_T_F`) or the TCP (`O_T_EE`) in the base frame.
    pub fn fk(&self, q: &Joints, frame: EndFrame) -> Isometry3<f64> {
        self.end_rt(q, frame).to_isometry()
    }

    /// Pose of the end frame as a 4x4 homogeneous matrix (no quaternion
    /// conversion; the fastest form).
    pub fn fk_matrix(&self, q: &Joints, frame: EndFrame) -> nalgebra::Matrix4<f64> {
        let t = self.end_rt(q, frame);
        let mut m = nalgebra::Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&t.r);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&t.p);
        m
    }

    /// Pose of the flange.
    pub fn fk_flange(&self, q: &Joints) -> Isometry3<f64> {
        self.fk(q, EndFrame::Flange)
    }

    /// Pose of the TCP.
    pub fn fk_tcp(&self, q: &Joints) -> Isometry3<f64> {
        self.fk(q, EndFrame::Tcp)
    }

    /// End pose and geometric Jacobian together (one pass over the chain).
    #[inline]
    pub(crate) fn fk_jacobian_rt(&self, q: &Joints, frame: EndFrame) -> (Rt, Jacobian) {
        let mut links = [Rt::identity(); 8];
        self.chain_rt(q, &mut links);
        let end = match frame {
            EndFrame::Flange => links[7],
            EndFrame::Tcp => links[7].mul(&self.tcp_rt),
        };
        let mut j = Jacobian::zeros();
        for i in 0..7 {
            // Geometric Jacobian of a revolute joint: [z_i x (p_e - o_i); z_i].
            let z = links[i].r.column(2).into_owned();
            let v = z.cross(&(end.p - links[i].p));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        (end, j)
    }

    /// The geometric Jacobian (6x7, rows vx vy vz wx wy wz, base frame) of the
    /// flange or TCP: `[v; w] = J dq`.
    pub fn jacobian(&self, q: &Joints, frame: EndFrame) -> Jacobian {
        self.fk_jacobian_rt(q, frame).1
    }

    /// Yoshikawa's manipulability `sqrt(det(J J^T))` of the full 6x7 Jacobian
    /// (0 at a singularity).
    pub fn manipulability(&self, q: &Joints, frame: EndFrame) -> f64 {
        let j = self.jacobian(q, frame);
        let jjt: Matrix6<f64> = j * j.transpose();
        jjt.determinant().max(0.0).sqrt()
    }

    /// Checks that `q` is finite and strictly within this robot's limits.
    ///
    /// # Errors
    /// As [`JointLimits::check`].
    pub fn check_joints(&self, q: &Joints) -> Result<()> {
        self.limits.check(q)
    }

    /// Converts a target given in `frame` into the flange pose.
    pub(crate) fn flange_target(&self, target: &Rt, frame: EndFrame) -> Rt {
        match frame {
            EndFrame::Flange => *target,
            EndFrame::Tcp => target.mul(&self.tcp_rt.inverse()),
        }
    }
}

/// Joint velocities to the end-frame twist `[v; w]` (convenience for tests
/// and users): `J dq`.
pub fn twist(j: &Jacobian, dq: &Joints) -> Matrix6x1<f64> {
    j * nalgebra::SVector::<f64, 7>::from_row_slice(dq)
}

impl Default for Robot {
    fn default() -> Self {
        Self::panda()
    }
}

/// Checks a joint slice has 7 finite entries and returns it as an array.
///
/// # Errors
/// [`FrankaError::WrongLength`] or [`FrankaError::NonFinite`].
pub fn joints_from_slice(q: &[f64]) -> Result<Joints> {
    let arr: Joints = q.try_into().map_err(|_| FrankaError::WrongLength {
        what: "joint vector",
        expected: 7,
        got: q.len(),
    })?;
    for v in arr {
        crate::error::check_finite("joint angle", v)?;
    }
    Ok(arr)
}
