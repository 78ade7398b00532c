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
//! Keypoints follow DESIGN.md's conventions per affordance; the rules that
//! depend on the viewpoint ("across the handle", "on the side facing the
//! camera") are kept as [`KeypointRule`]s and evaluated once the tool is
//! placed in front of a camera.

use std::fmt;
use std::str::FromStr;

use affkp_core::{Affordance, Symmetry};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::shape::{Convex, Solid};

/// A tool category of the UMD part-affordance data set (a subset of its 17).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToolCategory {
    /// Grasp + cut.
    Knife,
    /// Grasp + cut.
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
    /// Grasp + pound.
    Hammer,
    /// Grasp + pound (two striking faces).
    Mallet,
    /// Grasp + pound (a meat tenderizer, two faces).
    Tenderizer,
    /// Wrap-grasp (a tomato-like fruit).
    Tomato,
}

impl ToolCategory {
    /// Every category.
    pub const ALL: [ToolCategory; 15] = [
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
    ];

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
    /// 0.95 radius * s`, with `s` the unit vector perpendicular to both the
    /// body's `axis` and the line of sight (handle contact points, the
    /// width of a cup).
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
                c + s * (side * 0.95 * radius)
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

    /// Builds a random tool of `category`; sizes and colours come from `rng`.
    pub fn random(category: ToolCategory, rng: &mut impl Rng) -> Tool {
        let mut b = Builder {
            rng,
            parts: Vec::new(),
            regions: Vec::new(),
        };
        match category {
            ToolCategory::Knife | ToolCategory::Saw => b.bladed(category),
            ToolCategory::Spoon
            | ToolCategory::Ladle
            | ToolCategory::Scoop
            | ToolCategory::Trowel
            | ToolCategory::Shovel => b.scooping(category),
            ToolCategory::Turner => b.turner(),
            ToolCategory::Mug | ToolCategory::Cup => b.cup(category == ToolCategory::Mug),
            ToolCategory::Bowl => b.bowl(),
            ToolCategory::Hammer | ToolCategory::Tenderizer => b.boxed_head(category),
            ToolCategory::Mallet => b.mallet(),
            ToolCategory::Tomato => b.tomato(),
        }
        Tool {
            category,
            parts: b.parts,
            regions: b.regions,
        }
    }
}

const WOOD: [f32; 3] = [0.55, 0.35, 0.18];
const STEEL: [f32; 3] = [0.70, 0.72, 0.75];
const HANDLE_COLOURS: [[f32; 3]; 6] = [
    WOOD,
    [0.08, 0.08, 0.09],
    [0.70, 0.10, 0.10],
    [0.15, 0.30, 0.70],
    [0.90, 0.75, 0.20],
    [0.20, 0.60, 0.25],
];
const BODY_COLOURS: [[f32; 3]; 5] = [
    [0.90, 0.90, 0.88],
    [0.20, 0.45, 0.75],
    [0.80, 0.30, 0.20],
    [0.30, 0.65, 0.40],
    [0.95, 0.80, 0.30],
];

/// Rotation taking the local z axis onto `dir`.
fn z_onto(dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::z(), dir).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

struct Builder<'a, R: Rng> {
    rng: &'a mut R,
    parts: Vec<Part>,
    regions: Vec<RegionSpec>,
}

