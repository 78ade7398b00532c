//! Affordance regions: a label, four keypoints, the member points and a score.

use serde::{Deserialize, Serialize};

use crate::affordance::Affordance;
use crate::keypoints::{Keypoints, Symmetry};

/// One detected (or ground-truth) affordance region.
///
/// JSON form: `{"affordance": "grasp", "keypoints": [[x,y,z],[x,y,z],[x,y,z],[x,y,z]],
/// "score": 0.9, "points": 812}` (keypoints in metres; the affordance name
/// exactly as [`Affordance`] writes it, `"wrap-grasp"` with a hyphen; `score`
/// defaults to 1 and `points` to 0 when absent; unknown extra fields are
/// ignored on reading). `members` is present only when the member indices
/// are kept:
///
/// ```
/// use affkp_core::{Affordance, Keypoints, Region};
/// let r = Region::new(
///     Affordance::Grasp,
///     Keypoints::from_arrays([[0.0; 3], [0.1, 0.0, 0.0], [0.05, 0.01, 0.0], [0.05, -0.01, 0.0]]),
///     vec![3, 4, 9],
///     0.9,
/// );
/// let json = serde_json::to_value(&r).unwrap();
/// assert_eq!(json["affordance"], "grasp");
/// assert_eq!(json["points"], 3);
/// assert_eq!(json["members"], serde_json::json!([3, 4, 9]));
/// let back: Region = serde_json::from_value(json).unwrap();
/// assert_eq!(back, r);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// The region's affordance label.
    pub affordance: Affordance,
    /// The four keypoints, metres, in the frame of the cloud they came from.
    pub keypoints: Keypoints,
    /// Confidence in [0, 1] (for voted regions, the share of inlier votes).
    #[serde(default = "one")]
    pub score: f64,
    /// Number of member points. Equals `members.len()` when the indices are
    /// kept; a region read from JSON without `members` keeps only the count.
    #[serde(default)]
    pub points: usize,
    /// Indices of the member points in the cloud they came from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub members: Vec<usize>,
}

fn one() -> f64 {
    1.0
}

impl Region {
    /// A region with its member point indices; `points` is set to their count.
    pub fn new(
        affordance: Affordance,
        keypoints: Keypoints,
        members: Vec<usize>,
        score: f64,
    ) -> Self {
        Region {
            affordance,
            keypoints,
            score,
            points: members.len(),
            members,
        }
    }
}

/// The ground truth of one affordance region: its label, its true
/// keypoints and which keypoint pairs may swap. The one ground-truth type
/// of affkp: data-set readers (affkp-data) produce it and the keypoint
/// metrics (affkp-metrics) consume it.
///
/// JSON: `{"affordance": "grasp", "keypoints": [[x,y,z] x4], "symmetry": 2}`
/// (metres, camera frame; `symmetry` is [`Symmetry`]'s flag, 0 when left
/// out). Unknown fields are ignored, so a data set's richer region
/// (instance id, pixel count, tool) reads as one.
///
/// ```
/// use affkp_core::{Affordance, GtRegion, Symmetry};
/// let g: GtRegion = serde_json::from_str(
///     r#"{"affordance": "grasp", "keypoints": [[0,0,0],[1,0,0],[0,1,0],[0,0,1]], "points": 812}"#,
/// ).unwrap();
/// assert_eq!((g.affordance, g.symmetry), (Affordance::Grasp, Symmetry::None));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtRegion {
    /// The region's affordance (not background).
    pub affordance: Affordance,
    /// The true keypoints kp1..kp4, metres.
    pub keypoints: Keypoints,
    /// Allowed swaps of kp1/kp2 and kp3/kp4.
    #[serde(default)]
    pub symmetry: Symmetry,
}

impl GtRegion {
    /// The GT region of a [`Region`] (its label and keypoints) with the
    /// given symmetry.
    pub fn from_region(region: &Region, symmetry: Symmetry) -> Self {
        GtRegion {
            affordance: region.affordance,
            keypoints: region.keypoints,
            symmetry,
        }
    }
}
