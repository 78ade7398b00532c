//! Analytic solids and ray intersection: the geometry of the synthetic tools.
//!
//! Every solid is convex (ellipsoid, capped cylinder, box, capsule), may be
//! clipped by a half-space `z <= z_max` of its own frame, and a part may
//! subtract a second convex solid from the first (constructive solid
//! geometry), which makes the open shells of cups, bowls and spoons. A ray
//! meets a convex solid in one interval; the first hit of a difference
//! `A \ B` is A's entry unless it lies inside B, in which case it is B's exit
//! (the inside wall), as in any CSG ray tracer (Roth 1982, "Ray casting for
//! modeling solids").

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

/// A convex primitive in its own frame, centred on the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Convex {
    /// An axis-aligned ellipsoid with these semi-axes (metres).
    Ellipsoid(Vector3<f64>),
    /// A capped cylinder along z: radius and half height (metres).
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half the height, metres.
        half_height: f64,
    },
    /// An axis-aligned box with these half extents (metres).
    Cuboid(Vector3<f64>),
    /// A capsule: the segment from `(0,0,-half_length)` to
    /// `(0,0,half_length)` swept by a ball of `radius`.
    Capsule {
        /// Radius, metres.
        radius: f64,
        /// Half the length of the axis segment, metres.
        half_length: f64,
    },
}

/// Where a ray enters and leaves a convex solid: `t` along the ray and the
/// outward normal there (local frame).
#[derive(Clone, Copy, Debug)]
struct Interval {
    t0: f64,
    n0: Vector3<f64>,
    t1: f64,
    n1: Vector3<f64>,
}

impl Interval {
    const ALL: Interval = Interval {
        t0: f64::NEG_INFINITY,
        n0: Vector3::new(0.0, 0.0, 0.0),
        t1: f64::INFINITY,
        n1: Vector3::new(0.0, 0.0, 0.0),
    };

    fn intersect(self, o: Interval) -> Option<Interval> {
        let (t0, n0) = if o.t0 > self.t0 {
            (o.t0, o.n0)
        } else {
            (self.t0, self.n0)
        };
        let (t1, n1) = if o.t1 < self.t1 {
            (o.t1, o.n1)
        } else {
            (self.t1, self.n1)
        };
        (t0 <= t1).then_some(Interval { t0, n0, t1, n1 })
    }

    fn hull(self, o: Interval) -> Interval {
        let (t0, n0) = if o.t0 < self.t0 {
            (o.t0, o.n0)
        } else {
            (self.t0, self.n0)
        };
        let (t1, n1) = if o.t1 > self.t1 {
            (o.t1, o.n1)
        } else {
            (self.t1, self.n1)
        };
        Interval { t0, n0, t1, n1 }
    }
}

