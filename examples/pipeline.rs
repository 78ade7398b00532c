//! The affkp pipeline on its embedded default scene.
//!
//! ```text
//! cargo run --release --example pipeline [-- OUT_DIR]
//! ```
//!
//! Renders a depth scene of simple shapes (a sphere, a box and an upright
//! cylinder on a table, seen by the UMD Kinect from 40 degrees above), writes it as `depth.png`,
//! `rgb.png` and `camera.json`, samples a 12,288-point cloud with normals
//! from the files just written, writes `cloud.ply`, and prints a summary
//! that compares the estimated normals with the analytic ones.

use std::path::PathBuf;
use std::time::Instant;

use affkp::nalgebra::{Matrix3, Point3, Vector3};
use affkp::{CameraIntrinsics, CloudConfig, DepthImage, PlyFormat, PointCloud, RgbImage};

/// A shape of the scene in the table frame (z up, table top at z = 0).
enum Shape {
    /// The table top.
    Table,
    Sphere {
        center: Vector3<f64>,
        radius: f64,
    },
    /// Axis-aligned box.
    Cuboid {
        min: Vector3<f64>,
        max: Vector3<f64>,
    },
    /// Upright cylinder standing on the table.
    Cylinder {
        x: f64,
        y: f64,
        radius: f64,
        height: f64,
    },
}

impl Shape {
    /// The nearest hit of the ray `o + t d` with `t > 0`: `t` and the outward normal.
    fn hit(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, Vector3<f64>)> {
        let hit = match self {
            Shape::Table => (d.z.abs() > 1e-12).then(|| (-o.z / d.z, Vector3::z())),
            Shape::Sphere { center, radius } => {
                let oc = o - center;
                let (a, b, c) = (d.dot(d), oc.dot(d), oc.dot(&oc) - radius * radius);
                let disc = b * b - a * c;
                (disc >= 0.0).then(|| {
                    let t = (-b - disc.sqrt()) / a;
                    (t, (o + d * t - center) / *radius)
                })
            }
            Shape::Cuboid { min, max } => {
                let (mut t0, mut t1, mut normal) =
                    (f64::NEG_INFINITY, f64::INFINITY, Vector3::zeros());
                for k in 0..3 {
                    let (a, b) = ((min[k] - o[k]) / d[k], (max[k] - o[k]) / d[k]);
                    let (near, far) = if a < b { (a, b) } else { (b, a) };
                    if near > t0 {
                        t0 = near;
                        normal = Vector3::zeros();
                        normal[k] = -d[k].signum();
                    }
                    t1 = t1.min(far);
                }
                (t0 <= t1).then_some((t0, normal))
            }
            Shape::Cylinder {
                x,
                y,
                radius,
                height,
            } => {
                let (ox, oy) = (o.x - x, o.y - y);
                let a = d.x * d.x + d.y * d.y;
                let b = ox * d.x + oy * d.y;
                let disc = b * b - a * (ox * ox + oy * oy - radius * radius);
                if disc < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                let p = o + d * t;
                if (0.0..=*height).contains(&p.z) {
                    Some((t, Vector3::new(p.x - x, p.y - y, 0.0) / *radius))
                } else {
                    // the top cap
                    let t = (height - o.z) / d.z;
                    let p = o + d * t;
                    ((p.x - x).hypot(p.y - y) <= *radius).then_some((t, Vector3::z()))
                }
            }
        };
        hit.filter(|(t, _)| *t > 0.0)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/pipeline".into()),
    );
    std::fs::create_dir_all(&out)?;
    let camera = CameraIntrinsics::umd_kinect();

    // The camera 0.95 m from the table centre, looking down at it from 40
    // degrees above: OpenCV axes (x right, y down, z forward) in the table frame.
    let eye = Vector3::new(
        0.0,
        -0.95 * 40f64.to_radians().cos(),
        0.95 * 40f64.to_radians().sin(),
    );
    let forward = (-eye).normalize();
    let right = forward.cross(&Vector3::z()).normalize();
    let down = forward.cross(&right);
    let table_r_camera = Matrix3::from_columns(&[right, down, forward]);

