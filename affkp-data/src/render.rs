//! Ray casting of a [`Scene`] into RGB, depth (with the sensor model of
//! [`DepthNoise`]), label and instance images, and the ground-truth regions.

use affkp_core::{Affordance, DepthImage, Keypoints, LabelImage, RgbImage};
use nalgebra::{Point3, Vector3};
use ndarray::{Array2, Array3};

use crate::noise::DepthNoise;
use crate::rng::{mix, splitmix64};
use crate::sample::{Sample, SampleRegion};
use crate::scene::Scene;
use crate::shape::{PreparedSolid, first_hit};

struct PreparedPart {
    outer: PreparedSolid,
    inner: Option<PreparedSolid>,
    label: u8,
    inner_label: u8,
    color: [f32; 3],
}

struct PreparedTool {
    parts: Vec<PreparedPart>,
    /// Pixel box `u0, v0, u1, v1` (inclusive) that holds the tool's image.
    bbox: [i64; 4],
}

fn prepare(scene: &Scene) -> Vec<PreparedTool> {
    let cam = &scene.camera;
    scene
        .tools
        .iter()
        .map(|placed| {
            let parts: Vec<PreparedPart> = placed
                .tool
                .parts
                .iter()
                .map(|p| PreparedPart {
                    outer: PreparedSolid::new(&p.outer.transformed(&placed.camera_from_tool)),
                    inner: p
                        .inner
                        .as_ref()
                        .map(|s| PreparedSolid::new(&s.transformed(&placed.camera_from_tool))),
                    label: p.label.id(),
                    inner_label: p.inner_label.id(),
                    color: p.color,
                })
                .collect();
            // The projection of a ball lies inside that of its bounding cube.
            let mut bbox = [i64::MAX, i64::MAX, i64::MIN, i64::MIN];
            for part in &parts {
                let (c, r) = (part.outer.center, part.outer.radius);
                for k in 0..8 {
                    let s = |bit: i32| if k & bit == 0 { -r } else { r };
                    let q = Point3::new(c.x + s(1), c.y + s(2), (c.z + s(4)).max(1e-3));
                    let (u, v) = (cam.fx * q.x / q.z + cam.cx, cam.fy * q.y / q.z + cam.cy);
                    bbox = [
                        bbox[0].min(u.floor() as i64),
                        bbox[1].min(v.floor() as i64),
                        bbox[2].max(u.ceil() as i64),
                        bbox[3].max(v.ceil() as i64),
                    ];
                }
            }
            PreparedTool { parts, bbox }
        })
        .collect()
}

struct ToolHit {
    t: f64,
    normal: Vector3<f64>,
    label: u8,
    color: [f32; 3],
}

fn cast_tool(tool: &PreparedTool, d: &Vector3<f64>, best: f64) -> Option<ToolHit> {
    let o = Vector3::zeros();
    let mut out: Option<ToolHit> = None;
    let mut best = best;
    for part in &tool.parts {
        if !part.outer.may_hit(&o, d) {
            continue;
        }
        if let Some(h) = first_hit(&part.outer, part.inner.as_ref(), &o, d, 1e-3)
            && h.t < best
        {
            best = h.t;
            out = Some(ToolHit {
                t: h.t,
                normal: h.normal,
                label: if h.inner {
                    part.inner_label
                } else {
                    part.label
                },
                color: part.color,
            });
        }
    }
    out
}

/// `acos(x)` for x in [0, 1], Abramowitz and Stegun 4.4.45 (error below
/// 6.7e-5 rad), a fraction of the cost of `f64::acos`.
fn fast_acos(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    (1.0 - x).sqrt() * (1.570_728_8 + x * (-0.212_114_4 + x * (0.074_261 - 0.018_729_3 * x)))
}

/// Fractional triangle wave in [0, 1].
fn tri(x: f64) -> f64 {
    (2.0 * (x - x.floor()) - 1.0).abs()
}

/// A uniform in [0, 1) from 16 bits of `bits`.
fn unit(bits: u64, k: u32) -> f64 {
    ((bits >> (16 * k)) & 0xffff) as f64 / 65536.0
}

impl Scene {
    /// Ray-casts the scene: RGB, depth with `noise` (per-pixel noise drawn
    /// from `seed`), label and instance images, and the ground-truth
    /// regions of the visible tools.
    pub fn render(&self, noise: &DepthNoise, seed: u64) -> Sample {
        render(self, noise, seed)
    }
}

