//! The Panda's collision geometry: one or two capsules per link, the Franka
//! Hand and its two fingers at the commanded opening.
//!
//! # Source of the dimensions
//!
//! The arm and the hand housing use Franka's own coarse self-collision
//! volumes, the `collision_capsule`s of `franka_description`
//! (`frankaemika/franka_ros`, `franka_description/robots/common/franka_arm.xacro`
//! and `franka_hand.xacro`): the capsules that the robot's controller checks
//! for its internal self-collision, in the same link frames as the DH
//! chain of [`crate::DH`] (link 7's capsules in its frame turned by
//! `Rz(pi/4)`, the hand's frame being the flange turned by `Rz(-pi/4)`).
//! They were chosen over finer sphere sets (e.g. cuRobo's `franka_mesh.yml`)
//! because they come from the manufacturer, enclose the links with a few
//! centimetres to spare, and give an exact point distance in a few
//! nanoseconds. The hand's second capsule in `franka_hand.xacro` (the
//! fingers' envelope when fully open) is replaced by the two fingers at the
//! commanded opening: each finger is one capsule from the centre of its
//! screw mount, `(0, 0.0185, 0.011)` m, to the centre of its rubber pad,
//! `(0, 0.0076, 0.0453)` m, of radius 0.0095 m (about half the thickness
//! of the finger's collision boxes in `franka_hand.xacro`), in the finger's
//! frame, which sits at `(0, +-width/2, 0.0584)` in the hand frame. The FR3
//! shares the kinematics; its links are modelled by the Panda's capsules.
//!
//! | body | link frame | from (m) | to (m) | radius (m) |
//! |---|---|---|---|---|
//! | link0 | base | (-0.09, 0, 0.06) | (-0.06, 0, 0.06) | 0.06 |
//! | link1 | 1 | (0, 0, -0.333) | (0, 0, -0.05) | 0.06 |
//! | link2 | 2 | (0, 0, -0.06) | (0, 0, 0.06) | 0.06 |
//! | link3 | 3 | (0, 0, -0.22) | (0, 0, -0.07) | 0.06 |
//! | link4 | 4 | (0, 0, -0.06) | (0, 0, 0.06) | 0.06 |
//! | link5 | 5 | (0, 0, -0.31) | (0, 0, -0.21) | 0.06 |
//! | link5 forearm | 5 | (0, 0.08, -0.20) | (0, 0.08, -0.06) | 0.025 |
//! | link7 | 7 | (0, 0, -0.06) | (0, 0, 0.08) | 0.04 |
//! | link7 flange rim | 7 | Rz(pi/4) (0.055, 0, 0.082) | Rz(pi/4) (0.065, 0, 0.082) | 0.03 |
//! | link6 | 6 | (0, 0, -0.07) | (0, 0, 0.01) | 0.05 |
//! | hand | hand | (0, -0.05, 0.04) | (0, 0.05, 0.04) | 0.04 |
//! | left / right finger | finger | (0, +-0.0185, 0.011) | (0, +-0.0076, 0.0453) | 0.0095 |
//!
//! # Self-collision pairs
//!
//! Two bodies are checked against each other unless they are on the same
//! or adjacent links (the hand and both fingers count as one link after
//! link 7), or are link 1 and link 3 ([`EXCLUDED_PAIRS`]): their capsules
//! meet through the shoulder once joint 2 passes about 1.2 rad (in 27 % of
//! uniformly drawn postures), where the real links are joined by link 2's
//! housing and the arm moves freely to joint 2's limits. In 20,000 uniformly
//! drawn postures no other non-adjacent pair overlaps in every posture.

use std::f64::consts::FRAC_PI_4;
use std::fmt;

use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::limits::Joints;
use crate::robot::{Robot, Rt};

/// A rigid body of the collision model: which link carries a capsule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Link {
    /// The fixed base (link 0); checked only against the arm itself.
    Base,
    /// Link `i` of the DH chain, 1..=7 (moved by joint `i`).
    Arm(u8),
    /// The Franka Hand's housing.
    Hand,
    /// The finger on the hand's +y side.
    LeftFinger,
    /// The finger on the hand's -y side.
    RightFinger,
}

impl Link {
    /// The position along the chain: 0 for the base, `i` for link `i`, 8
    /// for the hand and its fingers (one rigid group after the flange).
    pub fn chain_index(self) -> u8 {
        match self {
            Link::Base => 0,
            Link::Arm(i) => i,
            Link::Hand | Link::LeftFinger | Link::RightFinger => 8,
        }
    }

