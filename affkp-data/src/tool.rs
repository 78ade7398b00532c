//! Procedural tools of the UMD categories, built from analytic solids, with
//! part-level affordance labels and keypoint rules.
//!
//! A tool lives in its own frame: z up, resting on the table plane `z = 0`,
//! the handle (if any) along -x and the working part along +x. Sizes are
//! drawn from ranges of real kitchen and garden tools (UMD's objects, Myers
//! et al., ICRA 2015), so that openings of contain tools (bowl, mug, cup:
//! both rim diameters >= 6 cm) are larger than those of scoop tools (short
//! diameter < 6.5 cm, and shallow), and geometry rather than colour tells
//! them apart; handle and head of a hammer share a colour as often as not.
//!
//! Keypoints follow the conventions per affordance of
//! `affkp_core::Keypoints`; the rules that
//! depend on the viewpoint ("across the handle", "on the side facing the
//! camera") are kept as [`KeypointRule`]s and evaluated once the tool is
//! placed in front of a camera.

use std::fmt;
use std::str::FromStr;

use affkp_core::{Affordance, Symmetry};
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::shape::{Convex, Solid};

/// A tool category of the UMD part-affordance data set (a subset of its 17).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToolCategory {
    /// Grasp + cut. The blade's edge side (random) is a ground bevel, a
    /// thinner and darker strip that stops short of the tip (the edge
    /// curves up to the spine there), so an image tells the edge from the
    /// spine.
    Knife,
    /// Grasp + cut (a bevelled edge, as the knife's).
    Saw,
    /// Grasp + scoop.
    Spoon,
    /// Grasp + scoop.
    Ladle,
    /// Grasp + scoop (an ice-cream or flour scoop).
    Scoop,
    /// Grasp + scoop.
    Trowel,
    /// Grasp + scoop (UMD labels a turner's blade "support", which our label
    /// set drops; here the flat blade is a scoop).
    Turner,
    /// Grasp + scoop (a hand shovel).
    Shovel,
    /// Contain + wrap-grasp + grasp (the handle).
    Mug,
    /// Contain + wrap-grasp.
    Cup,
    /// Contain.
    Bowl,
    /// Grasp + pound. One face strikes (random side); the head's back half
    /// is the claw, thinner along the handle, so an image tells the faces
    /// apart.
    Hammer,
    /// Grasp + pound (two striking faces).
    Mallet,
    /// Grasp + pound (a meat tenderizer, two faces).
    Tenderizer,
    /// Wrap-grasp (a tomato-like fruit).
    Tomato,
    /// Wrap-grasp (a sausage: the cut task's target, a capsule lying on the
    /// table).
    Sausage,
}

impl ToolCategory {
    /// Every category.
    pub const ALL: [ToolCategory; 16] = [
        ToolCategory::Knife,
        ToolCategory::Saw,
        ToolCategory::Spoon,
        ToolCategory::Ladle,
        ToolCategory::Scoop,
        ToolCategory::Trowel,
        ToolCategory::Turner,
        ToolCategory::Shovel,
        ToolCategory::Mug,
        ToolCategory::Cup,
        ToolCategory::Bowl,
        ToolCategory::Hammer,
        ToolCategory::Mallet,
        ToolCategory::Tenderizer,
        ToolCategory::Tomato,
        ToolCategory::Sausage,
    ];

    /// The categories of the default synthetic scenes
    /// ([`SceneConfig::default`](crate::SceneConfig)): every category but the
    /// sausage, which came later and is drawn only where a configuration
    /// names it, so that data sets generated before it keep their seeds.
    pub const SCENE_DEFAULT: [ToolCategory; 15] = {
        // ALL without its last entry (the sausage), derived so the two lists
        // cannot drift apart.
        let mut out = [ToolCategory::Knife; 15];
        let mut k = 0;
        while k < out.len() {
            out[k] = Self::ALL[k];
            k += 1;
        }
        out
    };

