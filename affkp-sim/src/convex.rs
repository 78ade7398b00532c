//! From affkp-data's procedural parts (convex solids, clipped solids and
//! shells `outer \ inner`) to convex pieces that a physics engine collides
//! and the picture draws.
//!
//! A convex solid becomes its own primitive (box, capsule, cylinder, ball)
//! or, for an ellipsoid, the convex hull of points on its surface. A shell
//! is cut into convex pieces: a cylindrical cup into its bottom disc and
//! [`WALL_SECTORS`] wall segments; an ellipsoidal bowl or spoon into
//! [`WALL_SECTORS`] x [`SHELL_BANDS`] patches, each the hull of points on the
//! outer and the inner surface over the patch (a piecewise-linear
//! approximation of the curved wall, as V-HACD would give). A shell of any
//! other pair of solids keeps only its outer solid (a documented
//! approximation; the catalogue has none).

use affkp_data::{Convex, Part, Solid};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// Number of sectors around a shell's axis.
pub const WALL_SECTORS: usize = 16;

/// Number of latitude bands of an ellipsoidal shell.
pub const SHELL_BANDS: usize = 4;

/// One convex piece of an object, in the object's frame (metres).
#[derive(Clone, Debug, PartialEq)]
pub enum ConvexPiece {
    /// A box with these half extents at `pose`.
    Cuboid {
        /// Half extents.
        half: Vector3<f64>,
        /// Pose in the object frame.
        pose: Isometry3<f64>,
    },
    /// A capsule along the local z axis of `pose`.
    Capsule {
        /// Radius.
        radius: f64,
        /// Half the length of its axis segment.
        half_length: f64,
        /// Pose in the object frame.
        pose: Isometry3<f64>,
    },
    /// A cylinder along the local z axis of `pose`.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Half its height.
        half_height: f64,
        /// Pose in the object frame.
        pose: Isometry3<f64>,
    },
    /// A ball.
    Ball {
        /// Radius.
        radius: f64,
        /// Centre in the object frame.
        center: Point3<f64>,
    },
    /// The convex hull of points (object frame).
    Hull(Vec<Point3<f64>>),
}