/// Renders a scene (see [`DepthNoise`] for the sensor model; `seed` drives
/// the per-pixel noise).
pub(crate) fn render(scene: &Scene, noise: &DepthNoise, seed: u64) -> Sample {
    let cam = scene.camera;
    let (w, h) = cam.size();
    let tools = prepare(scene);
    let world_from_camera = scene.camera_from_world.inverse();
    let table_n = scene.camera_from_world.rotation * Vector3::z();
    let table_h = table_n.dot(&scene.camera_from_world.translation.vector);
    let light = scene.light;
    let pixel_seed = mix(seed, 0x005e_ed0f_de97);

    let mut z_clean = vec![0.0f64; w * h];
    let mut cos_theta = vec![1.0f64; w * h];
    let mut label = vec![0u8; w * h];
    let mut instance = vec![0u8; w * h];
    let mut rgb = vec![0u8; w * h * 3];
    // Gamma 2 (square root) encoding through a table, 4096 levels.
    let gamma: Vec<u8> = (0..4096)
        .map(|i| ((i as f32 / 4095.0).sqrt() * 255.0 + 0.5) as u8)
        .collect();
    for v in 0..h {
        for u in 0..w {
            let i = v * w + u;
            let d = Vector3::new(
                (u as f64 - cam.cx) / cam.fx,
                (v as f64 - cam.cy) / cam.fy,
                1.0,
            );
            let nd = table_n.dot(&d);
            let t_table = if nd.abs() > 1e-12 {
                table_h / nd
            } else {
                f64::INFINITY
            };
            let mut best = if t_table > 0.0 {
                t_table
            } else {
                f64::INFINITY
            };
            let mut hit: Option<(ToolHit, u8)> = None;
            for (k, tool) in tools.iter().enumerate() {
                let [u0, v0, u1, v1] = tool.bbox;
                let (ui, vi) = (u as i64, v as i64);
                if ui < u0 || ui > u1 || vi < v0 || vi > v1 {
                    continue;
                }
                if let Some(th) = cast_tool(tool, &d, best) {
                    best = th.t;
                    hit = Some((th, k as u8 + 1));
                }
            }
            let bits = splitmix64(pixel_seed ^ i as u64);
            let dn = d.norm();
            let (normal, base) = match &hit {
                Some((th, k)) => {
                    label[i] = th.label;
                    instance[i] = *k;
                    (th.normal, th.color)
                }
                None if best.is_finite() => {
                    let p = world_from_camera * Point3::from(d * best);
                    let s = tri(p.x * scene.table_stripes + 0.35 * tri(p.y * 3.1)) as f32;
                    let f = 0.86 + 0.14 * s;
                    (
                        if nd > 0.0 { -table_n } else { table_n },
                        scene.table_color.map(|c| c * f),
                    )
                }
                None => (-d / dn, [0.0; 3]),
            };
            if best.is_finite() {
                z_clean[i] = best;
                cos_theta[i] = (-normal.dot(&d) / dn).clamp(0.0, 1.0);
            }
            // Lambert plus a little Blinn-Phong (Blinn, SIGGRAPH 1977, "Models of
            // light reflection for computer synthesized pictures"); gamma 2.
            let view = -d / dn;
            let diffuse = normal.dot(&light).max(0.0);
            let half = (light + view).normalize();
            let spec = normal.dot(&half).max(0.0).powi(16);
            let shade = (0.3 + 0.7 * diffuse) as f32;
            let jitter = (unit(bits, 3) as f32 - 0.5) * 0.02;
            for c in 0..3 {
                let lin = (base[c] * shade + 0.12 * spec as f32 + jitter).clamp(0.0, 1.0);
                rgb[3 * i + c] = gamma[(lin * 4095.0) as usize];
            }
        }
    }

    let depth = noisy_depth(&z_clean, &cos_theta, w, h, noise, pixel_seed);
    let label =
        LabelImage::from_array(Array2::from_shape_vec((h, w), label).expect("w * h labels"));
    let instance =
        LabelImage::from_array(Array2::from_shape_vec((h, w), instance).expect("w * h ids"));
    let regions = ground_truth(scene, &tools, &label, &instance);
    Sample {
        camera: cam,
        rgb: RgbImage::from_array(Array3::from_shape_vec((h, w, 3), rgb).expect("w * h * 3 bytes"))
            .expect("three channels"),
        depth: DepthImage::from_array(depth),
        label,
        instance,
        regions,
    }
}

