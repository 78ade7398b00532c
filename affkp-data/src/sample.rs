//! One RGB-D sample with its ground truth, and our on-disk layout.
//!
//! A data set folder holds `camera.json`, `train.txt`, `test.txt` and per
//! sample `<id>_rgb.png`, `<id>_depth.png` (16-bit, mm), `<id>_label.png`
//! (8-bit, ids 0..6), `<id>_instance.png` (8-bit, 0 = no tool, k = tool k)
//! and `<id>_keypoints.json`:
//!
//! ```json
//! {"regions": [{"affordance": "grasp", "instance": 1, "symmetry": 2,
//!               "keypoints": [[x,y,z],[x,y,z],[x,y,z],[x,y,z]],
//!               "points": 812, "tool": "knife"}]}
//! ```
//!
//! Keypoints are in metres in the camera frame; `points` is the region's
//! number of pixels; each entry is also a valid region in the JSON form of
//! [`affkp_core::Region`].

use std::path::{Path, PathBuf};

use affkp_core::{
    Affordance, CameraIntrinsics, DepthImage, GtRegion, LabelImage, Region, RgbImage,
};
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};

/// A ground-truth affordance region of a sample: affkp-core's
/// [`GtRegion`] (label, keypoints, symmetry; what affkp-metrics evaluates
/// against) with what the data set knows besides (instance, pixel count,
/// tool). It dereferences to its [`GtRegion`], so `r.affordance` and
/// `r.keypoints` read through; `&r.truth` is what the metrics take.
///
/// JSON: the [`GtRegion`] fields and the extras side by side in one object
/// (the layout in the crate docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleRegion {
    /// Label, keypoints (camera frame, metres) and symmetry.
    #[serde(flatten)]
    pub truth: GtRegion,
    /// The instance (tool) id in the instance image, >= 1.
    pub instance: u8,
    /// Number of pixels of the region.
    #[serde(default)]
    pub points: usize,
    /// The tool category, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<String>,
}

impl std::ops::Deref for SampleRegion {
    type Target = GtRegion;
    fn deref(&self) -> &GtRegion {
        &self.truth
    }
}

impl std::ops::DerefMut for SampleRegion {
    fn deref_mut(&mut self) -> &mut GtRegion {
        &mut self.truth
    }
}

impl From<SampleRegion> for GtRegion {
    fn from(r: SampleRegion) -> GtRegion {
        r.truth
    }
}

impl From<&SampleRegion> for GtRegion {
    fn from(r: &SampleRegion) -> GtRegion {
        r.truth.clone()
    }
}

impl SampleRegion {
    /// A region of instance `instance` with `points` pixels and no tool name.
    pub fn new(truth: GtRegion, instance: u8, points: usize) -> Self {
        SampleRegion {
            truth,
            instance,
            points,
            tool: None,
        }
    }

    /// The region as an [`affkp_core::Region`] (score 1, no members).
    pub fn to_region(&self) -> Region {
        Region {
            affordance: self.affordance,
            keypoints: self.keypoints,
            score: 1.0,
            points: self.points,
            members: Vec::new(),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct KeypointFile {
    regions: Vec<SampleRegion>,
}

/// Parses a `<id>_keypoints.json` document; `path` names it in errors.
///
/// # Errors
/// [`DataError::Json`] for bad JSON or unknown affordance names;
/// [`DataError::Parse`] (line 0: the whole document) for a background
/// region, instance id 0 or a non-finite keypoint.
pub fn parse_keypoints_json(text: &str, path: &Path) -> Result<Vec<SampleRegion>> {
    let file: KeypointFile = serde_json::from_str(text).map_err(|source| DataError::Json {
        path: path.to_owned(),
        source,
    })?;
    for (i, r) in file.regions.iter().enumerate() {
        let bad = |m: String| Err(DataError::parse(path, 0, format!("region {i}: {m}")));
        if r.affordance == Affordance::Background {
            return bad("a region cannot be background".into());
        }
        if r.instance == 0 {
            return bad("instance id 0 is the background".into());
        }
        if let Err(e) = r.keypoints.check_finite() {
            return bad(e.to_string());
        }
    }
    Ok(file.regions)
}

/// Parses a split file: one sample id per line; blank lines and lines
/// starting with `#` are skipped.
///
/// # Errors
/// [`DataError::Parse`] for an id with characters other than ASCII letters,
/// digits, `_`, `-` and `.`, or one that starts with `.`.
pub fn parse_split(text: &str, path: &Path) -> Result<Vec<String>> {
    let mut ids = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let id = line.trim();
        if id.is_empty() || id.starts_with('#') {
            continue;
        }
        let ok = !id.starts_with('.')
            && id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c));
        if !ok {
            return Err(DataError::parse(
                path,
                n + 1,
                format!("bad sample id {id:?}"),
            ));
        }
        ids.push(id.to_owned());
    }
    Ok(ids)
}

