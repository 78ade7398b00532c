//! The UMD part-affordance data set on disk (Myers et al., "Affordance
//! Detection of Tool Parts from Geometric Features", ICRA 2015; label ids
//! as in the authors' `aalibash/SRFAff_v1`, `label_classes.m`: 0
//! background, 1 grasp, 2 cut, 3 scoop, 4 contain, 5 pound, 6 support,
//! 7 wrap-grasp): `tools/<cat>_<NN>/<cat>_<NN>_<frame>_rgb.jpg`,
//! `..._depth.png` (16-bit mm), `..._label.mat` (`gt_label`, UMD ids), and
//! the split files `category_split.txt` / `novel_split.txt` with lines
//! `<1|2> <tool>` (1 train, 2 test).

use std::path::{Path, PathBuf};

use affkp_core::{CameraIntrinsics, DepthImage, LabelImage, RgbImage};

use crate::error::{DataError, Result};
use crate::mat::read_umd_label;
use crate::sample::Sample;
use crate::umdgt::{InvalidKeypoint, lift_keypoints, parse_keypoint_txt, parse_sym_flags};

/// One frame of a UMD tool folder.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct UmdFrame {
    /// The tool, e.g. `knife_01`.
    pub tool: String,
    /// The frame number as written in the file name, e.g. `00000001`.
    pub frame: String,
    /// Folder of the tool.
    pub dir: PathBuf,
}

impl UmdFrame {
    /// The tool's category, e.g. `knife` for `knife_01`.
    pub fn category(&self) -> &str {
        self.tool.rsplit_once('_').map_or(&self.tool, |(c, _)| c)
    }

    fn file(&self, suffix: &str) -> PathBuf {
        self.dir
            .join(format!("{}_{}_{suffix}", self.tool, self.frame))
    }

    /// `<tool>_<frame>_rgb.jpg`.
    pub fn rgb_path(&self) -> PathBuf {
        self.file("rgb.jpg")
    }

    /// `<tool>_<frame>_depth.png`.
    pub fn depth_path(&self) -> PathBuf {
        self.file("depth.png")
    }

    /// `<tool>_<frame>_label.mat`.
    pub fn label_path(&self) -> PathBuf {
        self.file("label.mat")
    }
}

/// Which side of a UMD split a tool is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplitSide {
    /// `1` in the split file.
    Train,
    /// `2` in the split file.
    Test,
}

/// Parses `category_split.txt` / `novel_split.txt`: `<1|2> <tool>` lines.
///
/// # Errors
/// [`DataError::Parse`] naming the line for anything else.
pub fn parse_umd_split(text: &str, path: &Path) -> Result<Vec<(SplitSide, String)>> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let side = match f[..] {
            [] => continue,
            ["1", _] => SplitSide::Train,
            ["2", _] => SplitSide::Test,
            _ => {
                return Err(DataError::parse(
                    path,
                    n + 1,
                    format!("expected `<1|2> <tool>`, got {:?}", line.trim()),
                ));
            }
        };
        out.push((side, f[1].to_owned()));
    }
    Ok(out)
}

/// A UMD data set folder: every complete frame (rgb, depth and label
/// present) under its `tools/` folder, in name order.
#[derive(Clone, Debug)]
pub struct UmdDataset {
    root: PathBuf,
    frames: Vec<UmdFrame>,
}

impl UmdDataset {
    /// Scans `root` (the folder holding `tools/`, or `tools/` itself).
    ///
    /// # Errors
    /// [`DataError::Io`] when a folder cannot be listed.
    pub fn open(root: impl AsRef<Path>) -> Result<Self> {
        let root = root.as_ref().to_owned();
        let tools = if root.join("tools").is_dir() {
            root.join("tools")
        } else {
            root.clone()
        };
        let list = |p: &Path| std::fs::read_dir(p).map_err(|e| DataError::io(p, e));
        let mut frames = Vec::new();
        for entry in list(&tools)? {
            let dir = entry.map_err(|e| DataError::io(&tools, e))?.path();
            let Some(tool) = dir.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
                continue;
            };
            if !dir.is_dir() {
                continue;
            }
            for f in list(&dir)? {
                let f = f.map_err(|e| DataError::io(&dir, e))?.path();
                let Some(name) = f.file_name().and_then(|n| n.to_str()) else {
                    continue;
                };
                let Some(frame) = name
                    .strip_prefix(&format!("{tool}_"))
                    .and_then(|r| r.strip_suffix("_rgb.jpg"))
                else {
                    continue;
                };
                let fr = UmdFrame {
                    tool: tool.clone(),
                    frame: frame.to_owned(),
                    dir: dir.clone(),
                };
                if fr.depth_path().is_file() && fr.label_path().is_file() {
                    frames.push(fr);
                }
            }
        }
        frames.sort();
        Ok(UmdDataset { root, frames })
    }

    /// The folder it was opened at.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Every complete frame.
    pub fn frames(&self) -> &[UmdFrame] {
        &self.frames
    }

    /// Reads a split file of the data set, e.g. `category_split.txt` or
    /// `novel_split.txt`, from the folder it was opened at (or its parent
    /// when that is `tools/`).
    ///
    /// # Errors
    /// [`DataError::Io`] when the file is missing; [`DataError::Parse`].
    pub fn read_split(&self, file_name: &str) -> Result<Vec<(SplitSide, String)>> {
        let mut p = self.root.join(file_name);
        if !p.is_file()
            && let Some(parent) = self.root.parent()
        {
            p = parent.join(file_name);
        }
        let text = crate::error::read_text(&p)?;
        parse_umd_split(&text, &p)
    }

    /// The frames of the tools on `side` of a split file's entries.
    pub fn split(&self, entries: &[(SplitSide, String)], side: SplitSide) -> Vec<&UmdFrame> {
        self.frames
            .iter()
            .filter(|f| entries.iter().any(|(s, t)| *s == side && *t == f.tool))
            .collect()
    }

    /// Reads a frame as a [`Sample`]: labels mapped to our ids, instance
    /// image 1 wherever the label is foreground (UMD frames show one tool),
    /// no keypoint regions (see [`crate::lift_keypoints`]).
    ///
    /// # Errors
    /// Image and MAT-file errors naming the file; [`DataError::SizeMismatch`]
    /// when the images differ in size from `camera`.
    pub fn read_frame(&self, frame: &UmdFrame, camera: &CameraIntrinsics) -> Result<Sample> {
        read_umd_frame(frame, camera)
    }
}