fn noisy_depth(
    z: &[f64],
    cos_theta: &[f64],
    w: usize,
    h: usize,
    noise: &DepthNoise,
    seed: u64,
) -> Array2<u16> {
    let (g0, g1) = (
        noise.grazing_deg[0].to_radians(),
        noise.grazing_deg[1].to_radians(),
    );
    let noise_seed = mix(seed, 0xde97_4a11);
    Array2::from_shape_fn((h, w), |(v, u)| {
        let i = v * w + u;
        let zc = z[i];
        if zc <= 0.0 {
            return 0;
        }
        let bits = splitmix64(noise_seed ^ i as u64);
        let bits2 = splitmix64(bits);
        if unit(bits2, 0) < noise.random_dropout {
            return 0;
        }
        let theta = fast_acos(cos_theta[i]);
        if theta >= g1 || (theta > g0 && unit(bits2, 1) < (theta - g0) / (g1 - g0)) {
            return 0;
        }
        if noise.edge_dropout > 0.0 {
            let jump = |j: usize| z[j] <= 0.0 || (z[j] - zc).abs() > noise.edge_jump_m;
            let edge = (u > 0 && jump(i - 1))
                || (u + 1 < w && jump(i + 1))
                || (v > 0 && jump(i - w))
                || (v + 1 < h && jump(i + w));
            if edge && unit(bits2, 2) < noise.edge_dropout {
                return 0;
            }
        }
        let mut zn = zc;
        if noise.axial {
            // Irwin-Hall: the sum of four uniforms, centred and scaled to unit
            // variance, approximates a standard normal cheaply.
            let g =
                (unit(bits, 0) + unit(bits, 1) + unit(bits, 2) + unit(bits, 3) - 2.0) * 3f64.sqrt();
            zn += g * DepthNoise::sigma_m(zc, theta);
        }
        if noise.quantize {
            let step = 2.85e-3 * zn * zn;
            zn = (zn / step).round() * step;
        }
        if zn < noise.range_m[0] || zn > noise.range_m[1] {
            return 0;
        }
        (zn * 1000.0).round().clamp(0.0, 65535.0) as u16
    })
}

/// Regions of the visible tools: pixel counts from the images, keypoints
/// from the rules, moved onto the tool's camera-facing surface along their
/// lines of sight (UMDKP's "on the visible surface").
fn ground_truth(
    scene: &Scene,
    tools: &[PreparedTool],
    label: &LabelImage,
    instance: &LabelImage,
) -> Vec<SampleRegion> {
    let mut counts = vec![[0usize; Affordance::COUNT]; tools.len() + 1];
    for (l, k) in label.as_array().iter().zip(instance.as_array().iter()) {
        counts[*k as usize][*l as usize] += 1;
    }
    let mut regions = Vec::new();
    for (k, (placed, tool)) in scene.tools.iter().zip(tools).enumerate() {
        for spec in &placed.tool.regions {
            let points = counts[k + 1][spec.affordance.index()];
            if points == 0 {
                continue;
            }
            let raw = spec
                .keypoints
                .map(|rule| rule.resolve(&placed.camera_from_tool));
            let centre = Keypoints::new(raw).center();
            let snap = |q: &Point3<f64>| {
                if q.z <= 0.0 {
                    return None;
                }
                let d = q.coords / q.z;
                cast_tool(tool, &d, f64::INFINITY).map(|hit| Point3::from(d * hit.t))
            };
            // A point on a silhouette (or where the tool meets the table) may
            // have a line of sight that just misses the tool: then step
            // toward the quadruplet's centre until one meets it.
            let kps = raw.map(|p| {
                (0..8)
                    .find_map(|k| snap(&(p + (centre - p) * (k as f64 / 8.0))))
                    .unwrap_or(p)
            });
            regions.push(SampleRegion {
                truth: affkp_core::GtRegion {
                    affordance: spec.affordance,
                    keypoints: Keypoints::new(kps),
                    symmetry: spec.symmetry,
                },
                instance: k as u8 + 1,
                points,
                tool: Some(placed.tool.category.name().to_owned()),
            });
        }
    }
    regions
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigma_matches_nguyen_at_hand_computed_points() {
        // z = 0.4 m, theta = 0: 1.2 mm; z = 1.4 m: 1.2 + 1.9 = 3.1 mm.
        assert!((DepthNoise::sigma_m(0.4, 0.0) - 0.0012).abs() < 1e-15);
        assert!((DepthNoise::sigma_m(1.4, 0.0) - 0.0031).abs() < 1e-15);
        // theta = pi/4: g = 1, + 0.0001 / sqrt(z).
        let s = DepthNoise::sigma_m(1.0, std::f64::consts::FRAC_PI_4);
        assert!((s - (0.0012 + 0.0019 * 0.36 + 0.0001)).abs() < 1e-12);
    }

    #[test]
    fn fast_acos_is_close() {
        for i in 0..=1000 {
            let x = i as f64 / 1000.0;
            assert!((fast_acos(x) - x.acos()).abs() < 7e-5, "{x}");
        }
    }

    #[test]
    fn validation_names_fields() {
        let mut n = DepthNoise::default();
        assert!(n.validate().is_ok());
        n.edge_dropout = 1.5;
        assert!(n.validate().unwrap_err().to_string().contains("dropout"));
        let n = DepthNoise {
            range_m: [1.0, 0.5],
            ..DepthNoise::default()
        };
        assert!(n.validate().unwrap_err().to_string().contains("range_m"));
    }
}
