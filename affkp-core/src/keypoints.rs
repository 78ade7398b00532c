//! Affordance keypoint quadruplets and their symmetries.

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};

/// The four 3D keypoints of one affordance region, `kp1..kp4` (index 0..3),
/// in metres. In short kp1 -> kp2 is the operating direction and kp3, kp4
/// are the width points, as in AffKpNet's UMD keypoints (`ivalab/AffKpNet`,
/// `encoding/datasets/umd.py`: kp1-kp2 the operating direction, kp3-kp4 the
/// width points; its fifth, centre keypoint is dropped as in UMDKP). All four
/// lie on the visible surface of the part. Per affordance, affkp's reading of
/// the paper "3D Affordance Keypoint Detection for Robotic Manipulation"
/// (FAKP-Net; sections Introduction and Method, the knife example: for grasp
/// kp3, kp4 are the contact points and kp2 joins the working part; for cut
/// kp1 -> kp2 is the cutting direction and kp2 the contact point), followed
/// by the generator, the frame rules and the tasks of every affkp crate:
///
/// | affordance | kp1 | kp2 | kp3 | kp4 |
/// |---|---|---|---|---|
/// | grasp (a handle) | the handle's free end | where it joins the working part | contact point across the handle at its middle | the opposite contact point (the gripper closes along kp3 -> kp4) |
/// | cut (a blade) | on the spine | on the sharp edge opposite it: the contact point (kp1 -> kp2 the cutting direction) | the blade's end at the handle | the blade's tip |
/// | scoop, contain (an opening) | one end of the rim's long diameter (for a scoop, the end nearer the handle) | the other end | one end of the perpendicular diameter | the other end |
/// | wrap-grasp (a body held in the whole hand) | a point across the body at the grasp height | the opposite point (kp1-kp2 is the gripper width) | on the body's top edge, camera side | on its base, camera side |
/// | pound (a head) | the back of the head | the centre of the striking face (kp1 -> kp2 the striking direction) | where the handle joins the head | the opposite side of the head |
///
/// Swapping kp1/kp2 or kp3/kp4 of a symmetric part gives the same region
/// (see [`Symmetry`]).
///
/// Serialised as `[[x,y,z],[x,y,z],[x,y,z],[x,y,z]]`.
///
/// ```
/// use affkp_core::Keypoints;
/// use nalgebra::Point3;
/// let kp = Keypoints::new([
///     Point3::new(1.0, 0.0, 0.0),
///     Point3::new(-1.0, 0.0, 0.0),
///     Point3::new(0.0, 1.0, 0.0),
///     Point3::new(0.0, -1.0, 0.0),
/// ]);
/// assert_eq!(kp.center(), Point3::origin());
/// assert_eq!(kp.spread(), 1.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Keypoints(pub [Point3<f64>; 4]);

/// Where the points across a round body lie (a wrap-grasp region's kp1 /
/// kp2, a handle's kp3 / kp4), as a share of the body's radius: the
/// distance of the pair is `2 * ACROSS_FRACTION * radius`, just inside the
/// silhouette so that the points stay on the visible surface. affkp's
/// generator draws them so, and its frames and tasks read widths so.
pub const ACROSS_FRACTION: f64 = 0.95;

/// Deserialising checks the coordinates as [`Keypoints::check_finite`].
impl<'de> Deserialize<'de> for Keypoints {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let kp = Keypoints(<[Point3<f64>; 4]>::deserialize(d)?);
        kp.check_finite().map_err(serde::de::Error::custom)?;
        Ok(kp)
    }
}

impl Keypoints {
    /// Wraps four points.
    pub const fn new(points: [Point3<f64>; 4]) -> Self {
        Keypoints(points)
    }

    /// Builds keypoints from four `[x, y, z]` arrays.
    pub fn from_arrays(points: [[f64; 3]; 4]) -> Self {
        Keypoints(points.map(|p| Point3::new(p[0], p[1], p[2])))
    }