    /// Whether this is one of the two fingers.
    pub fn is_finger(self) -> bool {
        matches!(self, Link::LeftFinger | Link::RightFinger)
    }

    /// Whether this is the Franka Hand: its housing or a finger (the links
    /// a grasped object may touch, MoveIt's "touch links" of the hand).
    pub fn is_hand(self) -> bool {
        self.chain_index() == 8
    }
}

impl fmt::Display for Link {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Link::Base => f.write_str("link0"),
            Link::Arm(i) => write!(f, "link{i}"),
            Link::Hand => f.write_str("hand"),
            Link::LeftFinger => f.write_str("left finger"),
            Link::RightFinger => f.write_str("right finger"),
        }
    }
}

/// A capsule: every point within `radius_m` of the segment `a`-`b` (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Capsule {
    /// One end of the axis.
    pub a: Point3<f64>,
    /// The other end of the axis.
    pub b: Point3<f64>,
    /// Radius (m).
    pub radius_m: f64,
}

impl Capsule {
    /// The capsule moved by the rigid transform `t`.
    pub(crate) fn transformed(&self, t: &Rt) -> Capsule {
        Capsule {
            a: Point3::from(t.r * self.a.coords + t.p),
            b: Point3::from(t.r * self.b.coords + t.p),
            radius_m: self.radius_m,
        }
    }

    /// Distance from `p` to the capsule's axis segment (m).
    #[inline]
    pub fn axis_distance(&self, p: &Point3<f64>) -> f64 {
        point_segment_distance(p, &self.a, &self.b)
    }
}

/// One capsule of the model, in the frame of its link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// The link carrying it.
    pub link: Link,
    /// A readable name (`link5 forearm`, `left finger`).
    pub name: &'static str,
    /// The capsule in the link's frame.
    pub capsule: Capsule,
}

/// Pairs of body names that are never checked against each other although
/// their links are not adjacent: their coarse capsules overlap through the
/// shoulder in postures the real arm reaches freely (see the
/// [module docs](crate::collision)).
pub const EXCLUDED_PAIRS: [(&str, &str); 1] = [("link1", "link3")];

/// Distance from the hand frame's origin to the fingers' frames along its z
/// axis (m; `franka_hand.xacro`, `finger_joint1`).
pub const FINGER_JOINT_Z_M: f64 = 0.0584;

fn cap(link: Link, name: &'static str, a: [f64; 3], b: [f64; 3], r: f64) -> Body {
    Body {
        link,
        name,
        capsule: Capsule {
            a: Point3::from(a),
            b: Point3::from(b),
            radius_m: r,
        },
    }
}

/// The Panda's bodies in chain order (see the table in the [module docs](crate::collision)).
pub fn panda_bodies() -> Vec<Body> {
    let (s, c) = FRAC_PI_4.sin_cos();
    let rim = |x: f64| [c * x, s * x, 0.082];
    vec![
        cap(
            Link::Base,
            "link0",
            [-0.09, 0.0, 0.06],
            [-0.06, 0.0, 0.06],
            0.06,
        ),
        cap(
            Link::Arm(1),
            "link1",
            [0.0, 0.0, -0.333],
            [0.0, 0.0, -0.05],
            0.06,
        ),
        cap(
            Link::Arm(2),
            "link2",
            [0.0, 0.0, -0.06],
            [0.0, 0.0, 0.06],
            0.06,
        ),
        cap(
            Link::Arm(3),
            "link3",
            [0.0, 0.0, -0.22],
            [0.0, 0.0, -0.07],
            0.06,
        ),
        cap(
            Link::Arm(4),
            "link4",
            [0.0, 0.0, -0.06],
            [0.0, 0.0, 0.06],
            0.06,
        ),
        cap(
            Link::Arm(5),
            "link5",
            [0.0, 0.0, -0.31],
            [0.0, 0.0, -0.21],
            0.06,
        ),
        cap(
            Link::Arm(5),
            "link5 forearm",
            [0.0, 0.08, -0.20],
            [0.0, 0.08, -0.06],
            0.025,
        ),
        cap(
            Link::Arm(6),
            "link6",
            [0.0, 0.0, -0.07],
            [0.0, 0.0, 0.01],
            0.05,
        ),
        cap(
            Link::Arm(7),
            "link7",
            [0.0, 0.0, -0.06],
            [0.0, 0.0, 0.08],
            0.04,
        ),
        cap(
            Link::Arm(7),
            "link7 flange rim",
            rim(0.055),
            rim(0.065),
            0.03,
        ),
        cap(
            Link::Hand,
            "hand",
            [0.0, -0.05, 0.04],
            [0.0, 0.05, 0.04],
            0.04,
        ),
        cap(
            Link::LeftFinger,
            "left finger",
            [0.0, 0.0185, 0.011],
            [0.0, 0.0076, 0.0453],
            0.0095,
        ),
        cap(
            Link::RightFinger,
            "right finger",
            [0.0, -0.0185, 0.011],
            [0.0, -0.0076, 0.0453],
            0.0095,
        ),
    ]
}