    /// The category's name, as UMD spells its folders (`knife`, `mug`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            ToolCategory::Knife => "knife",
            ToolCategory::Saw => "saw",
            ToolCategory::Spoon => "spoon",
            ToolCategory::Ladle => "ladle",
            ToolCategory::Scoop => "scoop",
            ToolCategory::Trowel => "trowel",
            ToolCategory::Turner => "turner",
            ToolCategory::Shovel => "shovel",
            ToolCategory::Mug => "mug",
            ToolCategory::Cup => "cup",
            ToolCategory::Bowl => "bowl",
            ToolCategory::Hammer => "hammer",
            ToolCategory::Mallet => "mallet",
            ToolCategory::Tenderizer => "tenderizer",
            ToolCategory::Tomato => "tomato",
            ToolCategory::Sausage => "sausage",
        }
    }

    /// Whether the tool stands upright (its opening up) rather than lying flat.
    pub const fn is_upright(self) -> bool {
        matches!(
            self,
            ToolCategory::Mug | ToolCategory::Cup | ToolCategory::Bowl
        )
    }
}

impl fmt::Display for ToolCategory {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ToolCategory {
    type Err = DataError;
    fn from_str(s: &str) -> Result<Self> {
        ToolCategory::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| DataError::InvalidConfig(format!("unknown tool category {s:?}")))
    }
}

/// One rigid part of a tool: a solid (or a shell, `outer \ inner`), the
/// affordance of its outside and of its inside wall, and its base colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// The solid.
    pub outer: Solid,
    /// A solid subtracted from `outer` (the hollow of a shell).
    pub inner: Option<Solid>,
    /// Label of the outer surface.
    pub label: Affordance,
    /// Label of the inner wall (when `inner` is set).
    pub inner_label: Affordance,
    /// Base colour, linear RGB in [0, 1].
    pub color: [f32; 3],
}

/// How one keypoint is placed, in the tool frame. Rules that depend on the
/// viewpoint are resolved by [`KeypointRule::resolve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeypointRule {
    /// A fixed point on the tool's surface.
    At(Point3<f64>),
    /// A point across a round body from the viewer's side: `center + side *
    /// ACROSS_FRACTION * radius * s` ([`affkp_core::ACROSS_FRACTION`],
    /// 0.95), with `s` the unit vector perpendicular to both the body's
    /// `axis` and the line of sight (handle contact points, the width of a
    /// cup).
    Across {
        /// A point on the body's axis.
        center: Point3<f64>,
        /// The body's axis.
        axis: Vector3<f64>,
        /// The body's radius there.
        radius: f64,
        /// +1 or -1.
        side: f64,
    },
    /// A point on a round body toward (`side = +1`) or away from
    /// (`side = -1`) the camera: `center + side * radius * f`, with `f` the
    /// direction to the camera made orthogonal to `axis`.
    Facing {
        /// A point on the body's axis.
        center: Point3<f64>,
        /// The body's axis.
        axis: Vector3<f64>,
        /// The body's radius there.
        radius: f64,
        /// +1 toward the camera, -1 away.
        side: f64,
    },
}

impl KeypointRule {
    /// The keypoint in the camera frame, for a tool at `camera_from_tool`
    /// seen by a camera at the origin.
    pub fn resolve(&self, camera_from_tool: &Isometry3<f64>) -> Point3<f64> {
        let sideways = |center: &Point3<f64>, axis: &Vector3<f64>, toward: bool| {
            let c = camera_from_tool * center;
            let a = (camera_from_tool * axis).normalize();
            let view = c.coords;
            let dir = if toward {
                let f = -view + a * a.dot(&view);
                f.try_normalize(1e-12)
            } else {
                a.cross(&view).try_normalize(1e-12)
            };
            // Seen along the axis there is no preferred side: use the tool's x.
            let dir = dir.unwrap_or_else(|| {
                (camera_from_tool * Vector3::x())
                    .cross(&a)
                    .try_normalize(1e-12)
                    .unwrap_or(Vector3::x())
            });
            (c, dir)
        };
        match *self {
            KeypointRule::At(p) => camera_from_tool * p,
            KeypointRule::Across {
                center,
                axis,
                radius,
                side,
            } => {
                let (c, s) = sideways(&center, &axis, false);
                c + s * (side * affkp_core::ACROSS_FRACTION * radius)
            }
            KeypointRule::Facing {
                center,
                axis,
                radius,
                side,
            } => {
                let (c, f) = sideways(&center, &axis, true);
                c + f * (side * radius)
            }
        }
    }
}

/// An affordance region of a tool: its label, symmetry and keypoint rules.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionSpec {
    /// The region's affordance.
    pub affordance: Affordance,
    /// Which keypoint pairs may swap (AffKp's `func_sym_flag`).
    pub symmetry: Symmetry,
    /// The rules of kp1..kp4.
    pub keypoints: [KeypointRule; 4],
}