impl ConvexPiece {
    /// Points on the piece's surface (object frame), enough to draw its
    /// outline: the hull of their projection is the projection of the piece.
    pub fn outline_points(&self) -> Vec<Point3<f64>> {
        let ring = |pose: &Isometry3<f64>, r: f64, z: f64, out: &mut Vec<Point3<f64>>| {
            for k in 0..WALL_SECTORS {
                let a = k as f64 * std::f64::consts::TAU / WALL_SECTORS as f64;
                out.push(pose * Point3::new(r * a.cos(), r * a.sin(), z));
            }
        };
        match self {
            ConvexPiece::Cuboid { half, pose } => (0..8)
                .map(|c| {
                    let s = |bit: usize| if c & bit == 0 { -1.0 } else { 1.0 };
                    pose * Point3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z)
                })
                .collect(),
            ConvexPiece::Cylinder {
                radius,
                half_height,
                pose,
            } => {
                let mut out = Vec::new();
                ring(pose, *radius, -half_height, &mut out);
                ring(pose, *radius, *half_height, &mut out);
                out
            }
            ConvexPiece::Capsule {
                radius,
                half_length,
                pose,
            } => {
                let mut out = Vec::new();
                for end in [-1.0, 1.0] {
                    let c = pose * Point3::new(0.0, 0.0, end * half_length);
                    out.extend(sphere_points(&c, *radius));
                }
                out
            }
            ConvexPiece::Ball { radius, center } => sphere_points(center, *radius),
            ConvexPiece::Hull(points) => points.clone(),
        }
    }

    /// The piece moved by `t` (object frame to another frame).
    pub fn transformed(&self, t: &Isometry3<f64>) -> ConvexPiece {
        match self {
            ConvexPiece::Cuboid { half, pose } => ConvexPiece::Cuboid {
                half: *half,
                pose: t * pose,
            },
            ConvexPiece::Capsule {
                radius,
                half_length,
                pose,
            } => ConvexPiece::Capsule {
                radius: *radius,
                half_length: *half_length,
                pose: t * pose,
            },
            ConvexPiece::Cylinder {
                radius,
                half_height,
                pose,
            } => ConvexPiece::Cylinder {
                radius: *radius,
                half_height: *half_height,
                pose: t * pose,
            },
            ConvexPiece::Ball { radius, center } => ConvexPiece::Ball {
                radius: *radius,
                center: t * center,
            },
            ConvexPiece::Hull(p) => ConvexPiece::Hull(p.iter().map(|q| t * q).collect()),
        }
    }

    /// Whether every number of the piece is finite and its sizes positive.
    pub fn is_valid(&self) -> bool {
        let pose_ok = |p: &Isometry3<f64>| {
            p.translation.vector.iter().all(|v| v.is_finite())
                && p.rotation.coords.iter().all(|v| v.is_finite())
        };
        let pos = |v: f64| v.is_finite() && v > 0.0;
        match self {
            ConvexPiece::Cuboid { half, pose } => half.iter().all(|&v| pos(v)) && pose_ok(pose),
            ConvexPiece::Capsule {
                radius,
                half_length,
                pose,
            } => pos(*radius) && half_length.is_finite() && *half_length >= 0.0 && pose_ok(pose),
            ConvexPiece::Cylinder {
                radius,
                half_height,
                pose,
            } => pos(*radius) && pos(*half_height) && pose_ok(pose),
            ConvexPiece::Ball { radius, center } => {
                pos(*radius) && center.iter().all(|v| v.is_finite())
            }
            ConvexPiece::Hull(p) => {
                p.len() >= 4 && p.iter().all(|q| q.iter().all(|v| v.is_finite()))
            }
        }
    }
}

/// Points on a sphere (a few latitudes and longitudes).
fn sphere_points(c: &Point3<f64>, r: f64) -> Vec<Point3<f64>> {
    let mut out = vec![c + Vector3::z() * r, c - Vector3::z() * r];
    for band in 1..6 {
        let phi = band as f64 * std::f64::consts::PI / 6.0;
        for k in 0..WALL_SECTORS {
            let a = k as f64 * std::f64::consts::TAU / WALL_SECTORS as f64;
            out.push(c + Vector3::new(phi.sin() * a.cos(), phi.sin() * a.sin(), phi.cos()) * r);
        }
    }
    out
}

/// A point on an ellipsoid with semi-axes `r` at polar angle `phi` (from +z)
/// and azimuth `theta`, in its own frame.
fn on_ellipsoid(r: &Vector3<f64>, phi: f64, theta: f64) -> Point3<f64> {
    Point3::new(
        r.x * phi.sin() * theta.cos(),
        r.y * phi.sin() * theta.sin(),
        r.z * phi.cos(),
    )
}

/// The smallest polar angle an ellipsoid of z semi-axis `c` keeps when
/// clipped to `z <= z_max`.
fn polar_start(z_max: Option<f64>, c: f64) -> f64 {
    z_max.map_or(0.0, |z| (z / c).clamp(-1.0, 1.0).acos())
}

