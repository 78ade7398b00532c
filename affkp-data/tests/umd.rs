//! The UMD and AffKp layouts on tiny files written here (MAT-files built in
//! the level-5 layout, JPEG colour, 16-bit depth, keypoint text).

use std::path::Path;

use affkp_core::{Affordance, CameraIntrinsics, DepthImage, RgbImage, Symmetry};
use affkp_data::{
    DataError, SplitSide, UmdDataset, lift_keypoints, parse_keypoint_txt, parse_sym_flags,
    parse_umd_split, write_mat_u8,
};
use ndarray::Array2;

const W: usize = 16;
const H: usize = 12;

fn camera() -> CameraIntrinsics {
    CameraIntrinsics::new(14.0, 14.0, 8.0, 6.0, W as u32, H as u32).unwrap()
}

/// A frame whose UMD label is `(u + v) % 8` and depth `600 + u` mm.
fn write_frame(dir: &Path, tool: &str, frame: &str, compressed: bool) {
    let d = dir.join("tools").join(tool);
    std::fs::create_dir_all(&d).unwrap();
    let f = |s: &str| d.join(format!("{tool}_{frame}_{s}"));
    RgbImage::from_vec(W, H, vec![120; W * H * 3])
        .unwrap()
        .write(f("rgb.jpg"))
        .unwrap();
    let depth: Vec<u16> = (0..W * H).map(|i| 600 + (i % W) as u16).collect();
    DepthImage::from_vec(W, H, depth)
        .unwrap()
        .write_png(f("depth.png"))
        .unwrap();
    let label = Array2::from_shape_fn((H, W), |(v, u)| ((u + v) % 8) as u8);
    std::fs::write(f("label.mat"), write_mat_u8("gt_label", &label, compressed)).unwrap();
}

#[test]
fn reads_frames_splits_and_labels() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), "knife_01", "00000001", true);
    write_frame(dir.path(), "knife_01", "00000002", false);
    write_frame(dir.path(), "cup_03", "00000001", true);
    // An incomplete frame (no label) is not listed.
    std::fs::copy(
        dir.path().join("tools/cup_03/cup_03_00000001_rgb.jpg"),
        dir.path().join("tools/cup_03/cup_03_00000009_rgb.jpg"),
    )
    .unwrap();
    let umd = UmdDataset::open(dir.path()).unwrap();
    let names: Vec<String> = umd
        .frames()
        .iter()
        .map(|f| format!("{}/{}", f.tool, f.frame))
        .collect();
    assert_eq!(
        names,
        ["cup_03/00000001", "knife_01/00000001", "knife_01/00000002"]
    );
    assert_eq!(umd.frames()[0].category(), "cup");
    std::fs::write(
        dir.path().join("category_split.txt"),
        "1 knife_01\n2 cup_03\n",
    )
    .unwrap();
    let split = umd.read_split("category_split.txt").unwrap();
    assert_eq!(
        split,
        parse_umd_split("1 knife_01\n2 cup_03\n", Path::new("x")).unwrap()
    );
    assert!(matches!(
        umd.read_split("novel_split.txt"),
        Err(DataError::Io { .. })
    ));
    assert_eq!(umd.split(&split, SplitSide::Train).len(), 2);
    assert_eq!(umd.split(&split, SplitSide::Test)[0].tool, "cup_03");

    for frame in umd.frames() {
        let s = umd.read_frame(frame, &camera()).unwrap();
        for v in 0..H {
            for u in 0..W {
                let umd_id = ((u + v) % 8) as u8;
                let ours = [0u8, 1, 2, 3, 4, 5, 0, 6][umd_id as usize];
                assert_eq!(s.label.get(u, v), Some(ours));
                assert_eq!(s.instance.get(u, v), Some(u8::from(ours > 0)));
                assert_eq!(s.depth.get(u, v), Some(600 + u as u16));
            }
        }
    }
    // Opening `tools/` itself works too.
    assert_eq!(
        UmdDataset::open(dir.path().join("tools"))
            .unwrap()
            .frames()
            .len(),
        3
    );
}

#[test]
fn broken_umd_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), "bowl_02", "00000005", true);
    let umd = UmdDataset::open(dir.path()).unwrap();
    let frame = &umd.frames()[0];
    let mat = frame.label_path();
    let bytes = std::fs::read(&mat).unwrap();
    std::fs::write(&mat, &bytes[..bytes.len() - 10]).unwrap();
    let e = umd.read_frame(frame, &camera()).unwrap_err();
    assert!(
        matches!(e, DataError::Mat { .. }) && e.to_string().contains("label.mat"),
        "{e}"
    );
    std::fs::write(&mat, b"MATLAB 7.3 MAT-file, HDF5").unwrap();
    assert!(matches!(
        umd.read_frame(frame, &camera()),
        Err(DataError::Mat { .. })
    ));
    std::fs::write(&mat, &bytes).unwrap();
    let small = CameraIntrinsics::new(14.0, 14.0, 8.0, 6.0, 8, 6).unwrap();
    assert!(matches!(
        umd.read_frame(frame, &small),
        Err(DataError::SizeMismatch { .. })
    ));
    assert!(matches!(
        UmdDataset::open(dir.path().join("missing")),
        Err(DataError::Io { .. })
    ));
}