/// A procedural tool in its own frame (z up, resting on `z = 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Tool {
    /// Its category.
    pub category: ToolCategory,
    /// Its parts.
    pub parts: Vec<Part>,
    /// Its affordance regions (at most one per affordance).
    pub regions: Vec<RegionSpec>,
}

impl Tool {
    /// The axis-aligned box `[min, max]` (tool frame, metres) that holds the
    /// bounding boxes of all parts.
    pub fn bounds(&self) -> [Point3<f64>; 2] {
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for part in &self.parts {
            let h = match part.outer.shape {
                Convex::Ellipsoid(r) | Convex::Cuboid(r) => r,
                Convex::Cylinder {
                    radius,
                    half_height,
                } => Vector3::new(radius, radius, half_height),
                Convex::Capsule {
                    radius,
                    half_length,
                } => Vector3::new(radius, radius, half_length + radius),
            };
            for corner in 0..8 {
                let sx = if corner & 1 == 0 { -1.0 } else { 1.0 };
                let sy = if corner & 2 == 0 { -1.0 } else { 1.0 };
                let sz = if corner & 4 == 0 { -1.0 } else { 1.0 };
                let p = part.outer.pose * Point3::new(sx * h.x, sy * h.y, sz * h.z);
                lo = lo.inf(&p);
                hi = hi.sup(&p);
            }
        }
        [lo, hi]
    }

    /// The tool moved by `t` (parts and keypoint rules alike).
    pub fn transformed(&self, t: &Isometry3<f64>) -> Tool {
        let rule = |r: &KeypointRule| match *r {
            KeypointRule::At(p) => KeypointRule::At(t * p),
            KeypointRule::Across {
                center,
                axis,
                radius,
                side,
            } => KeypointRule::Across {
                center: t * center,
                axis: t * axis,
                radius,
                side,
            },
            KeypointRule::Facing {
                center,
                axis,
                radius,
                side,
            } => KeypointRule::Facing {
                center: t * center,
                axis: t * axis,
                radius,
                side,
            },
        };
        Tool {
            category: self.category,
            parts: self
                .parts
                .iter()
                .map(|p| Part {
                    outer: p.outer.transformed(t),
                    inner: p.inner.map(|s| s.transformed(t)),
                    ..p.clone()
                })
                .collect(),
            regions: self
                .regions
                .iter()
                .map(|r| RegionSpec {
                    keypoints: r.keypoints.each_ref().map(rule),
                    ..r.clone()
                })
                .collect(),
        }
    }

    /// The tool tipped over onto its side: turned by a quarter turn about
    /// its x axis (`toward` = +1 or -1 picks the direction) and lifted back
    /// onto the table (its bounding box's lowest point at `z = 0`).
    pub fn tipped_over(&self, toward: f64) -> Tool {
        let turn = nalgebra::UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            toward.signum() * std::f64::consts::FRAC_PI_2,
        );
        let turned = self.transformed(&Isometry3::from_parts(Default::default(), turn));
        let lift = -turned.bounds()[0].z;
        turned.transformed(&Isometry3::translation(0.0, 0.0, lift))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn every_category_builds_with_its_affordances() {
        let mut rng = StdRng::seed_from_u64(7);
        for cat in ToolCategory::ALL {
            for _ in 0..20 {
                let tool = Tool::random(cat, &mut rng);
                let labels: Vec<_> = tool.regions.iter().map(|r| r.affordance).collect();
                let expected: &[Affordance] = match cat {
                    ToolCategory::Knife | ToolCategory::Saw => {
                        &[Affordance::Grasp, Affordance::Cut]
                    }
                    ToolCategory::Mug => &[
                        Affordance::Contain,
                        Affordance::WrapGrasp,
                        Affordance::Grasp,
                    ],
                    ToolCategory::Cup => &[Affordance::Contain, Affordance::WrapGrasp],
                    ToolCategory::Bowl => &[Affordance::Contain],
                    ToolCategory::Hammer | ToolCategory::Mallet | ToolCategory::Tenderizer => {
                        &[Affordance::Grasp, Affordance::Pound]
                    }
                    ToolCategory::Tomato | ToolCategory::Sausage => &[Affordance::WrapGrasp],
                    _ => &[Affordance::Grasp, Affordance::Scoop],
                };
                assert_eq!(labels, expected, "{cat}");
                // Every part label appears among the regions.
                for p in &tool.parts {
                    assert!(
                        labels.contains(&p.label) && labels.contains(&p.inner_label),
                        "{cat}"
                    );
                }
                // The tool rests on the table (boxes of tilted capsules may
                // poke a little below it).
                let [lo, hi] = tool.bounds();
                assert!(lo.x < hi.x && lo.y < hi.y && hi.z > 0.0, "{cat}");
                assert!(lo.z > -0.01, "{cat} sinks into the table: {lo}");
            }
        }
    }