/// Reads a UMD frame with AffKp's 2-D keypoints (`keypoint_txt`, and the
/// optional `*_func_sym_flag.txt`) lifted to 3-D by [`lift_keypoints`] with
/// the frame's depth (nearest valid depth within `search_px`). Each lifted
/// region's `points` is its label's pixel count; regions with a keypoint
/// without depth are left out and returned as the second value.
///
/// # Errors
/// As [`read_umd_frame`], and the parse and lifting errors naming the
/// keypoint file.
pub fn read_umd_frame_with_keypoints(
    frame: &UmdFrame,
    camera: &CameraIntrinsics,
    keypoint_txt: &Path,
    sym_flags: Option<&Path>,
    search_px: usize,
) -> Result<(Sample, Vec<InvalidKeypoint>)> {
    let mut sample = read_umd_frame(frame, camera)?;
    let read = |p: &Path| crate::error::read_text(p);
    let kp2d = parse_keypoint_txt(&read(keypoint_txt)?, keypoint_txt)?;
    let sym = match sym_flags {
        Some(p) => parse_sym_flags(&read(p)?, p)?,
        None => Vec::new(),
    };
    let lifted = lift_keypoints(&kp2d, &sample.depth, camera, &sym, search_px, keypoint_txt)?;
    sample.regions = lifted.regions;
    for r in &mut sample.regions {
        r.points = sample
            .label
            .as_array()
            .iter()
            .filter(|&&l| l == r.affordance.id())
            .count();
        r.tool = Some(frame.category().to_owned());
    }
    Ok((sample, lifted.invalid))
}

/// Reads one UMD frame; see [`UmdDataset::read_frame`].
///
/// # Errors
/// As [`UmdDataset::read_frame`].
pub fn read_umd_frame(frame: &UmdFrame, camera: &CameraIntrinsics) -> Result<Sample> {
    let size = camera.size();
    let check = |path: PathBuf, what, actual: (usize, usize)| {
        if actual == size {
            Ok(())
        } else {
            Err(DataError::SizeMismatch {
                path,
                what,
                actual,
                expected: size,
            })
        }
    };
    let rgb = RgbImage::read(frame.rgb_path())?;
    check(frame.rgb_path(), "RGB image", rgb.size())?;
    let depth = DepthImage::read_png(frame.depth_path())?;
    check(frame.depth_path(), "depth image", depth.size())?;
    let label = read_umd_label(frame.label_path())?;
    check(frame.label_path(), "gt_label", label.size())?;
    let instance = LabelImage::from_array(label.as_array().mapv(|l| u8::from(l > 0)));
    Ok(Sample {
        camera: *camera,
        rgb,
        depth,
        label,
        instance,
        regions: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_lines() {
        let s = parse_umd_split("1 knife_01\n2 cup_03\n\n", Path::new("s")).unwrap();
        assert_eq!(
            s,
            vec![
                (SplitSide::Train, "knife_01".into()),
                (SplitSide::Test, "cup_03".into())
            ]
        );
        assert!(matches!(
            parse_umd_split("3 knife_01\n", Path::new("s")),
            Err(DataError::Parse { line: 1, .. })
        ));
        assert!(parse_umd_split("1\n", Path::new("s")).is_err());
    }

    #[test]
    fn category_of_tool() {
        let f = UmdFrame {
            tool: "turner_12".into(),
            frame: "00000001".into(),
            dir: PathBuf::new(),
        };
        assert_eq!(f.category(), "turner");
        assert_eq!(f.rgb_path(), PathBuf::from("turner_12_00000001_rgb.jpg"));
    }
}