    /// Checked constructor: every coordinate must be finite.
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] naming the first non-finite coordinate.
    pub fn try_new(points: [Point3<f64>; 4]) -> Result<Self> {
        let kp = Keypoints(points);
        kp.check_finite()?;
        Ok(kp)
    }

    /// The four points as `[x, y, z]` arrays.
    pub fn to_arrays(&self) -> [[f64; 3]; 4] {
        self.0.map(|p| [p.x, p.y, p.z])
    }

    /// The points, kp1 first.
    pub const fn points(&self) -> &[Point3<f64>; 4] {
        &self.0
    }

    /// Keypoint `j` (0-based: `get(0)` is kp1).
    pub fn get(&self, j: usize) -> Option<&Point3<f64>> {
        self.0.get(j)
    }

    /// The centre of the quadruplet: the mean of the four points.
    pub fn center(&self) -> Point3<f64> {
        let s = self
            .0
            .iter()
            .fold(nalgebra::Vector3::zeros(), |acc, p| acc + p.coords);
        Point3::from(s / 4.0)
    }

    /// The spread: mean distance of the four points to their centre. This is
    /// the per-region term of the normalising factor d_aff of NMSE and PCK3D
    /// (paper, Sec. IV-B: d_aff averages it over all regions of a class).
    pub fn spread(&self) -> f64 {
        let c = self.center();
        self.0.iter().map(|p| (p - c).norm()).sum::<f64>() / 4.0
    }

    /// Whether every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|p| p.iter().all(|v| v.is_finite()))
    }

    /// Checks that every coordinate is finite and at most
    /// [`crate::MAX_COORDINATE_M`] in magnitude (a keypoint 10 km away is a
    /// unit mistake, and larger values overflow distance sums).
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] or [`CoreError::OutOfRange`] naming the
    /// first bad coordinate.
    pub fn check_finite(&self) -> Result<()> {
        const NAMES: [[&str; 3]; 4] = [
            ["kp1.x", "kp1.y", "kp1.z"],
            ["kp2.x", "kp2.y", "kp2.z"],
            ["kp3.x", "kp3.y", "kp3.z"],
            ["kp4.x", "kp4.y", "kp4.z"],
        ];
        for (j, p) in self.0.iter().enumerate() {
            for (a, v) in p.iter().enumerate() {
                crate::limits::check_coordinate(NAMES[j][a], *v)?;
            }
        }
        Ok(())
    }

    /// The keypoints moved by a rigid transform (e.g. camera -> robot base).
    pub fn transformed(&self, t: &Isometry3<f64>) -> Self {
        Keypoints(self.0.map(|p| t * p))
    }

    /// The quadruplet with kp1/kp2 and/or kp3/kp4 swapped.
    pub fn swapped(&self, swap_12: bool, swap_34: bool) -> Self {
        let [a, b, c, d] = self.0;
        let (a, b) = if swap_12 { (b, a) } else { (a, b) };
        let (c, d) = if swap_34 { (d, c) } else { (c, d) };
        Keypoints([a, b, c, d])
    }

    /// The mean of the four point-to-point distances to `other` (the error of
    /// one quadruplet in NMSE and PCK3D, before normalisation).
    pub fn mean_distance(&self, other: &Keypoints) -> f64 {
        self.0
            .iter()
            .zip(other.0.iter())
            .map(|(a, b)| (a - b).norm())
            .sum::<f64>()
            / 4.0
    }
}

impl From<[Point3<f64>; 4]> for Keypoints {
    fn from(points: [Point3<f64>; 4]) -> Self {
        Keypoints(points)
    }
}

/// Which keypoint pairs of a region may swap without changing its meaning:
/// AffKp's `func_sym_flag` (0 none, 1 kp1/kp2, 2 kp3/kp4, 3 both). Metrics
/// take the minimum error over the allowed orderings.
///
/// Serialised as its flag number.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Symmetry {
    /// No swap allowed (flag 0).
    #[default]
    None,
    /// kp1 and kp2 may swap (flag 1).
    Swap12,
    /// kp3 and kp4 may swap (flag 2).
    Swap34,
    /// Both pairs may swap, independently (flag 3).
    Both,
}