/// Roots of `a t^2 + 2 b t + c = 0`, smaller first.
fn quadratic(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a <= 0.0 {
        return None;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    Some(((-b - s) / a, (-b + s) / a))
}

fn sphere(o: &Vector3<f64>, d: &Vector3<f64>, c: &Vector3<f64>, r: f64) -> Option<Interval> {
    let oc = o - c;
    let (t0, t1) = quadratic(d.dot(d), oc.dot(d), oc.dot(&oc) - r * r)?;
    Some(Interval {
        t0,
        n0: (oc + d * t0) / r,
        t1,
        n1: (oc + d * t1) / r,
    })
}

/// The slab `lo <= o[axis] + t d[axis] <= hi`.
fn slab(o: f64, d: f64, lo: f64, hi: f64, axis: usize) -> Option<Interval> {
    let mut n = Vector3::zeros();
    if d == 0.0 {
        return (o >= lo && o <= hi).then_some(Interval::ALL);
    }
    let (ta, tb) = ((lo - o) / d, (hi - o) / d);
    if ta < tb {
        n[axis] = -1.0;
        Some(Interval {
            t0: ta,
            n0: n,
            t1: tb,
            n1: -n,
        })
    } else {
        n[axis] = 1.0;
        Some(Interval {
            t0: tb,
            n0: n,
            t1: ta,
            n1: -n,
        })
    }
}

/// The infinite cylinder `x^2 + y^2 <= r^2`.
fn tube(o: &Vector3<f64>, d: &Vector3<f64>, r: f64) -> Option<Interval> {
    let a = d.x * d.x + d.y * d.y;
    let c = o.x * o.x + o.y * o.y - r * r;
    if a < 1e-300 {
        return (c <= 0.0).then_some(Interval::ALL);
    }
    let (t0, t1) = quadratic(a, o.x * d.x + o.y * d.y, c)?;
    let n = |t: f64| Vector3::new(o.x + d.x * t, o.y + d.y * t, 0.0) / r;
    Some(Interval {
        t0,
        n0: n(t0),
        t1,
        n1: n(t1),
    })
}

impl Convex {
    fn interval(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Interval> {
        match *self {
            Convex::Ellipsoid(r) => {
                let (os, ds) = (o.component_div(&r), d.component_div(&r));
                let (t0, t1) = quadratic(ds.dot(&ds), os.dot(&ds), os.dot(&os) - 1.0)?;
                // Gradient of |p / r|^2 is 2 p / r^2.
                let n = |t: f64| (o + d * t).component_div(&r.component_mul(&r)).normalize();
                Some(Interval {
                    t0,
                    n0: n(t0),
                    t1,
                    n1: n(t1),
                })
            }
            Convex::Cylinder {
                radius,
                half_height,
            } => tube(o, d, radius)?.intersect(slab(o.z, d.z, -half_height, half_height, 2)?),
            Convex::Cuboid(h) => slab(o.x, d.x, -h.x, h.x, 0)?
                .intersect(slab(o.y, d.y, -h.y, h.y, 1)?)?
                .intersect(slab(o.z, d.z, -h.z, h.z, 2)?),
            Convex::Capsule {
                radius,
                half_length,
            } => {
                // A capsule is convex, so its interval is the hull of the
                // intervals of its three pieces.
                let body = tube(o, d, radius)
                    .and_then(|i| i.intersect(slab(o.z, d.z, -half_length, half_length, 2)?));
                let a = sphere(o, d, &Vector3::new(0.0, 0.0, -half_length), radius);
                let b = sphere(o, d, &Vector3::new(0.0, 0.0, half_length), radius);
                [body, a, b].into_iter().flatten().reduce(Interval::hull)
            }
        }
    }

    /// Radius of a ball about the origin that holds the solid.
    fn bounding_radius(&self) -> f64 {
        match *self {
            Convex::Ellipsoid(r) => r.max(),
            Convex::Cylinder {
                radius,
                half_height,
            } => radius.hypot(half_height),
            Convex::Cuboid(h) => h.norm(),
            Convex::Capsule {
                radius,
                half_length,
            } => radius + half_length,
        }
    }
}

/// A convex primitive placed by a pose, optionally clipped to `z <= z_max`
/// of its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solid {
    /// The primitive.
    pub shape: Convex,
    /// Keep only the part with local `z <= z_max` (an open rim).
    pub z_max: Option<f64>,
    /// Pose of the primitive's frame in its parent frame.
    pub pose: Isometry3<f64>,
}

impl Solid {
    /// A solid at `pose`, not clipped.
    pub fn new(shape: Convex, pose: Isometry3<f64>) -> Self {
        Solid {
            shape,
            z_max: None,
            pose,
        }
    }

    /// The same solid clipped to local `z <= z_max`.
    pub fn clipped(mut self, z_max: f64) -> Self {
        self.z_max = Some(z_max);
        self
    }

    /// The solid moved by `t` (its pose becomes `t * pose`).
    pub fn transformed(&self, t: &Isometry3<f64>) -> Self {
        Solid {
            pose: t * self.pose,
            ..*self
        }
    }
}

/// A solid prepared for many rays: the inverse pose as a matrix.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PreparedSolid {
    shape: Convex,
    z_max: Option<f64>,
    /// local <- parent rotation.
    rot_inv: Matrix3<f64>,
    /// parent <- local rotation (for normals).
    rot: Matrix3<f64>,
    /// The parent origin in local coordinates.
    origin_local: Vector3<f64>,
    trans: Vector3<f64>,
    /// Bounding ball in the parent frame.
    pub(crate) center: Point3<f64>,
    pub(crate) radius: f64,
}

