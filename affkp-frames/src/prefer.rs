//! Symmetric ambiguity: which of a region's equivalent keypoint orderings
//! gives the frame a task should use.
//!
//! Some keypoint pairs have no intrinsic order (AffKp's `func_sym_flag`,
//! `ivalab/AffKpNet`, `danet_kp/eval_aff_kp.py`: 0 none, 1 kp1/kp2 may swap,
//! 2 kp3/kp4, 3 both): the two contact points across a handle, the two
//! ends of a rim diameter. Swapping such a pair flips two axes of the frame
//! (a rotation by pi about the third) and leaves its origin and sizes
//! unchanged, so every ordering is an equally valid frame of the same part,
//! but a robot cannot reach all of them equally well: a grasp frame whose z
//! points away from the camera asks the hand to approach from behind the
//! object.
//!
//! **Our choice**: among the orderings a [`Symmetry`] allows, take the
//! frame whose approach axis ([`AffordanceFrame::approach_axis`]: x, the
//! opening's axis, for contain and scoop; z for the others) points most
//! toward the [`Preference`]: by default toward the camera (the origin of the
//! camera frame, where the keypoints live), i.e. the hand comes from the
//! side the camera sees, which is the side the keypoints lie on (by the
//! keypoint convention of [`affkp_core::Keypoints`], all four lie on the
//! visible surface) and the side with no occluder in
//! between. In robot-base coordinates, [`Preference::AlongDirection`] with
//! base +z gives "approach from above". Exact ties (a contain frame's two
//! orderings that flip y and z but keep x; see [`TIE_TOLERANCE`]) keep the
//! earliest ordering of
//! [`Symmetry::orderings`], i.e. the keypoints as detected.

use affkp_core::{Affordance, Keypoints, Symmetry};
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{FrameError, Result};
use crate::frame::AffordanceFrame;
use crate::rules::frame_from_with;
use crate::tolerance::FrameTolerance;

/// Where a frame's approach axis should point, in the keypoints' frame.
///
/// JSON: `{"toward_point": [x, y, z]}` or `{"along_direction": [x, y, z]}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preference {
    /// Toward a viewpoint: maximise `axis . (point - origin)`. The default
    /// is the camera centre, `[0, 0, 0]` in the camera frame.
    TowardPoint(Point3<f64>),
    /// Along a direction: maximise `axis . direction` (e.g. base +z for
    /// "approach from above").
    AlongDirection(Vector3<f64>),
}

impl Default for Preference {
    fn default() -> Self {
        Preference::TowardPoint(Point3::origin())
    }
}

impl Preference {
    /// Checks that the point or direction is finite and a direction is not
    /// zero.
    ///
    /// # Errors
    /// [`FrameError::InvalidParameter`] naming the bad component.
    pub fn validate(&self) -> Result<()> {
        let (name, v) = match self {
            Preference::TowardPoint(p) => ("preference point", p.coords),
            Preference::AlongDirection(d) => ("preference direction", *d),
        };
        if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
            return Err(FrameError::InvalidParameter {
                name,
                value: *bad,
                expected: "finite",
            });
        }
        if matches!(self, Preference::AlongDirection(_)) && v.norm() == 0.0 {
            return Err(FrameError::InvalidParameter {
                name,
                value: 0.0,
                expected: "a non-zero vector",
            });
        }
        Ok(())
    }

    /// The length of the preference's vector at `frame`: `|point - origin|`
    /// or `|direction|`, an upper bound of `|score|`.
    fn scale(&self, frame: &AffordanceFrame) -> f64 {
        match self {
            Preference::TowardPoint(p) => (p - frame.origin()).norm(),
            Preference::AlongDirection(d) => d.norm(),
        }
    }

    /// How well `frame` follows the preference (larger is better).
    pub fn score(&self, frame: &AffordanceFrame) -> f64 {
        let axis = frame.approach_direction().into_inner();
        match self {
            Preference::TowardPoint(p) => axis.dot(&(p - frame.origin())),
            Preference::AlongDirection(d) => axis.dot(d),
        }
    }
}