    let shapes: [(Shape, [u8; 3]); 4] = [
        (Shape::Table, [150, 120, 90]),
        (
            Shape::Sphere {
                center: Vector3::new(-0.14, -0.06, 0.04),
                radius: 0.04,
            },
            [200, 30, 30],
        ),
        (
            Shape::Cuboid {
                min: Vector3::new(0.06, -0.08, 0.0),
                max: Vector3::new(0.16, 0.02, 0.08),
            },
            [40, 90, 200],
        ),
        (
            Shape::Cylinder {
                x: -0.02,
                y: 0.12,
                radius: 0.045,
                height: 0.11,
            },
            [230, 230, 230],
        ),
    ];

    let t_render = Instant::now();
    let (w, h) = camera.size();
    let mut depth = vec![0u16; w * h];
    let mut rgb = vec![0u8; w * h * 3];
    let mut truth = vec![Vector3::zeros(); w * h];
    for v in 0..h {
        for u in 0..w {
            // The camera ray with unit depth, so the hit's t is its depth in metres.
            let r = Vector3::new(
                (u as f64 - camera.cx) / camera.fx,
                (v as f64 - camera.cy) / camera.fy,
                1.0,
            );
            let d = table_r_camera * r;
            let nearest = shapes
                .iter()
                .filter_map(|(s, c)| s.hit(&eye, &d).map(|(t, n)| (t, n, c)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((t, n, c)) = nearest.filter(|(t, _, _)| *t < 2.0) {
                let i = v * w + u;
                depth[i] = (t * 1000.0).round() as u16;
                let n = table_r_camera.transpose() * n; // normal in the camera frame
                truth[i] = n;
                let shade = 0.35 + 0.65 * (-n.dot(&r.normalize())).max(0.0);
                for k in 0..3 {
                    rgb[3 * i + k] = (f64::from(c[k]) * shade) as u8;
                }
            }
        }
    }
    let render_ms = t_render.elapsed().as_secs_f64() * 1e3;
    DepthImage::from_vec(w, h, depth)?.write_png(out.join("depth.png"))?;
    RgbImage::from_vec(w, h, rgb)?.write(out.join("rgb.png"))?;
    camera.write_json_file(out.join("camera.json"))?;

    // From here on, only the files: what a user with a real RGB-D frame does.
    let camera = CameraIntrinsics::from_json_file(out.join("camera.json"))?;
    let depth = DepthImage::read_png(out.join("depth.png"))?;
    let rgb = RgbImage::read(out.join("rgb.png"))?;
    let t_cloud = Instant::now();
    let cloud = PointCloud::from_depth(&depth, Some(&rgb), &camera, &CloudConfig::default())?;
    let cloud_ms = t_cloud.elapsed().as_secs_f64() * 1e3;
    cloud.write_ply(out.join("cloud.ply"), PlyFormat::BinaryLittleEndian)?;

    let normals = cloud.normals().unwrap_or_default();
    let mut errs: Vec<f64> = cloud
        .pixels()
        .unwrap_or_default()
        .iter()
        .zip(normals)
        .filter(|(_, n)| n.norm() > 0.5)
        .map(|(p, n)| {
            let t = truth[p[1] as usize * w + p[0] as usize];
            n.dot(&t).clamp(-1.0, 1.0).acos().to_degrees()
        })
        .collect();
    errs.sort_by(f64::total_cmp);
    let valid = depth
        .as_slice()
        .iter()
        .filter(|&&d| d > 0 && d <= 2000)
        .count();
    let centroid = cloud
        .points()
        .iter()
        .fold(Vector3::zeros(), |a, p| a + p.coords)
        / cloud.len() as f64;
    println!("affkp pipeline (embedded default scene: table, sphere, box, cylinder)");
    println!(
        "  camera          {}x{}, fx {} fy {}",
        camera.width, camera.height, camera.fx, camera.fy
    );
    println!("  rendered        {valid} valid depth pixels in {render_ms:.1} ms");
    println!(
        "  cloud           {} points with normals in {cloud_ms:.2} ms",
        cloud.len()
    );
    println!(
        "  table frame     camera at {:.3?} m, looking at the table centre",
        Point3::from(eye)
    );
    println!("  centroid        {:.3?} m", Point3::from(centroid));
    if !errs.is_empty() {
        let q = |f: f64| errs[((errs.len() - 1) as f64 * f) as usize];
        println!(
            "  normal error    median {:.2} deg, 90th percentile {:.2} deg ({} of {} points have a normal)",
            q(0.5),
            q(0.9),
            errs.len(),
            cloud.len()
        );
    }
    println!(
        "  wrote           {}",
        out.join("{depth.png, rgb.png, camera.json, cloud.ply}")
            .display()
    );
    Ok(())
}