impl PreparedSolid {
    pub(crate) fn new(s: &Solid) -> Self {
        let rot = *s.pose.rotation.to_rotation_matrix().matrix();
        let rot_inv = rot.transpose();
        let trans = s.pose.translation.vector;
        PreparedSolid {
            shape: s.shape,
            z_max: s.z_max,
            rot_inv,
            rot,
            origin_local: -(rot_inv * trans),
            trans,
            center: Point3::from(trans),
            radius: s.shape.bounding_radius(),
        }
    }

    /// The interval of a ray from `o` (parent frame) along `d`.
    fn interval(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Interval> {
        let ol = if *o == Vector3::zeros() {
            self.origin_local
        } else {
            self.rot_inv * (o - self.trans)
        };
        let dl = self.rot_inv * d;
        let mut i = self.shape.interval(&ol, &dl)?;
        if let Some(z) = self.z_max {
            let clip = if dl.z == 0.0 {
                (ol.z <= z).then_some(Interval::ALL)?
            } else {
                let t = (z - ol.z) / dl.z;
                let n = Vector3::new(0.0, 0.0, 1.0);
                if dl.z > 0.0 {
                    Interval {
                        t0: f64::NEG_INFINITY,
                        n0: -n,
                        t1: t,
                        n1: n,
                    }
                } else {
                    Interval {
                        t0: t,
                        n0: n,
                        t1: f64::INFINITY,
                        n1: -n,
                    }
                }
            };
            i = i.intersect(clip)?;
        }
        Some(Interval {
            n0: self.rot * i.n0,
            n1: self.rot * i.n1,
            ..i
        })
    }

    /// Whether the ray's line passes within the bounding ball.
    pub(crate) fn may_hit(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> bool {
        let oc = self.center.coords - o;
        let cross = oc.cross(d);
        cross.norm_squared() <= self.radius * self.radius * d.norm_squared()
    }
}

/// A ray's first hit on a part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter: the hit point is `o + t d`.
    pub t: f64,
    /// Unit outward normal of the surface at the hit (parent frame).
    pub normal: Vector3<f64>,
    /// Whether the hit is on the subtracted solid's wall (inside a shell).
    pub inner: bool,
}

/// `outer \ inner`: the first hit at `t >= t_min`.
pub(crate) fn first_hit(
    outer: &PreparedSolid,
    inner: Option<&PreparedSolid>,
    o: &Vector3<f64>,
    d: &Vector3<f64>,
    t_min: f64,
) -> Option<Hit> {
    let a = outer.interval(o, d)?;
    if a.t1 < t_min {
        return None;
    }
    let b = inner.and_then(|s| s.interval(o, d));
    let outer_hit = |t: f64, n: Vector3<f64>| Hit {
        t,
        normal: n.normalize(),
        inner: false,
    };
    // The ray starts inside the outer solid only for degenerate set-ups;
    // then the first surface met is its exit.
    let (ta, na) = if a.t0 >= t_min {
        (a.t0, a.n0)
    } else {
        (a.t1, a.n1)
    };
    match b {
        Some(b) if ta >= b.t0 && ta <= b.t1 => {
            if b.t1 < a.t1 && b.t1 >= t_min {
                Some(Hit {
                    t: b.t1,
                    normal: (-b.n1).normalize(),
                    inner: true,
                })
            } else {
                None
            }
        }
        _ => Some(outer_hit(ta, na)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;
    use proptest::prelude::*;

    fn prep(shape: Convex, at: [f64; 3]) -> PreparedSolid {
        PreparedSolid::new(&Solid::new(
            shape,
            Isometry3::from_parts(Translation3::new(at[0], at[1], at[2]), Default::default()),
        ))
    }

    const Z: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

    #[test]
    fn hits_by_hand() {
        let o = Vector3::zeros();
        // Sphere of radius 0.1 at z = 1: entry at 0.9, normal -z.
        let s = prep(
            Convex::Ellipsoid(Vector3::new(0.1, 0.1, 0.1)),
            [0.0, 0.0, 1.0],
        );
        let h = first_hit(&s, None, &o, &Z, 0.0).unwrap();
        assert!((h.t - 0.9).abs() < 1e-12);
        assert!((h.normal - (-Z)).norm() < 1e-12);
        // Box half 0.05 at z = 1: entry at 0.95.
        let b = prep(
            Convex::Cuboid(Vector3::new(0.05, 0.05, 0.05)),
            [0.0, 0.0, 1.0],
        );
        assert!((first_hit(&b, None, &o, &Z, 0.0).unwrap().t - 0.95).abs() < 1e-12);
        // A ray beside the box misses it.
        let side = Vector3::new(0.06, 0.0, 1.0);
        assert!(first_hit(&b, None, &o, &side, 0.0).is_none());
        // Cylinder along z, half height 0.2, at z = 1: the cap at 0.8.
        let c = prep(
            Convex::Cylinder {
                radius: 0.05,
                half_height: 0.2,
            },
            [0.0, 0.0, 1.0],
        );
        assert!((first_hit(&c, None, &o, &Z, 0.0).unwrap().t - 0.8).abs() < 1e-12);
        // Capsule along z, half length 0.1, radius 0.02 at z = 1: 0.88.
        let k = prep(
            Convex::Capsule {
                radius: 0.02,
                half_length: 0.1,
            },
            [0.0, 0.0, 1.0],
        );
        assert!((first_hit(&k, None, &o, &Z, 0.0).unwrap().t - 0.88).abs() < 1e-12);
    }

    #[test]
    fn shell_shows_its_inside() {
        // A cup seen from above: outer cylinder radius 0.05 from z=0.9..1.1
        // in camera z, minus the inner radius 0.045 open toward the camera.
        let o = Vector3::zeros();
        let outer = prep(
            Convex::Cylinder {
                radius: 0.05,
                half_height: 0.1,
            },
            [0.0, 0.0, 1.0],
        );
        let inner = prep(
            Convex::Cylinder {
                radius: 0.045,
                half_height: 0.1,
            },
            [0.0, 0.0, 0.99],
        );
        // Down the middle: through the opening onto the bottom at z = 1.09.
        let h = first_hit(&outer, Some(&inner), &o, &Z, 0.0).unwrap();
        assert!(h.inner);
        assert!((h.t - 1.09).abs() < 1e-12);
        assert!(
            (h.normal - (-Z)).norm() < 1e-12,
            "the bottom faces the camera"
        );
        // On the wall's rim: the outer solid's entry.
        let rim = Vector3::new(0.0475 / 0.9, 0.0, 1.0);
        let h = first_hit(&outer, Some(&inner), &o, &rim, 0.0).unwrap();
        assert!(!h.inner);
        assert!((h.t - 0.9).abs() < 1e-12);
    }

    #[test]
    fn clipping_opens_a_bowl() {
        // Sphere radius 0.1 at z=1, its local z turned toward the camera and
        // clipped to local z <= 0: the near half is cut away, so a ray down
        // the axis meets the clip plane at t = 1, facing the camera.
        let o = Vector3::zeros();
        let turn =
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let s = PreparedSolid::new(
            &Solid::new(
                Convex::Ellipsoid(Vector3::new(0.1, 0.1, 0.1)),
                Isometry3::from_parts(Translation3::new(0.0, 0.0, 1.0), turn),
            )
            .clipped(0.0),
        );
        let h = first_hit(&s, None, &o, &Z, 0.0).unwrap();
        assert!((h.t - 1.0).abs() < 1e-12);
        assert!((h.normal - (-Z)).norm() < 1e-12);
        // Off axis by 0.05 at the plane: still the plane.
        let d = Vector3::new(0.05, 0.0, 1.0);
        assert!((first_hit(&s, None, &o, &d, 0.0).unwrap().t - 1.0).abs() < 1e-12);
        // Without the clip the sphere's near cap is hit first.
        let full = PreparedSolid::new(&Solid::new(
            Convex::Ellipsoid(Vector3::new(0.1, 0.1, 0.1)),
            Isometry3::translation(0.0, 0.0, 1.0),
        ));
        assert!((first_hit(&full, None, &o, &Z, 0.0).unwrap().t - 0.9).abs() < 1e-12);
    }

    /// Whether a parent-frame point lies in the clipped solid (up to `eps`).
    fn contains(s: &Solid, p: &Point3<f64>, eps: f64) -> bool {
        let q = s.pose.inverse() * p;
        if s.z_max.is_some_and(|z| q.z > z + eps) {
            return false;
        }
        match s.shape {
            Convex::Ellipsoid(r) => q.coords.component_div(&r).norm() <= 1.0 + eps / r.min(),
            Convex::Cylinder {
                radius,
                half_height,
            } => q.x.hypot(q.y) <= radius + eps && q.z.abs() <= half_height + eps,
            Convex::Cuboid(h) => (0..3).all(|a| q[a].abs() <= h[a] + eps),
            Convex::Capsule {
                radius,
                half_length,
            } => {
                let z = q.z.clamp(-half_length, half_length);
                (q - Point3::new(0.0, 0.0, z)).norm() <= radius + eps
            }
        }
    }

    fn shape_strategy() -> impl Strategy<Value = Convex> {
        let len = 0.02f64..0.1;
        prop_oneof![
            (len.clone(), len.clone(), len.clone())
                .prop_map(|(a, b, c)| Convex::Ellipsoid(Vector3::new(a, b, c))),
            (len.clone(), len.clone()).prop_map(|(radius, half_height)| Convex::Cylinder {
                radius,
                half_height
            }),
            (len.clone(), len.clone(), len.clone())
                .prop_map(|(a, b, c)| Convex::Cuboid(Vector3::new(a, b, c))),
            (len.clone(), len).prop_map(|(radius, half_length)| Convex::Capsule {
                radius,
                half_length
            }),
        ]
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(96))]

        /// The analytic first hit of a shell `outer \ inner` (optionally
        /// clipped) against a brute-force march along the ray.
        #[test]
        fn first_hit_matches_ray_marching(
            outer in shape_strategy(),
            shrink in 0.5f64..0.95,
            hollow in proptest::bool::weighted(0.7),
            clip in proptest::option::weighted(0.7, -0.8f64..0.8),
            axis in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
            angle in 0.0f64..std::f64::consts::PI,
            at in (-0.05f64..0.05, -0.05f64..0.05, 0.6f64..0.9),
            aim in (-0.04f64..0.04, -0.04f64..0.04),
        ) {
            let rot = nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(axis.0, axis.1, axis.2).normalize() * angle);
            let pose = Isometry3::from_parts(Translation3::new(at.0, at.1, at.2), rot);
            let half_z = match outer {
                Convex::Ellipsoid(r) | Convex::Cuboid(r) => r.z,
                Convex::Cylinder { half_height, .. } => half_height,
                Convex::Capsule { radius, half_length } => radius + half_length,
            };
            let mut a = Solid::new(outer, pose);
            a.z_max = clip.map(|f| f * half_z);
            let inner_shape = match outer {
                Convex::Ellipsoid(r) => Convex::Ellipsoid(r * shrink),
                Convex::Cylinder { radius, half_height } => Convex::Cylinder { radius: radius * shrink, half_height: half_height * shrink },
                Convex::Cuboid(h) => Convex::Cuboid(h * shrink),
                Convex::Capsule { radius, half_length } => Convex::Capsule { radius: radius * shrink, half_length },
            };
            let b = hollow.then(|| Solid::new(inner_shape, pose));
            let (pa, pb) = (PreparedSolid::new(&a), b.as_ref().map(PreparedSolid::new));
            // Aim near the solid's centre.
            let d = Vector3::new((at.0 + aim.0) / at.2, (at.1 + aim.1) / at.2, 1.0);
            let o = Vector3::zeros();
            let inside = |t: f64, eps: f64| {
                let p = Point3::from(d * t);
                contains(&a, &p, eps) && !b.as_ref().is_some_and(|b| contains(b, &p, -eps))
            };
            let step = 1e-4;
            let marched = (0..12_000).map(|k| 0.3 + k as f64 * step).find(|&t| inside(t, 0.0));
            let hit = first_hit(&pa, pb.as_ref(), &o, &d, 1e-3);
            if let Some(t) = marched {
                let h = hit.expect("the march found the solid, the caster must too");
                prop_assert!(h.t <= t + 1e-9, "analytic {} after marched {}", h.t, t);
            }
            if let Some(h) = hit {
                prop_assert!(inside(h.t, 1e-7), "the hit point lies on the solid");
                if let Some(t) = marched {
                    prop_assert!(h.t >= t - step - 1e-9, "analytic {} well before marched {}", h.t, t);
                }
                prop_assert!((h.normal.norm() - 1.0).abs() < 1e-9);
                prop_assert!(h.normal.dot(&d) <= 1e-9, "the normal faces the ray");
            }
        }
    }
}