/// The pairs of an affordance whose order carries no meaning, by the
/// keypoint conventions of [`affkp_core::Keypoints`]: grasp kp3/kp4 (the contact points
/// across the handle), scoop kp3/kp4 (kp1 is the end nearer the handle, so
/// only the cross diameter is free), contain both (a rim has no start),
/// wrap-grasp kp1/kp2 (opposite points across the body), none for cut
/// (spine vs edge, heel vs tip) and pound (back vs face, handle side vs
/// opposite). Data sets with per-region flags (AffKp's `func_sym_flag`)
/// should pass their own.
pub const fn natural_symmetry(affordance: Affordance) -> Symmetry {
    match affordance {
        Affordance::Grasp | Affordance::Scoop => Symmetry::Swap34,
        Affordance::Contain => Symmetry::Both,
        Affordance::WrapGrasp => Symmetry::Swap12,
        Affordance::Background | Affordance::Cut | Affordance::Pound => Symmetry::None,
    }
}

/// Scores closer than this times the preference vector's length count as
/// tied, so that a tie stays a tie after a rigid transform (rounding would
/// otherwise pick either ordering).
pub const TIE_TOLERANCE: f64 = 1e-9;

/// The frame a task should prefer among the orderings `symmetry` allows
/// (see the [module docs](self)): the one whose approach axis scores
/// highest under `preference` ([`Preference::score`]), ties (within
/// [`TIE_TOLERANCE`]) to the earliest ordering.
///
/// # Errors
/// [`FrameError::InvalidParameter`] for an invalid `preference`, and every
/// error of [`frame_from_with`] (swaps only flip axes, so an ordering is
/// degenerate exactly when the detected one is).
///
/// ```
/// use affkp_core::{Affordance, Keypoints};
/// use affkp_frames::{natural_symmetry, preferred_frame, FrameTolerance, Preference};
/// // A handle 0.5 m in front of the camera; kp3 -> kp4 makes z point away.
/// let kp = Keypoints::from_arrays([
///     [-0.05, 0.0, 0.5], [0.05, 0.0, 0.5], [0.0, 0.01, 0.5], [0.0, -0.01, 0.5],
/// ]);
/// let f = preferred_frame(
///     Affordance::Grasp, &kp, natural_symmetry(Affordance::Grasp),
///     &Preference::default(), &FrameTolerance::default(),
/// ).unwrap();
/// assert!(f.z_axis().z < -0.999); // toward the camera at the origin
/// ```
pub fn preferred_frame(
    affordance: Affordance,
    keypoints: &Keypoints,
    symmetry: Symmetry,
    preference: &Preference,
    tolerance: &FrameTolerance,
) -> Result<AffordanceFrame> {
    preference.validate()?;
    let mut best: Option<(f64, AffordanceFrame)> = None;
    for variant in symmetry.variants(keypoints) {
        let frame = frame_from_with(affordance, &variant, tolerance)?;
        let score = preference.score(&frame);
        let tie = TIE_TOLERANCE * preference.scale(&frame);
        if best.as_ref().is_none_or(|(s, _)| score > *s + tie) {
            best = Some((score, frame));
        }
    }
    // `orderings()` always holds the identity, so `best` is set.
    best.map(|(_, f)| f)
        .ok_or(FrameError::NoFrameRule { affordance })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preference_and_tolerance_json_forms() {
        let p: Preference = serde_json::from_str(r#"{"along_direction": [0, 0, 1]}"#).unwrap();
        assert_eq!(p, Preference::AlongDirection(Vector3::z()));
        let p: Preference = serde_json::from_str(r#"{"toward_point": [1, 2, 3]}"#).unwrap();
        assert_eq!(p, Preference::TowardPoint(Point3::new(1.0, 2.0, 3.0)));
        assert!(serde_json::from_str::<Preference>(r#"{"away": [0, 0, 1]}"#).is_err());
        let t: FrameTolerance = serde_json::from_str(r#"{"min_separation_m": 0.002}"#).unwrap();
        assert_eq!(t.min_separation_m, 0.002);
        assert_eq!(t.min_angle_rad, FrameTolerance::default().min_angle_rad);
    }

    #[test]
    fn natural_symmetries_follow_the_keypoint_conventions() {
        assert_eq!(natural_symmetry(Affordance::Grasp), Symmetry::Swap34);
        assert_eq!(natural_symmetry(Affordance::Scoop), Symmetry::Swap34);
        assert_eq!(natural_symmetry(Affordance::Contain), Symmetry::Both);
        assert_eq!(natural_symmetry(Affordance::WrapGrasp), Symmetry::Swap12);
        assert_eq!(natural_symmetry(Affordance::Cut), Symmetry::None);
        assert_eq!(natural_symmetry(Affordance::Pound), Symmetry::None);
    }
}