fn convex_solid(s: &Solid) -> Vec<ConvexPiece> {
    let clipped = s.z_max.is_some();
    let piece = match s.shape {
        Convex::Cuboid(half) if !clipped => ConvexPiece::Cuboid { half, pose: s.pose },
        Convex::Capsule {
            radius,
            half_length,
        } if !clipped => ConvexPiece::Capsule {
            radius,
            half_length,
            pose: s.pose,
        },
        Convex::Cylinder {
            radius,
            half_height,
        } if !clipped => ConvexPiece::Cylinder {
            radius,
            half_height,
            pose: s.pose,
        },
        Convex::Ellipsoid(r)
            if !clipped && (r.x - r.y).abs() < 1e-9 && (r.x - r.z).abs() < 1e-9 =>
        {
            ConvexPiece::Ball {
                radius: r.x,
                center: Point3::from(s.pose.translation.vector),
            }
        }
        _ => {
            // A clipped solid or an ellipsoid: the hull of its surface points
            // with those above the clip plane moved onto it.
            let local = ConvexPiece::from_local_samples(&s.shape);
            let z_max = s.z_max.unwrap_or(f64::INFINITY);
            ConvexPiece::Hull(
                local
                    .into_iter()
                    .map(|p| s.pose * Point3::new(p.x, p.y, p.z.min(z_max)))
                    .collect(),
            )
        }
    };
    vec![piece]
}

impl ConvexPiece {
    /// Surface samples of a primitive in its own frame.
    fn from_local_samples(shape: &Convex) -> Vec<Point3<f64>> {
        let mut out = Vec::new();
        let bands = 8;
        let mut push_rings = |f: &dyn Fn(f64, f64) -> Point3<f64>| {
            for b in 0..=bands {
                let phi = b as f64 * std::f64::consts::PI / bands as f64;
                for k in 0..WALL_SECTORS {
                    let th = k as f64 * std::f64::consts::TAU / WALL_SECTORS as f64;
                    out.push(f(phi, th));
                }
            }
        };
        match *shape {
            Convex::Ellipsoid(r) => push_rings(&|phi, th| on_ellipsoid(&r, phi, th)),
            Convex::Cuboid(h) => push_rings(&|phi, th| {
                Point3::new(
                    h.x * th.cos().signum(),
                    h.y * th.sin().signum(),
                    h.z * phi.cos().signum(),
                )
            }),
            Convex::Cylinder {
                radius,
                half_height,
            } => push_rings(&|phi, th| {
                Point3::new(
                    radius * th.cos(),
                    radius * th.sin(),
                    half_height * phi.cos().signum(),
                )
            }),
            Convex::Capsule {
                radius,
                half_length,
            } => push_rings(&|phi, th| {
                let p = on_ellipsoid(&Vector3::repeat(radius), phi, th);
                Point3::new(p.x, p.y, p.z + half_length * phi.cos().signum())
            }),
        }
        out
    }
}

/// The pieces of an ellipsoidal shell: patches between the outer and the
/// inner surface, the outer clipped to `z <= z_max` of its frame.
fn ellipsoid_shell(
    outer: &Solid,
    r_out: Vector3<f64>,
    inner: &Solid,
    r_in: Vector3<f64>,
) -> Vec<ConvexPiece> {
    let phi0 = polar_start(outer.z_max, r_out.z);
    let pi = std::f64::consts::PI;
    let mut out = Vec::new();
    for band in 0..SHELL_BANDS {
        let (pa, pb) = (
            phi0 + (pi - phi0) * band as f64 / SHELL_BANDS as f64,
            phi0 + (pi - phi0) * (band + 1) as f64 / SHELL_BANDS as f64,
        );
        for k in 0..WALL_SECTORS {
            let th = |j: f64| (k as f64 + j) * std::f64::consts::TAU / WALL_SECTORS as f64;
            let mut pts = Vec::with_capacity(18);
            for phi in [pa, (pa + pb) / 2.0, pb] {
                for j in [0.0, 0.5, 1.0] {
                    pts.push(outer.pose * on_ellipsoid(&r_out, phi, th(j)));
                    pts.push(inner.pose * on_ellipsoid(&r_in, phi, th(j)));
                }
            }
            out.push(ConvexPiece::Hull(pts));
        }
    }
    out
}

