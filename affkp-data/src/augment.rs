//! Augmentations of a [`Sample`] that keep its ground truth consistent.
//!
//! - Colour jitter (brightness, contrast, per-channel gain) changes the RGB
//!   image only.
//! - Depth noise adds Gaussian noise to valid depths only; labels and
//!   keypoints are truth and stay, and the offsets of a training example
//!   are computed from the noisy points, so `kp = x + offset` still holds.
//! - In-plane flips mirror all images together, the keypoints with them
//!   (`x -> -x` for a left-right flip, `y -> -y` for an up-down flip), and
//!   the principal point (`cx -> (W - 1) - cx`). A mirror keeps the meaning
//!   of every keypoint that the conventions of [`affkp_core::Keypoints`]
//!   name by the part it sits on (free end, junction, spine, edge, tip,
//!   far and near rim, facing side), and frames are rebuilt from the
//!   keypoints. The two points of a pair that a region's
//!   [`affkp_core::Symmetry`] lets swap have no such name (the contacts
//!   across a handle, the ends of a round rim's diameter across the line of
//!   sight): the generator orders them by handedness, and one mirror
//!   exchanges them. The metrics take the best allowed ordering; train with
//!   `affkp_model`'s `OffsetSymmetry::BestOrdering` so that the keypoint
//!   loss does too. A flip is applied only when every region's affordance
//!   is in [`Augment::flip_safe`] (all six by default; remove one whose
//!   part-named keypoints a user makes chiral).

use affkp_core::{Affordance, DepthImage, LabelImage, RgbImage};
use nalgebra::Point3;
use ndarray::Axis;
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::rng::{mix, splitmix64};
use crate::sample::Sample;

/// Which augmentations to apply, with their strengths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Augment {
    /// Brightness, contrast and gain vary by up to this fraction (0 = off).
    pub color_jitter: f32,
    /// Standard deviation of added depth noise at 1 m, millimetres; it grows
    /// with the square of the depth like the sensor's (0 = off).
    pub depth_noise_mm: f64,
    /// Mirror left-right with probability 1/2.
    pub flip_horizontal: bool,
    /// Mirror up-down with probability 1/2.
    pub flip_vertical: bool,
    /// Affordances whose keypoint meaning survives a mirror.
    pub flip_safe: Vec<Affordance>,
}

impl Default for Augment {
    /// No augmentation.
    fn default() -> Self {
        Augment {
            color_jitter: 0.0,
            depth_noise_mm: 0.0,
            flip_horizontal: false,
            flip_vertical: false,
            flip_safe: Affordance::FOREGROUND.to_vec(),
        }
    }
}

impl Augment {
    /// A training set-up: 20 % colour jitter, 1.5 mm depth noise, both flips.
    pub fn training() -> Self {
        Augment {
            color_jitter: 0.2,
            depth_noise_mm: 1.5,
            flip_horizontal: true,
            flip_vertical: true,
            ..Augment::default()
        }
    }

    /// Checks the strengths.
    ///
    /// # Errors
    /// [`DataError::InvalidConfig`] for a negative or non-finite strength or
    /// a jitter of 1 or more.
    pub fn validate(&self) -> Result<()> {
        if !(self.color_jitter.is_finite() && (0.0..1.0).contains(&self.color_jitter)) {
            return Err(DataError::InvalidConfig(format!(
                "color_jitter {} (must lie in [0, 1))",
                self.color_jitter
            )));
        }
        if !(self.depth_noise_mm.is_finite() && self.depth_noise_mm >= 0.0) {
            return Err(DataError::InvalidConfig(format!(
                "depth_noise_mm {}",
                self.depth_noise_mm
            )));
        }
        Ok(())
    }

    /// The augmented sample (seeded: the same seed gives the same result).
    ///
    /// # Errors
    /// As [`Augment::validate`].
    pub fn apply(&self, sample: &Sample, seed: u64) -> Result<Sample> {
        self.validate()?;
        let mut s = sample.clone();
        let mut r = Stream(mix(seed, 0xa06));
        let can_flip = s
            .regions
            .iter()
            .all(|g| self.flip_safe.contains(&g.affordance));
        if self.flip_horizontal && r.coin() && can_flip {
            flip(&mut s, Axis(1));
        }
        if self.flip_vertical && r.coin() && can_flip {
            flip(&mut s, Axis(0));
        }
        if self.color_jitter > 0.0 {
            let a = self.color_jitter;
            let bright = 1.0 + a * r.signed();
            let contrast = 1.0 + a * r.signed();
            let gain = [0; 3].map(|_| 1.0 + 0.5 * a * r.signed());
            let mut img = s.rgb.into_array();
            let mean = img.iter().map(|&v| v as f32).sum::<f32>() / img.len().max(1) as f32;
            for ((_, _, c), v) in img.indexed_iter_mut() {
                let x = ((*v as f32 - mean) * contrast + mean) * bright * gain[c];
                *v = x.round().clamp(0.0, 255.0) as u8;
            }
            s.rgb = RgbImage::from_array(img)?;
        }
        if self.depth_noise_mm > 0.0 {
            let base = mix(seed, 0xde97);
            let mut d = s.depth.into_array();
            for (i, z) in d.iter_mut().enumerate() {
                if *z == 0 {
                    continue;
                }
                let zm = *z as f64 / 1000.0;
                let g = normal(splitmix64(base ^ i as u64));
                let noisy = *z as f64 + g * self.depth_noise_mm * zm * zm;
                *z = noisy.round().clamp(1.0, 65535.0) as u16;
            }
            s.depth = DepthImage::from_array(d);
        }
        Ok(s)
    }
}

