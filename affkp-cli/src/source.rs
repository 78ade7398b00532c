//! Data folders for `train` and `eval`: our layout (what `affkp synth`
//! writes) or the UMD part-affordance layout, behind one list of samples.

use std::path::PathBuf;

use affkp_core::CameraIntrinsics;
use affkp_data::{
    Dataset, Sample, Split, SplitSide, UmdDataset, UmdFrame, read_umd_frame_with_keypoints,
};
use anyhow::{Context, Result, bail};

/// Which split of a folder to read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    /// The training split (`train.txt`; UMD: side 1 of `category_split.txt`).
    Train,
    /// The test split (`test.txt`; UMD: side 2).
    Test,
    /// Every sample.
    All,
}

/// One sample of some folder.
#[derive(Clone, Debug)]
pub enum Item {
    /// Sample `index` of our layout.
    Ours {
        /// The data set.
        set: usize,
        /// Index into it.
        index: usize,
    },
    /// A UMD frame.
    Umd {
        /// The data set.
        set: usize,
        /// The frame.
        frame: UmdFrame,
    },
}

/// The folders and their samples.
pub struct Sources {
    ours: Vec<Dataset>,
    umd: Vec<UmdDataset>,
    /// Every sample, in folder order.
    pub items: Vec<Item>,
}

/// The UMD Kinect camera (f = 570.3, c = (320, 240), 640x480).
fn umd_camera() -> Result<CameraIntrinsics> {
    Ok(CameraIntrinsics::new(570.3, 570.3, 320.0, 240.0, 640, 480)?)
}

impl Sources {
    /// Opens every folder: one with `camera.json` is our layout, one with
    /// `tools/` (or named `tools`) the UMD layout.
    pub fn open(dirs: &[PathBuf], split: SplitArg) -> Result<Self> {
        let mut s = Sources {
            ours: Vec::new(),
            umd: Vec::new(),
            items: Vec::new(),
        };
        for dir in dirs {
            if dir.join("camera.json").is_file() {
                let sp = match split {
                    SplitArg::Train => Split::Train,
                    SplitArg::Test => Split::Test,
                    SplitArg::All => Split::All,
                };
                let set = Dataset::open(dir, sp)
                    .with_context(|| format!("opening the data set {}", dir.display()))?;
                let k = s.ours.len();
                s.items
                    .extend((0..set.len()).map(|index| Item::Ours { set: k, index }));
                s.ours.push(set);
            } else if dir.join("tools").is_dir() || dir.file_name().is_some_and(|n| n == "tools") {
                let set = UmdDataset::open(dir)
                    .with_context(|| format!("opening the UMD folder {}", dir.display()))?;
                let k = s.umd.len();
                let frames: Vec<UmdFrame> = match (split, set.read_split("category_split.txt")) {
                    (SplitArg::All, _) | (_, Err(_)) => set.frames().to_vec(),
                    (side, Ok(entries)) => {
                        let side = if side == SplitArg::Train {
                            SplitSide::Train
                        } else {
                            SplitSide::Test
                        };
                        set.split(&entries, side).into_iter().cloned().collect()
                    }
                };
                s.items
                    .extend(frames.into_iter().map(|frame| Item::Umd { set: k, frame }));
                s.umd.push(set);
            } else {
                bail!(
                    "{}: not a data folder (expected camera.json + train.txt/test.txt as `affkp synth` writes, or a UMD folder with tools/)",
                    dir.display()
                );
            }
        }
        Ok(s)
    }

    /// A name for an item (its path stem), for messages and reports.
    pub fn name(&self, item: &Item) -> String {
        match item {
            Item::Ours { set, index } => {
                let d = &self.ours[*set];
                d.root().join(&d.ids()[*index]).display().to_string()
            }
            Item::Umd { frame, .. } => frame
                .dir
                .join(format!("{}_{}", frame.tool, frame.frame))
                .display()
                .to_string(),
        }
    }

    /// Reads an item. UMD frames take AffKp's keypoints from
    /// `<tool>_<frame>_keypoint.txt` beside them when present (else they
    /// have no regions and train segmentation only).
    pub fn read(&self, item: &Item) -> Result<Sample> {
        match item {
            Item::Ours { set, index } => Ok(self.ours[*set].sample(*index)?),
            Item::Umd { set, frame } => {
                let _ = &self.umd[*set];
                let camera = umd_camera()?;
                let kp = frame
                    .dir
                    .join(format!("{}_{}_keypoint.txt", frame.tool, frame.frame));
                if kp.is_file() {
                    let sym = frame
                        .dir
                        .join(format!("{}_{}_func_sym_flag.txt", frame.tool, frame.frame));
                    let sym = sym.is_file().then_some(sym);
                    let (sample, _) =
                        read_umd_frame_with_keypoints(frame, &camera, &kp, sym.as_deref(), 5)?;
                    Ok(sample)
                } else {
                    Ok(affkp_data::read_umd_frame(frame, &camera)?)
                }
            }
        }
    }
}