#[test]
fn affkp_keypoints_lift_onto_the_depth() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), "spoon_01", "00000001", false);
    let umd = UmdDataset::open(dir.path()).unwrap();
    let s = umd.read_frame(&umd.frames()[0], &camera()).unwrap();
    let text = "grasp\n1 1\n5 1\n3 0\n3 2\n3 1\nscoop\n10 5\n14 5\n12 3\n12 7\n12 5\n";
    let path = Path::new("spoon_01_00000001_keypoint.txt");
    let kp2d = parse_keypoint_txt(text, path).unwrap();
    let sym = parse_sym_flags("grasp 2\nscoop 2\n", Path::new("f.txt")).unwrap();
    // Make the scoop's kp3 (12, 3) fall on missing depth.
    let mut d = s.depth.clone().into_array();
    d[[3, 12]] = 0;
    let depth = DepthImage::from_array(d);
    let lifted = lift_keypoints(&kp2d, &depth, &camera(), &sym, 0, path).unwrap();
    assert_eq!(lifted.regions.len(), 1);
    assert_eq!(lifted.invalid.len(), 1);
    assert_eq!(
        (lifted.invalid[0].affordance, lifted.invalid[0].keypoint),
        (Affordance::Scoop, 3)
    );
    let g = &lifted.regions[0];
    assert_eq!(
        (g.affordance, g.symmetry),
        (Affordance::Grasp, Symmetry::Swap34)
    );
    // kp2 at (5, 1): z = 605 mm, x = (5 - 8) * 0.605 / 14, y = (1 - 6) * 0.605 / 14.
    let k2 = g.keypoints.0[1];
    assert!((k2.z - 0.605).abs() < 1e-12);
    assert!(
        (k2.x - (-3.0 * 0.605 / 14.0)).abs() < 1e-12
            && (k2.y - (-5.0 * 0.605 / 14.0)).abs() < 1e-12
    );
    // With a 1-pixel search the scoop keypoint takes a neighbour's depth.
    let near = lift_keypoints(&kp2d, &depth, &camera(), &sym, 1, path).unwrap();
    assert_eq!((near.regions.len(), near.invalid.len()), (2, 0));
    // Outside the image: a typed error naming the file and keypoint.
    let outside = parse_keypoint_txt("cut\n1 1\n2 2\n3 3\n16 3\n2 2\n", path).unwrap();
    let e = lift_keypoints(&outside, &depth, &camera(), &[], 0, path).unwrap_err();
    assert!(
        matches!(e, DataError::KeypointOutsideImage { index: 4, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("keypoint.txt"));
}

#[test]
fn frame_with_keypoints_has_lifted_regions() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), "mug_04", "00000002", true);
    let umd = UmdDataset::open(dir.path()).unwrap();
    let frame = &umd.frames()[0];
    let kp = dir.path().join("mug_04_00000002_keypoint.txt");
    std::fs::write(
        &kp,
        "contain\n2 2\n6 2\n4 0\n4 4\n4 2\nwgrasp\n1 1\n1 1\n1 1\n1 1\n1 1\n",
    )
    .unwrap();
    let sym = dir.path().join("mug_04_00000002_func_sym_flag.txt");
    std::fs::write(&sym, "contain 3\n").unwrap();
    let (s, invalid) =
        affkp_data::read_umd_frame_with_keypoints(frame, &camera(), &kp, Some(&sym), 0).unwrap();
    assert!(invalid.is_empty());
    assert_eq!(s.regions.len(), 2);
    let contain = &s.regions[0];
    assert_eq!(
        (contain.affordance, contain.symmetry),
        (Affordance::Contain, Symmetry::Both)
    );
    // UMD id 4 (contain) sits where (u + v) % 8 == 4: count by hand.
    let expected = (0..H)
        .flat_map(|v| (0..W).map(move |u| (u + v) % 8))
        .filter(|&id| id == 4)
        .count();
    assert_eq!(contain.points, expected);
    assert_eq!(contain.tool.as_deref(), Some("mug"));
    // kp1 at pixel (2, 2): depth 602 mm.
    assert!((contain.keypoints.0[0].z - 0.602).abs() < 1e-12);
    std::fs::write(&kp, "contain\n2 2\n").unwrap();
    let e = affkp_data::read_umd_frame_with_keypoints(frame, &camera(), &kp, None, 0).unwrap_err();
    assert!(
        matches!(e, DataError::Parse { line: 1, .. }) && e.to_string().contains("keypoint.txt"),
        "{e}"
    );
}