/// The bodies and the self-collision pairs of a Franka arm with the Franka
/// Hand.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionModel {
    bodies: Vec<Body>,
    self_pairs: Vec<(usize, usize)>,
}

impl Default for CollisionModel {
    fn default() -> Self {
        Self::panda()
    }
}

impl CollisionModel {
    /// The Panda (and FR3) with the Franka Hand.
    pub fn panda() -> Self {
        let bodies = panda_bodies();
        let mut self_pairs = Vec::new();
        for i in 0..bodies.len() {
            for j in i + 1..bodies.len() {
                let (a, b) = (&bodies[i], &bodies[j]);
                let apart = a.link.chain_index().abs_diff(b.link.chain_index()) >= 2;
                let excluded = EXCLUDED_PAIRS
                    .iter()
                    .any(|&(x, y)| (a.name, b.name) == (x, y) || (a.name, b.name) == (y, x));
                if apart && !excluded {
                    self_pairs.push((i, j));
                }
            }
        }
        Self { bodies, self_pairs }
    }

    /// The bodies in chain order, each in its link's frame.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// The pairs of body indices checked for self-collision.
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// Every body in the base frame at joints `q` with the fingers
    /// `width_m` apart (the caller checks `q` and the width).
    pub(crate) fn place(&self, robot: &Robot, q: &Joints, width_m: f64, out: &mut Vec<Capsule>) {
        let frames = LinkFrames::new(robot, q, width_m);
        out.clear();
        out.extend(
            self.bodies
                .iter()
                .map(|b| b.capsule.transformed(frames.get(b.link))),
        );
    }

    /// Every body in the base frame at joints `q` with the fingers
    /// `width_m` apart, in the order of [`Self::bodies`].
    pub fn capsules_at(&self, robot: &Robot, q: &Joints, width_m: f64) -> Vec<Capsule> {
        let mut out = Vec::with_capacity(self.bodies.len());
        self.place(robot, q, width_m, &mut out);
        out
    }
}

/// The frames of the base, links 1..7, hand and fingers at one posture.
struct LinkFrames {
    links: [Rt; 8],
    hand: Rt,
    left: Rt,
    right: Rt,
}

impl LinkFrames {
    fn new(robot: &Robot, q: &Joints, width_m: f64) -> Self {
        let mut chain = [Rt::identity(); 8];
        robot.chain_rt(q, &mut chain);
        let flange = chain[7];
        let (s, c) = (-FRAC_PI_4).sin_cos();
        let rz = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let hand = Rt {
            r: flange.r * rz,
            p: flange.p,
        };
        let finger = |side: f64| Rt {
            r: hand.r,
            p: hand.p + hand.r * Vector3::new(0.0, side * width_m * 0.5, FINGER_JOINT_Z_M),
        };
        let mut links = [Rt::identity(); 8];
        links[1..8].copy_from_slice(&chain[0..7]);
        Self {
            links,
            hand,
            left: finger(1.0),
            right: finger(-1.0),
        }
    }

    fn get(&self, link: Link) -> &Rt {
        match link {
            Link::Base => &self.links[0],
            Link::Arm(i) => &self.links[usize::from(i.min(7))],
            Link::Hand => &self.hand,
            Link::LeftFinger => &self.left,
            Link::RightFinger => &self.right,
        }
    }
}

/// Distance from `p` to the segment `a`-`b`.
#[inline]
pub fn point_segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let ap = p - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        (ap.dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (ap - ab * t).norm()
}

/// Distance between the segments `p1`-`q1` and `p2`-`q2`, after Ericson,
/// "Real-Time Collision Detection" (2005), section 5.1.9
/// (`ClosestPtSegmentSegment`).
pub fn segment_distance(
    p1: &Point3<f64>,
    q1: &Point3<f64>,
    p2: &Point3<f64>,
    q2: &Point3<f64>,
) -> f64 {
    const EPS: f64 = 1e-12;
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if a <= EPS && e <= EPS {
        return r.norm();
    }
    if a <= EPS {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > EPS {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    (c1 - c2).norm()
}