/// The files of sample `id` in folder `dir`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SamplePaths {
    /// `<id>_rgb.png`.
    pub rgb: PathBuf,
    /// `<id>_depth.png`.
    pub depth: PathBuf,
    /// `<id>_label.png`.
    pub label: PathBuf,
    /// `<id>_instance.png`.
    pub instance: PathBuf,
    /// `<id>_keypoints.json`.
    pub keypoints: PathBuf,
}

impl SamplePaths {
    /// The paths of sample `id` under `dir`.
    pub fn new(dir: &Path, id: &str) -> Self {
        let f = |suffix: &str| dir.join(format!("{id}_{suffix}"));
        SamplePaths {
            rgb: f("rgb.png"),
            depth: f("depth.png"),
            label: f("label.png"),
            instance: f("instance.png"),
            keypoints: f("keypoints.json"),
        }
    }
}

/// One RGB-D frame with per-pixel labels, instances and keypoint regions.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The camera that took it.
    pub camera: CameraIntrinsics,
    /// Colour image.
    pub rgb: RgbImage,
    /// Depth in millimetres (0 = none).
    pub depth: DepthImage,
    /// Affordance ids 0..=6 per pixel.
    pub label: LabelImage,
    /// Instance (tool) ids per pixel, 0 = none.
    pub instance: LabelImage,
    /// The ground-truth regions.
    pub regions: Vec<SampleRegion>,
}

fn check_size(
    path: &Path,
    what: &'static str,
    actual: (usize, usize),
    expected: (usize, usize),
) -> Result<()> {
    if actual != expected {
        return Err(DataError::SizeMismatch {
            path: path.to_owned(),
            what,
            actual,
            expected,
        });
    }
    Ok(())
}

/// The first pixel whose id exceeds `max`.
pub(crate) fn check_ids(label: &LabelImage, max: u8, path: &Path) -> Result<()> {
    let w = label.width();
    match label.as_array().iter().position(|&id| id > max) {
        Some(i) => Err(DataError::BadLabel {
            path: path.to_owned(),
            u: i % w.max(1),
            v: i / w.max(1),
            id: label.as_array().iter().nth(i).copied().unwrap_or(0),
            max,
        }),
        None => Ok(()),
    }
}

impl Sample {
    /// The index in [`Sample::regions`] of the region of `instance` with
    /// `affordance`.
    pub fn region_of(&self, instance: u8, affordance: Affordance) -> Option<usize> {
        self.regions
            .iter()
            .position(|r| r.instance == instance && r.affordance == affordance)
    }

    /// The index in [`Sample::regions`] of the region under pixel
    /// `(u, v)`: the one of the label image's affordance and the instance
    /// image's tool there. `None` on the background, outside the image, or
    /// where no region has that label and tool.
    pub fn region_at(&self, u: usize, v: usize) -> Option<usize> {
        let label = self.label.get(u, v)?;
        let instance = self.instance.get(u, v)?;
        Affordance::from_id(label)
            .ok()
            .and_then(|a| self.region_of(instance, a))
    }

    /// Writes the sample's five files into `dir` (which must exist).
    ///
    /// # Errors
    /// [`DataError::Core`] (writing or encoding a file). Every file is
    /// written atomically, so each is either whole or absent.
    pub fn write(&self, dir: &Path, id: &str) -> Result<()> {
        let p = SamplePaths::new(dir, id);
        self.rgb.write(&p.rgb)?;
        self.depth.write_png(&p.depth)?;
        self.label.write_png(&p.label)?;
        self.instance.write_png(&p.instance)?;
        let json = serde_json::to_string_pretty(&KeypointFile {
            regions: self.regions.clone(),
        })
        .map_err(|source| DataError::Json {
            path: p.keypoints.clone(),
            source,
        })?;
        affkp_core::write_bytes(&p.keypoints, (json + "\n").as_bytes())?;
        Ok(())
    }