/// The pieces of a cylindrical shell with a coaxial cylindrical hollow:
/// bottom, top (when the hollow stops below the top) and wall segments.
fn cylinder_shell(
    outer: &Solid,
    (r, hh): (f64, f64),
    inner: &Solid,
    (ri, hhi): (f64, f64),
) -> Option<Vec<ConvexPiece>> {
    // The hollow in the outer frame.
    let rel = outer.pose.inverse() * inner.pose;
    let axis = rel.rotation * Vector3::z();
    let c = rel.translation.vector;
    if (axis - Vector3::z()).norm() > 1e-6 || c.xy().norm() > 1e-6 || ri >= r {
        return None;
    }
    let top = outer.z_max.map_or(hh, |z| z.min(hh));
    let (lo, hi) = ((c.z - hhi).max(-hh), (c.z + hhi).min(top));
    let mut out = Vec::new();
    let disc = |z0: f64, z1: f64| ConvexPiece::Cylinder {
        radius: r,
        half_height: (z1 - z0) / 2.0,
        pose: outer.pose * Isometry3::translation(0.0, 0.0, (z0 + z1) / 2.0),
    };
    if lo > -hh + 1e-9 {
        out.push(disc(-hh, lo));
    }
    if hi < top - 1e-9 {
        out.push(disc(hi, top));
    }
    if hi > lo {
        for k in 0..WALL_SECTORS {
            let mut pts = Vec::with_capacity(12);
            for j in [0.0, 0.5, 1.0] {
                let a = (k as f64 + j) * std::f64::consts::TAU / WALL_SECTORS as f64;
                for rad in [r, ri] {
                    for z in [lo, hi] {
                        pts.push(outer.pose * Point3::new(rad * a.cos(), rad * a.sin(), z));
                    }
                }
            }
            out.push(ConvexPiece::Hull(pts));
        }
    }
    Some(out)
}

/// The convex pieces of a part, in its tool's frame; degenerate pieces
/// (non-finite or zero sizes) are dropped.
pub fn convex_pieces(part: &Part) -> Vec<ConvexPiece> {
    let pieces = match &part.inner {
        None => convex_solid(&part.outer),
        Some(inner) => match (part.outer.shape, inner.shape) {
            (Convex::Ellipsoid(a), Convex::Ellipsoid(b)) => {
                ellipsoid_shell(&part.outer, a, inner, b)
            }
            (
                Convex::Cylinder {
                    radius,
                    half_height,
                },
                Convex::Cylinder {
                    radius: ri,
                    half_height: hi,
                },
            ) => cylinder_shell(&part.outer, (radius, half_height), inner, (ri, hi))
                .unwrap_or_else(|| convex_solid(&part.outer)),
            _ => convex_solid(&part.outer),
        },
    };
    pieces.into_iter().filter(ConvexPiece::is_valid).collect()
}

/// The rotation taking a physics engine's y-axis cylinder onto z.
pub(crate) fn y_to_z() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use affkp_data::{Tool, ToolCategory};
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn every_category_has_pieces_inside_its_bounds() {
        let mut rng = StdRng::seed_from_u64(3);
        for cat in ToolCategory::ALL {
            let tool = Tool::random(cat, &mut rng);
            let [lo, hi] = tool.bounds();
            let pieces: Vec<_> = tool.parts.iter().flat_map(convex_pieces).collect();
            assert!(!pieces.is_empty(), "{cat}");
            for p in &pieces {
                for q in p.outline_points() {
                    for a in 0..3 {
                        assert!(
                            q[a] >= lo[a] - 0.02 && q[a] <= hi[a] + 0.02,
                            "{cat}: {q} outside"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_cup_is_a_bottom_and_a_wall() {
        let mut rng = StdRng::seed_from_u64(1);
        let cup = Tool::random(ToolCategory::Cup, &mut rng);
        let pieces = convex_pieces(&cup.parts[0]);
        assert_eq!(pieces.len(), 1 + WALL_SECTORS);
        assert!(matches!(pieces[0], ConvexPiece::Cylinder { .. }));
    }
}