    #[test]
    fn tipping_over_keeps_the_tool_on_the_table() {
        let mut rng = StdRng::seed_from_u64(5);
        let cup = Tool::random(ToolCategory::Mug, &mut rng);
        let lying = cup.tipped_over(1.0);
        let ([lo, hi], [lo0, hi0]) = (lying.bounds(), cup.bounds());
        assert!(lo.z.abs() < 1e-12, "rests on the table");
        // The height became the depth: z extent now equals the old y extent.
        assert!(((hi.z - lo.z) - (hi0.y - lo0.y)).abs() < 1e-9);
        assert!(((hi.y - lo.y) - (hi0.z - lo0.z)).abs() < 1e-9);
        // Keypoint rules move with the parts: the rim centre (old z = h)
        // now lies at old -y... i.e. on the side, at the body's mid height.
        let KeypointRule::Facing { center, axis, .. } = lying.regions[0].keypoints[2] else {
            panic!()
        };
        assert!(
            axis.z.abs() < 1e-12 && (axis.norm() - 1.0).abs() < 1e-12,
            "the axis is horizontal"
        );
        assert!(
            (center.z - (hi.z - lo.z) / 2.0).abs() < 0.02,
            "rim centre at the body's middle height"
        );
    }

    #[test]
    fn names_round_trip() {
        for c in ToolCategory::ALL {
            assert_eq!(c.name().parse::<ToolCategory>().unwrap(), c);
            assert_eq!(
                serde_json::to_string(&c).unwrap(),
                format!("\"{}\"", c.name())
            );
        }
        assert!("spork".parse::<ToolCategory>().is_err());
    }

    #[test]
    fn across_is_perpendicular_to_axis_and_view() {
        // A vertical body 1 m in front of the camera (camera z forward): the
        // "across" points must lie left and right (camera x).
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        let rule = KeypointRule::Across {
            center: Point3::origin(),
            axis: Vector3::y(),
            radius: 0.1,
            side: 1.0,
        };
        let p = rule.resolve(&pose);
        assert!(
            (p.x.abs() - 0.095).abs() < 1e-12 && p.y.abs() < 1e-12 && (p.z - 1.0).abs() < 1e-12
        );
        let facing = KeypointRule::Facing {
            center: Point3::origin(),
            axis: Vector3::y(),
            radius: 0.1,
            side: 1.0,
        };
        let q = facing.resolve(&pose);
        assert!((q.z - 0.9).abs() < 1e-12, "toward the camera: {q}");
    }

    #[test]
    fn contain_openings_are_larger_than_scoop_openings() {
        let mut rng = StdRng::seed_from_u64(3);
        let pose = Isometry3::translation(0.0, 0.0, 1.0);
        let short_diameter = |t: &Tool, a: Affordance| {
            let r = t.regions.iter().find(|r| r.affordance == a).unwrap();
            let k: Vec<_> = r.keypoints.iter().map(|k| k.resolve(&pose)).collect();
            (k[0] - k[1]).norm().min((k[2] - k[3]).norm())
        };
        for _ in 0..50 {
            for c in [ToolCategory::Mug, ToolCategory::Cup, ToolCategory::Bowl] {
                assert!(short_diameter(&Tool::random(c, &mut rng), Affordance::Contain) >= 0.05);
            }
            for c in [
                ToolCategory::Spoon,
                ToolCategory::Ladle,
                ToolCategory::Scoop,
                ToolCategory::Trowel,
                ToolCategory::Shovel,
                ToolCategory::Turner,
            ] {
                assert!(short_diameter(&Tool::random(c, &mut rng), Affordance::Scoop) < 0.065);
            }
        }
    }
}