impl Symmetry {
    /// The flag number, 0..=3.
    pub const fn flag(self) -> u8 {
        match self {
            Symmetry::None => 0,
            Symmetry::Swap12 => 1,
            Symmetry::Swap34 => 2,
            Symmetry::Both => 3,
        }
    }

    /// The symmetry of a flag number.
    ///
    /// # Errors
    /// [`CoreError::InvalidConfig`] for flags above 3.
    pub fn from_flag(flag: u8) -> Result<Self> {
        Ok(match flag {
            0 => Symmetry::None,
            1 => Symmetry::Swap12,
            2 => Symmetry::Swap34,
            3 => Symmetry::Both,
            _ => {
                return Err(CoreError::InvalidConfig(format!(
                    "symmetry flag {flag} (expected 0..=3)"
                )));
            }
        })
    }

    /// The allowed orderings as `(swap_12, swap_34)` pairs; the identity first.
    pub fn orderings(self) -> &'static [(bool, bool)] {
        match self {
            Symmetry::None => &[(false, false)],
            Symmetry::Swap12 => &[(false, false), (true, false)],
            Symmetry::Swap34 => &[(false, false), (false, true)],
            Symmetry::Both => &[(false, false), (true, false), (false, true), (true, true)],
        }
    }

    /// Every allowed reordering of `kp`, the identity first.
    pub fn variants(self, kp: &Keypoints) -> impl Iterator<Item = Keypoints> + '_ {
        let kp = *kp;
        self.orderings().iter().map(move |&(a, b)| kp.swapped(a, b))
    }
}

impl TryFrom<u8> for Symmetry {
    type Error = CoreError;
    fn try_from(flag: u8) -> Result<Self> {
        Self::from_flag(flag)
    }
}

impl From<Symmetry> for u8 {
    fn from(s: Symmetry) -> u8 {
        s.flag()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Keypoints {
        Keypoints::from_arrays([
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, -1.0, 0.0],
        ])
    }

    #[test]
    fn center_and_spread_by_hand() {
        let kp = sample();
        assert_eq!(kp.center(), Point3::new(1.0, 0.0, 0.0));
        assert!((kp.spread() - 1.0).abs() < 1e-15);
        let shifted = Keypoints::from_arrays([
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [4.0, 0.0, 0.0],
        ]);
        // centre (1,0,0); distances 1, 1, 1, 3 -> 1.5
        assert!((shifted.spread() - 1.5).abs() < 1e-15);
    }

    #[test]
    fn json_is_four_triples() {
        let kp = sample();
        let json = serde_json::to_string(&kp).unwrap();
        assert_eq!(
            json,
            "[[0.0,0.0,0.0],[2.0,0.0,0.0],[1.0,1.0,0.0],[1.0,-1.0,0.0]]"
        );
        assert_eq!(serde_json::from_str::<Keypoints>(&json).unwrap(), kp);
        assert!(serde_json::from_str::<Keypoints>("[[0,0,0],[1,1,1],[2,2,2]]").is_err());
    }

    #[test]
    fn non_finite_is_named() {
        let mut pts = *sample().points();
        pts[2].y = f64::NAN;
        match Keypoints::try_new(pts) {
            Err(CoreError::NonFinite { what, .. }) => assert_eq!(what, "kp3.y"),
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn symmetry_orderings() {
        let kp = sample();
        let v: Vec<_> = Symmetry::Both.variants(&kp).collect();
        assert_eq!(v.len(), 4);
        assert_eq!(v[0], kp);
        assert_eq!(v[1].0[0], kp.0[1]);
        assert_eq!(v[2].0[2], kp.0[3]);
        assert_eq!(v[3].0, [kp.0[1], kp.0[0], kp.0[3], kp.0[2]]);
        for f in 0..4u8 {
            assert_eq!(Symmetry::from_flag(f).unwrap().flag(), f);
        }
        assert!(Symmetry::from_flag(4).is_err());
        assert_eq!(serde_json::to_string(&Symmetry::Swap34).unwrap(), "2");
        assert!(serde_json::from_str::<Symmetry>("7").is_err());
    }
}
