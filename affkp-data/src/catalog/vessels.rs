//! Tools that stand or roll: mug, cup, bowl (openings up), tomato and
//! sausage.

use affkp_core::{Affordance, Symmetry};
use nalgebra::{Point3, Vector3};
use rand::{Rng, RngExt};

use super::{BODY_COLOURS, Builder, at};
use crate::shape::{Convex, Solid};
use crate::tool::{KeypointRule, Part, RegionSpec};

/// The contain region of a round opening whose rim (radius `rr`, centre
/// `rim`, axis `z`) has no preferred diameter: kp1/kp2 across the line of
/// sight, kp3 on the far rim, kp4 on the near rim; both pairs may swap.
fn round_rim_contain(rim: Point3<f64>, z: Vector3<f64>, rr: f64) -> RegionSpec {
    let across = |side| KeypointRule::Across {
        center: rim,
        axis: z,
        radius: rr / affkp_core::ACROSS_FRACTION,
        side,
    };
    let facing = |side| KeypointRule::Facing {
        center: rim,
        axis: z,
        radius: rr,
        side,
    };
    RegionSpec {
        affordance: Affordance::Contain,
        symmetry: Symmetry::Both,
        keypoints: [across(1.0), across(-1.0), facing(-1.0), facing(1.0)],
    }
}

impl<R: Rng> Builder<'_, R> {
    pub(super) fn cup(&mut self, handle: bool) {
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
        self.regions.push(round_rim_contain(rim, z, rr));
        // The design's wrap-grasp keypoints: kp1, kp2 across the body at the grasp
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

    pub(super) fn bowl(&mut self) {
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
        self.regions.push(round_rim_contain(rim, z, rr));
    }

    pub(super) fn tomato(&mut self) {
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

    /// A sausage: a capsule along x lying on the table. Its wrap-grasp
    /// keypoints follow the cup's (the body's axis is x instead of z):
    /// kp1, kp2 across the body at its middle, kp3 on the +x end and kp4 on
    /// the -x end of the axis line, on the side facing the camera. The two
    /// ends look alike, so both pairs may swap.
    pub(super) fn sausage(&mut self) {
        let r = self.range(0.011, 0.016);
        let half = self.range(0.035, 0.055);
        let color = self.vary([0.62, 0.28, 0.20]);
        let c = Point3::new(0.0, 0.0, r);
        self.solid(
            Solid::new(
                Convex::Capsule {
                    radius: r,
                    half_length: half,
                },
                nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(0.0, 0.0, r),
                    super::z_onto(&Vector3::x()),
                ),
            ),
            Affordance::WrapGrasp,
            color,
        );
        let x = Vector3::x();
        let across = |side| KeypointRule::Across {
            center: c,
            axis: x,
            radius: r,
            side,
        };
        let end = |s: f64| KeypointRule::Facing {
            center: c + x * (s * half),
            axis: x,
            radius: r,
            side: 1.0,
        };
        self.regions.push(RegionSpec {
            affordance: Affordance::WrapGrasp,
            symmetry: Symmetry::Both,
            keypoints: [across(1.0), across(-1.0), end(1.0), end(-1.0)],
        });
    }
}