impl<R: Rng> Builder<'_, R> {
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.rng.random_range(lo..hi)
    }

    /// A base colour with +-8% variation per channel.
    fn vary(&mut self, c: [f32; 3]) -> [f32; 3] {
        let k: f32 = self.rng.random_range(0.85..1.15);
        c.map(|v| (v * k * self.rng.random_range(0.92..1.08f32)).clamp(0.0, 1.0))
    }

    fn pick(&mut self, palette: &[[f32; 3]]) -> [f32; 3] {
        let c = palette[self.rng.random_range(0..palette.len())];
        self.vary(c)
    }

    fn solid(&mut self, outer: Solid, label: Affordance, color: [f32; 3]) {
        self.parts.push(Part {
            outer,
            inner: None,
            label,
            inner_label: label,
            color,
        });
    }

    /// A capsule from `a` to `b`.
    fn capsule(
        &mut self,
        a: Point3<f64>,
        b: Point3<f64>,
        r: f64,
        label: Affordance,
        color: [f32; 3],
    ) {
        let mid = Point3::from((a.coords + b.coords) / 2.0);
        let pose = Isometry3::from_parts(Translation3::from(mid.coords), z_onto(&(b - a)));
        let shape = Convex::Capsule {
            radius: r,
            half_length: (b - a).norm() / 2.0,
        };
        self.solid(Solid::new(shape, pose), label, color);
    }

    /// A straight handle along -x from `x_join` at axis height `z`; returns
    /// its grasp region (DESIGN.md: kp1 free end, kp2 junction, kp3/kp4
    /// across the middle).
    fn handle(&mut self, length: f64, r: f64, z: f64, x_join: f64, color: [f32; 3]) {
        let (free, join) = (x_join - length, x_join);
        self.capsule(
            Point3::new(free, 0.0, z),
            Point3::new(join, 0.0, z),
            r,
            Affordance::Grasp,
            color,
        );
        let mid = Point3::new((free + join) / 2.0, 0.0, z);
        let across = |side| KeypointRule::Across {
            center: mid,
            axis: Vector3::x(),
            radius: r,
            side,
        };
        self.regions.push(RegionSpec {
            affordance: Affordance::Grasp,
            symmetry: Symmetry::Swap34,
            keypoints: [
                KeypointRule::At(Point3::new(free, 0.0, z + r)),
                KeypointRule::At(Point3::new(join, 0.0, z + r)),
                across(1.0),
                across(-1.0),
            ],
        });
    }

    fn bladed(&mut self, category: ToolCategory) {
        let saw = category == ToolCategory::Saw;
        let (hl, hr) = if saw {
            (self.range(0.10, 0.13), self.range(0.012, 0.016))
        } else {
            (self.range(0.09, 0.13), self.range(0.008, 0.012))
        };
        let (bl, bw, bt) = if saw {
            (
                self.range(0.20, 0.30),
                self.range(0.04, 0.07),
                self.range(0.0015, 0.0025),
            )
        } else {
            (
                self.range(0.10, 0.20),
                self.range(0.018, 0.035),
                self.range(0.002, 0.003),
            )
        };
        let hc = self.pick(&HANDLE_COLOURS);
        let steel = self.vary(STEEL);
        self.handle(hl, hr, hr, 0.0, hc);
        let pose = at(bl / 2.0, 0.0, bt / 2.0);
        self.solid(
            Solid::new(
                Convex::Cuboid(Vector3::new(bl / 2.0, bw / 2.0, bt / 2.0)),
                pose,
            ),
            Affordance::Cut,
            steel,
        );
        // DESIGN.md, cut: kp1 on the spine, kp2 on the edge opposite it (the
        // contact point), kp3 the blade's end at the handle, kp4 its tip; all
        // on the top face. Which long side is the edge is random (a mirror).
        let edge: f64 = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let (inset, top) = (0.1 * bw, bt);
        self.regions.push(RegionSpec {
            affordance: Affordance::Cut,
            symmetry: Symmetry::None,
            keypoints: [
                KeypointRule::At(Point3::new(bl / 2.0, -edge * (bw / 2.0 - inset), top)),
                KeypointRule::At(Point3::new(bl / 2.0, edge * (bw / 2.0 - inset), top)),
                KeypointRule::At(Point3::new(inset, 0.0, top)),
                KeypointRule::At(Point3::new(bl - inset, 0.0, top)),
            ],
        });
    }

    /// An open shell: the lower half of an ellipsoid with semi-axes `r`
    /// centred at `c`, `t` thick; its rim lies in the plane `z = c.z`.
    fn ellipsoid_shell(
        &mut self,
        c: Point3<f64>,
        r: Vector3<f64>,
        t: f64,
        label: Affordance,
        color: [f32; 3],
    ) {
        let pose = at(c.x, c.y, c.z);
        let outer = Solid::new(Convex::Ellipsoid(r), pose).clipped(0.0);
        let inner = Solid::new(Convex::Ellipsoid(r - Vector3::repeat(t)), pose);
        self.parts.push(Part {
            outer,
            inner: Some(inner),
            label,
            inner_label: label,
            color,
        });
    }

    /// DESIGN.md, scoop and contain: kp1, kp2 the ends of the long rim
    /// diameter (kp1 nearer the handle), kp3, kp4 the perpendicular ones.
    fn rim_region(&mut self, aff: Affordance, sym: Symmetry, c: Point3<f64>, half: [f64; 2]) {
        self.regions.push(RegionSpec {
            affordance: aff,
            symmetry: sym,
            keypoints: [
                KeypointRule::At(c + Vector3::new(-half[0], 0.0, 0.0)),
                KeypointRule::At(c + Vector3::new(half[0], 0.0, 0.0)),
                KeypointRule::At(c + Vector3::new(0.0, half[1], 0.0)),
                KeypointRule::At(c + Vector3::new(0.0, -half[1], 0.0)),
            ],
        });
    }

    fn scooping(&mut self, category: ToolCategory) {
        // (handle length, handle radius, semi-axes a (along x), b, c)
        let (hl, hr, a, b, c) = match category {
            ToolCategory::Spoon => {
                let a = self.range(0.018, 0.028);
                (
                    self.range(0.10, 0.14),
                    self.range(0.004, 0.006),
                    a,
                    a * self.range(0.6, 0.75),
                    a * self.range(0.35, 0.5),
                )
            }
            ToolCategory::Ladle => {
                let a = self.range(0.026, 0.032);
                (
                    self.range(0.18, 0.26),
                    self.range(0.005, 0.007),
                    a,
                    a,
                    a * self.range(0.7, 0.9),
                )
            }
            ToolCategory::Scoop => {
                let a = self.range(0.022, 0.03);
                (
                    self.range(0.09, 0.12),
                    self.range(0.010, 0.013),
                    a,
                    a,
                    a * self.range(0.8, 1.0),
                )
            }
            ToolCategory::Trowel => (
                self.range(0.10, 0.13),
                self.range(0.012, 0.016),
                self.range(0.05, 0.07),
                self.range(0.028, 0.032),
                self.range(0.010, 0.016),
            ),
            _ => (
                self.range(0.10, 0.14),
                self.range(0.012, 0.016),
                self.range(0.045, 0.06),
                self.range(0.026, 0.032),
                self.range(0.015, 0.022),
            ),
        };
        let t = 0.0015_f64.max(0.04 * b);
        let hc = self.pick(&HANDLE_COLOURS);
        let metal = if self.rng.random_bool(0.7) {
            self.vary(STEEL)
        } else {
            hc
        };
        let z_handle = c.max(hr);
        self.handle(hl, hr, z_handle, 0.0, hc);
        let center = Point3::new(a, 0.0, c);
        self.ellipsoid_shell(center, Vector3::new(a, b, c), t, Affordance::Scoop, metal);
        self.rim_region(
            Affordance::Scoop,
            Symmetry::Swap34,
            center,
            [a - t / 2.0, b - t / 2.0],
        );
    }

    fn turner(&mut self) {
        let (hl, hr) = (self.range(0.12, 0.16), self.range(0.008, 0.012));
        let (bx, by, bz) = (self.range(0.035, 0.05), self.range(0.025, 0.032), 0.0012);
        let hc = self.pick(&HANDLE_COLOURS);
        let blade = if self.rng.random_bool(0.5) {
            self.vary(STEEL)
        } else {
            hc
        };
        self.handle(hl, hr, hr, 0.0, hc);
        self.solid(
            Solid::new(Convex::Cuboid(Vector3::new(bx, by, bz)), at(bx, 0.0, bz)),
            Affordance::Scoop,
            blade,
        );
        let inset = 0.1 * by;
        self.rim_region(
            Affordance::Scoop,
            Symmetry::Swap34,
            Point3::new(bx, 0.0, 2.0 * bz),
            [bx - inset, by - inset],
        );
    }

    fn cup(&mut self, handle: bool) {
        let (r, h, wall) = if handle {
            (self.range(0.035, 0.045), self.range(0.08, 0.105), 0.004)
        } else {
            (self.range(0.032, 0.042), self.range(0.07, 0.12), 0.003)
        };
        let bottom = 0.006;
        let body = self.pick(&BODY_COLOURS);
        let outer = Solid::new(
            Convex::Cylinder {
                radius: r,
                half_height: h / 2.0,
            },
            at(0.0, 0.0, h / 2.0),
        );
        let inner = Solid::new(
            Convex::Cylinder {
                radius: r - wall,
                half_height: h / 2.0,
            },
            at(0.0, 0.0, h / 2.0 + bottom),
        );
        self.parts.push(Part {
            outer,
            inner: Some(inner),
            label: Affordance::WrapGrasp,
            inner_label: Affordance::Contain,
            color: body,
        });
        let z = Vector3::z();
        // Contain on the rim; a round opening has no preferred diameter, so
        // kp1/kp2 run across the line of sight, kp3 far and kp4 near.
        let rim = Point3::new(0.0, 0.0, h);
        let rr = r - wall / 2.0;
        self.regions.push(RegionSpec {
            affordance: Affordance::Contain,
            symmetry: Symmetry::Both,
            keypoints: [
                KeypointRule::Across {
                    center: rim,
                    axis: z,
                    radius: rr / 0.95,
                    side: 1.0,
                },
                KeypointRule::Across {
                    center: rim,
                    axis: z,
                    radius: rr / 0.95,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: rim,
                    axis: z,
                    radius: rr,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: rim,
                    axis: z,
                    radius: rr,
                    side: 1.0,
                },
            ],
        });
        // DESIGN.md, wrap-grasp: kp1, kp2 across the body at the grasp
        // height, kp3 on the top edge and kp4 on the base, facing the camera.
        let grasp = Point3::new(0.0, 0.0, h / 2.0);
        self.regions.push(RegionSpec {
            affordance: Affordance::WrapGrasp,
            symmetry: Symmetry::Swap12,
            keypoints: [
                KeypointRule::Across {
                    center: grasp,
                    axis: z,
                    radius: r,
                    side: 1.0,
                },
                KeypointRule::Across {
                    center: grasp,
                    axis: z,
                    radius: r,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: Point3::new(0.0, 0.0, h),
                    axis: z,
                    radius: r,
                    side: 1.0,
                },
                KeypointRule::Facing {
                    center: Point3::origin(),
                    axis: z,
                    radius: r,
                    side: 1.0,
                },
            ],
        });
        if handle {
            let (hr, out) = (self.range(0.005, 0.007), r + self.range(0.022, 0.032));
            let (lo, hi) = (0.3 * h, 0.75 * h);
            let hc = if self.rng.random_bool(0.8) {
                body
            } else {
                self.pick(&BODY_COLOURS)
            };
            let g = Affordance::Grasp;
            self.capsule(
                Point3::new(r - wall, 0.0, hi),
                Point3::new(out, 0.0, hi),
                hr,
                g,
                hc,
            );
            self.capsule(
                Point3::new(out, 0.0, hi),
                Point3::new(out, 0.0, lo),
                hr,
                g,
                hc,
            );
            self.capsule(
                Point3::new(out, 0.0, lo),
                Point3::new(r - wall, 0.0, lo),
                hr,
                g,
                hc,
            );
            let mid = Point3::new(out, 0.0, (lo + hi) / 2.0);
            let across = |side| KeypointRule::Across {
                center: mid,
                axis: z,
                radius: hr,
                side,
            };
            self.regions.push(RegionSpec {
                affordance: g,
                symmetry: Symmetry::Swap34,
                keypoints: [
                    KeypointRule::At(Point3::new(out + hr, 0.0, lo)),
                    KeypointRule::At(Point3::new(out + hr, 0.0, hi)),
                    across(1.0),
                    across(-1.0),
                ],
            });
        }
    }

    fn bowl(&mut self) {
        let (rho, depth, t) = (self.range(0.06, 0.10), self.range(0.04, 0.07), 0.004);
        // A spherical cap of opening radius rho and depth d has sphere radius
        // R = (rho^2 + d^2) / (2 d) (intersecting chords).
        let big_r = (rho * rho + depth * depth) / (2.0 * depth);
        let pose = at(0.0, 0.0, big_r);
        let outer =
            Solid::new(Convex::Ellipsoid(Vector3::repeat(big_r)), pose).clipped(depth - big_r);
        let inner = Solid::new(Convex::Ellipsoid(Vector3::repeat(big_r - t)), pose);
        let color = self.pick(&BODY_COLOURS);
        self.parts.push(Part {
            outer,
            inner: Some(inner),
            label: Affordance::Contain,
            inner_label: Affordance::Contain,
            color,
        });
        let rim = Point3::new(0.0, 0.0, depth);
        let dz = big_r - depth;
        let inner_rho = ((big_r - t).powi(2) - dz * dz).max(0.0).sqrt();
        let rr = (rho + inner_rho) / 2.0;
        let z = Vector3::z();
        self.regions.push(RegionSpec {
            affordance: Affordance::Contain,
            symmetry: Symmetry::Both,
            keypoints: [
                KeypointRule::Across {
                    center: rim,
                    axis: z,
                    radius: rr / 0.95,
                    side: 1.0,
                },
                KeypointRule::Across {
                    center: rim,
                    axis: z,
                    radius: rr / 0.95,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: rim,
                    axis: z,
                    radius: rr,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: rim,
                    axis: z,
                    radius: rr,
                    side: 1.0,
                },
            ],
        });
    }

    /// DESIGN.md, pound: kp1 on the back of the head, kp2 the striking face
    /// centre, kp3 where the handle joins the head, kp4 opposite; placed on
    /// the head's top face, just inside its edges.
    fn pound_region(&mut self, sym: Symmetry, head_x: [f64; 2], face_y: f64, top: f64) {
        let inset = 0.08 * (head_x[1] - head_x[0]);
        let xm = (head_x[0] + head_x[1]) / 2.0;
        self.regions.push(RegionSpec {
            affordance: Affordance::Pound,
            symmetry: sym,
            keypoints: [
                KeypointRule::At(Point3::new(xm, -face_y * 0.92, top)),
                KeypointRule::At(Point3::new(xm, face_y * 0.92, top)),
                KeypointRule::At(Point3::new(head_x[0] + inset, 0.0, top)),
                KeypointRule::At(Point3::new(head_x[1] - inset, 0.0, top)),
            ],
        });
    }

    fn boxed_head(&mut self, category: ToolCategory) {
        let hammer = category == ToolCategory::Hammer;
        let (hl, hr) = if hammer {
            (self.range(0.20, 0.30), self.range(0.011, 0.015))
        } else {
            (self.range(0.14, 0.20), self.range(0.012, 0.015))
        };
        let half = if hammer {
            Vector3::new(
                self.range(0.012, 0.017),
                self.range(0.045, 0.065),
                self.range(0.012, 0.017),
            )
        } else {
            Vector3::new(
                self.range(0.02, 0.028),
                self.range(0.025, 0.035),
                self.range(0.02, 0.028),
            )
        };
        let hc = self.pick(&HANDLE_COLOURS);
        let head = if self.rng.random_bool(0.5) {
            hc
        } else {
            self.vary(STEEL)
        };
        let zc = half.z.max(hr);
        self.handle(hl, hr, zc, 0.0, hc);
        self.solid(
            Solid::new(Convex::Cuboid(half), at(half.x, 0.0, zc)),
            Affordance::Pound,
            head,
        );
        // A hammer strikes with one face (random side: the claw is the
        // back); a tenderizer with either.
        let face = if self.rng.random_bool(0.5) {
            half.y
        } else {
            -half.y
        };
        let sym = if hammer {
            Symmetry::None
        } else {
            Symmetry::Swap12
        };
        self.pound_region(sym, [0.0, 2.0 * half.x], face, zc + half.z);
    }

    fn mallet(&mut self) {
        let (hl, hr) = (self.range(0.20, 0.28), self.range(0.011, 0.014));
        let (r, hh) = (self.range(0.025, 0.035), self.range(0.045, 0.06));
        let hc = self.pick(&HANDLE_COLOURS);
        let head = if self.rng.random_bool(0.5) {
            hc
        } else {
            self.pick(&HANDLE_COLOURS)
        };
        self.handle(hl, hr, r, 0.0, hc);
        let pose = Isometry3::from_parts(Translation3::new(r, 0.0, r), z_onto(&Vector3::y()));
        self.solid(
            Solid::new(
                Convex::Cylinder {
                    radius: r,
                    half_height: hh,
                },
                pose,
            ),
            Affordance::Pound,
            head,
        );
        // kp3/kp4 on the round head at 45 degrees from its top toward the
        // handle and away from it.
        let s = std::f64::consts::FRAC_1_SQRT_2 * r;
        self.regions.push(RegionSpec {
            affordance: Affordance::Pound,
            symmetry: Symmetry::Swap12,
            keypoints: [
                KeypointRule::At(Point3::new(r, -hh * 0.92, 2.0 * r)),
                KeypointRule::At(Point3::new(r, hh * 0.92, 2.0 * r)),
                KeypointRule::At(Point3::new(r - s, 0.0, r + s)),
                KeypointRule::At(Point3::new(r + s, 0.0, r + s)),
            ],
        });
    }

    fn tomato(&mut self) {
        let r = self.range(0.025, 0.04);
        let squash = self.range(0.8, 0.95);
        let color = self.vary([0.80, 0.15, 0.10]);
        let c = Point3::new(0.0, 0.0, r * squash);
        self.solid(
            Solid::new(
                Convex::Ellipsoid(Vector3::new(r, r, r * squash)),
                at(0.0, 0.0, c.z),
            ),
            Affordance::WrapGrasp,
            color,
        );
        let z = Vector3::z();
        // kp3 / kp4 at 60 degrees above / below the equator, facing the camera.
        let (up, side) = (0.866 * r * squash, 0.5 * r);
        self.regions.push(RegionSpec {
            affordance: Affordance::WrapGrasp,
            symmetry: Symmetry::Swap12,
            keypoints: [
                KeypointRule::Across {
                    center: c,
                    axis: z,
                    radius: r,
                    side: 1.0,
                },
                KeypointRule::Across {
                    center: c,
                    axis: z,
                    radius: r,
                    side: -1.0,
                },
                KeypointRule::Facing {
                    center: c + z * up,
                    axis: z,
                    radius: side,
                    side: 1.0,
                },
                KeypointRule::Facing {
                    center: c - z * up,
                    axis: z,
                    radius: side,
                    side: 1.0,
                },
            ],
        });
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
                    ToolCategory::Tomato => &[Affordance::WrapGrasp],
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