/// A standard normal from 64 random bits (Box and Muller, Ann. Math. Stat.
/// 1958, on two 32-bit halves).
fn normal(bits: u64) -> f64 {
    let u1 = ((bits >> 32) as f64 + 1.0) / 4_294_967_297.0;
    let u2 = (bits & 0xffff_ffff) as f64 / 4_294_967_296.0;
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

struct Stream(u64);

impl Stream {
    fn next(&mut self) -> u64 {
        self.0 = splitmix64(self.0);
        self.0
    }
    fn coin(&mut self) -> bool {
        self.next() & 1 == 1
    }
    /// Uniform in [-1, 1).
    fn signed(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

fn flip(s: &mut Sample, axis: Axis) {
    fn flipped<A: Clone, D: ndarray::Dimension>(
        a: &ndarray::Array<A, D>,
        axis: Axis,
    ) -> ndarray::Array<A, D> {
        let mut v = a.view();
        v.invert_axis(axis);
        v.as_standard_layout().into_owned()
    }
    s.rgb = RgbImage::from_array(flipped(s.rgb.as_array(), axis)).expect("three channels");
    s.depth = DepthImage::from_array(flipped(s.depth.as_array(), axis));
    s.label = LabelImage::from_array(flipped(s.label.as_array(), axis));
    s.instance = LabelImage::from_array(flipped(s.instance.as_array(), axis));
    let horizontal = axis.index() == 1;
    if horizontal {
        s.camera.cx = (s.camera.width as f64 - 1.0) - s.camera.cx;
    } else {
        s.camera.cy = (s.camera.height as f64 - 1.0) - s.camera.cy;
    }
    for r in &mut s.regions {
        r.keypoints = affkp_core::Keypoints::new(r.keypoints.0.map(|p| {
            if horizontal {
                Point3::new(-p.x, p.y, p.z)
            } else {
                Point3::new(p.x, -p.y, p.z)
            }
        }));
    }
}

#[cfg(all(test, feature = "synth"))]
mod tests {
    use super::*;
    use crate::scene::{SceneConfig, generate};

    fn sample() -> Sample {
        generate(&SceneConfig::with_size(64, 48).unwrap(), 11).unwrap()
    }

    #[test]
    fn flips_keep_keypoints_on_their_pixels() {
        let s = sample();
        for (h, v) in [(true, false), (false, true)] {
            let aug = Augment {
                flip_horizontal: h,
                flip_vertical: v,
                ..Augment::default()
            };
            // Find a seed whose coin flips the wanted axis.
            let flipped = (0..64)
                .map(|seed| aug.apply(&s, seed).unwrap())
                .find(|f| f.camera != s.camera)
                .expect("some seed flips");
            for (a, b) in s.regions.iter().zip(&flipped.regions) {
                for (p, q) in a.keypoints.0.iter().zip(b.keypoints.0.iter()) {
                    let (pu, qu) = (
                        s.camera.project(p).unwrap(),
                        flipped.camera.project(q).unwrap(),
                    );
                    let (w, hh) = (s.camera.width as f64 - 1.0, s.camera.height as f64 - 1.0);
                    if h {
                        assert!((qu.x - (w - pu.x)).abs() < 1e-9 && (qu.y - pu.y).abs() < 1e-9);
                    } else {
                        assert!((qu.y - (hh - pu.y)).abs() < 1e-9 && (qu.x - pu.x).abs() < 1e-9);
                    }
                }
            }
            // The images move with them.
            let (w, hh) = s.label.size();
            for v0 in 0..hh {
                for u0 in 0..w {
                    let (u1, v1) = if h {
                        (w - 1 - u0, v0)
                    } else {
                        (u0, hh - 1 - v0)
                    };
                    assert_eq!(s.label.get(u0, v0), flipped.label.get(u1, v1));
                    assert_eq!(s.depth.get(u0, v0), flipped.depth.get(u1, v1));
                }
            }
        }
    }

    #[test]
    fn unsafe_affordances_block_flips() {
        let s = sample();
        let aug = Augment {
            flip_horizontal: true,
            flip_safe: vec![],
            ..Augment::default()
        };
        for seed in 0..16 {
            assert_eq!(aug.apply(&s, seed).unwrap(), s);
        }
    }

    #[test]
    fn jitter_and_noise_touch_only_their_channel() {
        let s = sample();
        let aug = Augment {
            color_jitter: 0.3,
            depth_noise_mm: 3.0,
            ..Augment::default()
        };
        let a = aug.apply(&s, 5).unwrap();
        assert_eq!(a, aug.apply(&s, 5).unwrap(), "seeded");
        assert_ne!(a.rgb, s.rgb);
        assert_ne!(a.depth, s.depth);
        assert_eq!(
            (&a.label, &a.instance, &a.regions, &a.camera),
            (&s.label, &s.instance, &s.regions, &s.camera)
        );
        // Missing depth stays missing, valid depth stays valid.
        for (x, y) in s.depth.as_array().iter().zip(a.depth.as_array().iter()) {
            assert_eq!(*x == 0, *y == 0);
        }
        assert!(
            Augment {
                color_jitter: 1.5,
                ..Augment::default()
            }
            .apply(&s, 0)
            .is_err()
        );
    }
}