    /// Reads sample `id` from `dir`, taken by `camera`.
    ///
    /// # Errors
    /// [`DataError::Core`] for a missing or undecodable image,
    /// [`DataError::SizeMismatch`] when an image's size differs from the
    /// camera's, [`DataError::BadLabel`] for ids above 6 in the label image,
    /// and the errors of [`parse_keypoints_json`].
    pub fn read(dir: &Path, id: &str, camera: &CameraIntrinsics) -> Result<Sample> {
        let p = SamplePaths::new(dir, id);
        let size = camera.size();
        let rgb = RgbImage::read(&p.rgb)?;
        check_size(&p.rgb, "RGB image", rgb.size(), size)?;
        let depth = DepthImage::read_png(&p.depth)?;
        check_size(&p.depth, "depth image", depth.size(), size)?;
        let label = LabelImage::read_png(&p.label)?;
        check_size(&p.label, "label image", label.size(), size)?;
        check_ids(&label, Affordance::COUNT as u8 - 1, &p.label)?;
        let instance = LabelImage::read_png(&p.instance)?;
        check_size(&p.instance, "instance image", instance.size(), size)?;
        let text = crate::error::read_text(&p.keypoints)?;
        let regions = parse_keypoints_json(&text, &p.keypoints)?;
        Ok(Sample {
            camera: *camera,
            rgb,
            depth,
            label,
            instance,
            regions,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: &str = "mem.json";

    #[test]
    fn keypoint_json_round_trips_and_is_a_region() {
        let text = r#"{"regions": [{"affordance": "wrap-grasp", "instance": 2, "symmetry": 1,
            "keypoints": [[0,0,1],[0.1,0,1],[0.05,0.02,1],[0.05,-0.02,1]], "points": 40, "tool": "cup",
            "unknown": "ignored"}]}"#;
        let r = parse_keypoints_json(text, Path::new(P)).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].affordance, Affordance::WrapGrasp);
        assert_eq!(r[0].symmetry, affkp_core::Symmetry::Swap12);
        assert_eq!(r[0].points, 40);
        let v = serde_json::to_value(&r[0]).unwrap();
        let region: Region = serde_json::from_value(v).unwrap();
        assert_eq!(region, r[0].to_region());
    }

    #[test]
    fn bad_keypoint_json_is_named() {
        let cases = [
            (
                r#"{"regions": [{"affordance": "hold", "instance": 1, "keypoints": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}]}"#,
                "hold",
            ),
            (
                r#"{"regions": [{"affordance": "cut", "instance": 0, "keypoints": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}]}"#,
                "instance",
            ),
            (
                r#"{"regions": [{"affordance": "background", "instance": 1, "keypoints": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}]}"#,
                "background",
            ),
            (
                r#"{"regions": [{"affordance": "cut", "instance": 1, "keypoints": [[0,0,0],[0,0,0],[0,0,0]]}]}"#,
                "mem.json",
            ),
            (
                r#"{"regions": [{"affordance": "cut", "instance": 1, "symmetry": 9, "keypoints": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}]}"#,
                "symmetry",
            ),
            ("{\"regions\": [", "mem.json"),
        ];
        for (text, needle) in cases {
            let e = parse_keypoints_json(text, Path::new(P))
                .unwrap_err()
                .to_string();
            assert!(e.contains(needle), "{e:?} should mention {needle}");
        }
    }

    #[test]
    fn split_lines() {
        let ids = parse_split("000001\n\n# comment\n  000002  \n", Path::new("s.txt")).unwrap();
        assert_eq!(ids, ["000001", "000002"]);
        let e = parse_split("ok\n../etc/passwd\n", Path::new("s.txt")).unwrap_err();
        assert!(matches!(e, DataError::Parse { line: 2, .. }), "{e}");
    }
}
