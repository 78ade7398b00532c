//! The tool catalogue: one builder per UMD category, with size ranges of
//! real tools and the keypoint conventions per affordance of
//! `affkp_core::Keypoints`.

use affkp_core::{Affordance, Symmetry};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};

use crate::shape::{Convex, Solid};
use crate::tool::{KeypointRule, Part, RegionSpec, Tool, ToolCategory};

mod vessels;

impl Tool {
    /// Builds a random tool of `category`; sizes and colours come from `rng`.
    pub fn random(category: ToolCategory, rng: &mut impl Rng) -> Tool {
        let (parts, regions) = build(category, rng);
        Tool {
            category,
            parts,
            regions,
        }
    }
}

/// The parts and regions of a random tool of `category`.
pub(crate) fn build(category: ToolCategory, rng: &mut impl Rng) -> (Vec<Part>, Vec<RegionSpec>) {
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
        ToolCategory::Sausage => b.sausage(),
    }
    (b.parts, b.regions)
}

/// The share of a blade's width that is its edge's bevel.
const BEVEL_SHARE: f64 = 0.3;
/// A blade's bevel's colour relative to its flat's (darker: the flat's
/// shaded steel is near white, where a brighter bevel would saturate).
/// The colours are linear RGB: at 0.15 the bevel (at most 0.14 in any
/// channel) is darker than every table (the darkest, dark wood, has a
/// luminance of 0.32, times at least 0.85 for the table's brightness and
/// 0.86 in its grain's dark stripes: 0.24), so the edge's side shows
/// against any table. At 0.5 it had the gray table's colour (0.35 linear)
/// and vanished on one table in four; at 0.75 it was too faint to learn.
const BEVEL_SHADE: f32 = 0.15;
/// The share of a blade's length, at its tip, where the edge has curved up
/// to the spine: the bevel stops there and only the spine side runs on to
/// the tip, as on a chef's knife. The blade's outline is then asymmetric,
/// a cue that survives downsampling.
const TIP_SHARE: f64 = 0.25;
/// A hammer's claw (the back half of its head) is this share of the
/// striking half's thickness along the handle.
const CLAW_SHARE: f64 = 0.55;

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
    /// its grasp region (grasp keypoints: kp1 free end, kp2 junction, kp3/kp4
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
        // Which long side is the edge is random (a mirror), and the image
        // shows it: the edge side is a ground bevel, a strip of the blade's
        // width that is half as thick and darker than the flat of the
        // blade, and it stops short of the tip, where the edge curves up to
        // the spine (so only the spine side reaches the tip). (A symmetric
        // cuboid made the edge side invisible, and the cut keypoints
        // kp1 / kp2 unlearnable.)
        let edge: f64 = if self.rng.random_bool(0.5) { 1.0 } else { -1.0 };
        self.handle(hl, hr, hr, 0.0, hc);
        let strip = BEVEL_SHARE * bw;
        self.solid(
            Solid::new(
                Convex::Cuboid(Vector3::new(bl / 2.0, (bw - strip) / 2.0, bt / 2.0)),
                at(bl / 2.0, -edge * strip / 2.0, bt / 2.0),
            ),
            Affordance::Cut,
            steel,
        );
        let bevel_len = (1.0 - TIP_SHARE) * bl;
        self.solid(
            Solid::new(
                Convex::Cuboid(Vector3::new(bevel_len / 2.0, strip / 2.0, bt / 4.0)),
                at(bevel_len / 2.0, edge * (bw - strip) / 2.0, bt / 4.0),
            ),
            Affordance::Cut,
            steel.map(|v| v * BEVEL_SHADE),
        );
        // The design's cut keypoints: kp1 on the spine, kp2 on the edge opposite it (the
        // contact point), kp3 the blade's end at the handle, kp4 its tip; all
        // at the height of the blade's top face.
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

    /// Scoop and contain keypoints: kp1, kp2 the ends of the long rim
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

    /// Pound keypoints: kp1 on the back of the head, kp2 the striking face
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
        // A hammer strikes with one face (random side) and the back half of
        // its head is the claw, thinner along the handle, so the image shows
        // which face strikes; a tenderizer strikes with either face of a
        // plain block.
        let face = if self.rng.random_bool(0.5) {
            half.y
        } else {
            -half.y
        };
        let zc = half.z.max(hr);
        self.handle(hl, hr, zc, 0.0, hc);
        if hammer {
            let quarter = half.y / 2.0;
            let side = face.signum();
            self.solid(
                Solid::new(
                    Convex::Cuboid(Vector3::new(half.x, quarter, half.z)),
                    at(half.x, side * quarter, zc),
                ),
                Affordance::Pound,
                head,
            );
            self.solid(
                Solid::new(
                    Convex::Cuboid(Vector3::new(CLAW_SHARE * half.x, quarter, half.z)),
                    at(half.x, -side * quarter, zc),
                ),
                Affordance::Pound,
                head,
            );
        } else {
            self.solid(
                Solid::new(Convex::Cuboid(half), at(half.x, 0.0, zc)),
                Affordance::Pound,
                head,
            );
        }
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
}
