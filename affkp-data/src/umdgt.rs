//! AffKp's UMDGT keypoint annotations (`ivalab/AffKpNet`,
//! `encoding/datasets/umd.py`): `*_keypoint.txt` files with blocks of an
//! affordance-name line and five `x y` pixel lines (kp1..kp4, then the
//! centre kp5), `*_func_sym_flag.txt` files with `<affordance> <flag>`
//! lines, and split lines `img<TAB>mask<TAB>keypoints`. The 2-D keypoints
//! are lifted to 3-D with the depth image; the centre keypoint is dropped,
//! as UMDKP does.

use std::path::{Path, PathBuf};

use affkp_core::{Affordance, CameraIntrinsics, DepthImage, Keypoints, Symmetry};
use nalgebra::Point3;

use crate::error::{DataError, Result};
use crate::sample::SampleRegion;

/// One annotated region of a `*_keypoint.txt` file: its affordance and the
/// five pixel keypoints `(x, y)` = (column, row).
#[derive(Clone, Debug, PartialEq)]
pub struct Keypoints2d {
    /// The region's affordance.
    pub affordance: Affordance,
    /// kp1..kp5 in pixels; kp5 is the centre.
    pub pixels: [[f64; 2]; 5],
}

/// Parses an affordance name as AffKp writes it (`wgrasp` for wrap-grasp)
/// or as [`Affordance`]'s `FromStr` accepts it.
fn affordance_name(name: &str) -> Option<Affordance> {
    match name.trim().to_ascii_lowercase().as_str() {
        "wgrasp" => Some(Affordance::WrapGrasp),
        other => other.parse().ok(),
    }
}

/// Parses a `*_keypoint.txt` document; `path` names it in errors.
///
/// # Errors
/// [`DataError::Parse`] with the line number for an unknown or background
/// affordance name, a block with fewer than five point lines, or a point
/// line that is not two finite numbers.
pub fn parse_keypoint_txt(text: &str, path: &Path) -> Result<Vec<Keypoints2d>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let mut out = Vec::new();
    while let Some((n, name)) = lines.next() {
        let affordance = affordance_name(name)
            .filter(|a| a.is_foreground())
            .ok_or_else(|| {
                DataError::parse(
                    path,
                    n + 1,
                    format!("unknown affordance name {:?}", name.trim()),
                )
            })?;
        let mut pixels = [[0.0; 2]; 5];
        for (j, px) in pixels.iter_mut().enumerate() {
            let (m, line) = lines.next().ok_or_else(|| {
                DataError::parse(
                    path,
                    n + 1,
                    format!("{affordance} block ends after {j} of 5 keypoints"),
                )
            })?;
            let nums: Vec<f64> = line
                .split_whitespace()
                .map(|t| t.parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| {
                    DataError::parse(
                        path,
                        m + 1,
                        format!("expected two numbers, got {:?}", line.trim()),
                    )
                })?;
            match nums[..] {
                [x, y] if x.is_finite() && y.is_finite() => *px = [x, y],
                _ => {
                    return Err(DataError::parse(
                        path,
                        m + 1,
                        format!("expected two finite numbers, got {:?}", line.trim()),
                    ));
                }
            }
        }
        out.push(Keypoints2d { affordance, pixels });
    }
    Ok(out)
}

/// Parses a `*_func_sym_flag.txt` document: `<affordance> <flag 0..3>` lines.
///
/// # Errors
/// [`DataError::Parse`] with the line number for an unknown name or a flag
/// that is not 0..=3.
pub fn parse_sym_flags(text: &str, path: &Path) -> Result<Vec<(Affordance, Symmetry)>> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let parts: Vec<&str> = line.split_whitespace().collect();
        match parts[..] {
            [] => continue,
            [name, flag] => {
                let a = affordance_name(name).ok_or_else(|| {
                    DataError::parse(path, n + 1, format!("unknown affordance name {name:?}"))
                })?;
                let s = flag
                    .parse::<u8>()
                    .ok()
                    .and_then(|f| Symmetry::from_flag(f).ok())
                    .ok_or_else(|| {
                        DataError::parse(path, n + 1, format!("bad symmetry flag {flag:?} (0..=3)"))
                    })?;
                out.push((a, s));
            }
            _ => {
                return Err(DataError::parse(
                    path,
                    n + 1,
                    format!("expected `<affordance> <flag>`, got {:?}", line.trim()),
                ));
            }
        }
    }
    Ok(out)
}

/// Parses an AffKp split file: `image<TAB>mask<TAB>keypoints` per line
/// (paths relative to the data set root).
///
/// # Errors
/// [`DataError::Parse`] for a line without three tab-separated fields.
pub fn parse_affkp_split(text: &str, path: &Path) -> Result<Vec<[PathBuf; 3]>> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('\t').map(str::trim).collect();
        match f[..] {
            [a, b, c] if !a.is_empty() && !b.is_empty() && !c.is_empty() => {
                out.push([a.into(), b.into(), c.into()])
            }
            _ => {
                return Err(DataError::parse(
                    path,
                    n + 1,
                    "expected image<TAB>mask<TAB>keypoints",
                ));
            }
        }
    }
    Ok(out)
}

/// A keypoint that fell on a pixel without depth (none within the search
/// radius).
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidKeypoint {
    /// Index of the region in the parsed file.
    pub region: usize,
    /// The region's affordance.
    pub affordance: Affordance,
    /// 1-based keypoint number.
    pub keypoint: usize,
    /// The pixel `(x, y)`.
    pub pixel: [f64; 2],
}

/// The result of lifting 2-D annotations to 3-D.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Lifted {
    /// Regions whose four keypoints all found depth (instance 1: UMD frames
    /// show one tool).
    pub regions: Vec<SampleRegion>,
    /// Keypoints without depth; their regions are not in `regions`.
    pub invalid: Vec<InvalidKeypoint>,
}

/// Lifts kp1..kp4 of each region to the camera frame with the depth image
/// (`x = (u - cx) z / fx`, `y = (v - cy) z / fy`, as PVN3D back-projects),
/// dropping the centre kp5. Where the keypoint's pixel has no depth, the
/// nearest pixel with depth within `search_px` pixels is used (the surface
/// point UMDKP moves it to); without one the keypoint is reported in
/// [`Lifted::invalid`]. `symmetry` gives each affordance's flag (none by
/// default).
///
/// # Errors
/// [`DataError::SizeMismatch`] when the depth image differs from the
/// camera; [`DataError::KeypointOutsideImage`] for a keypoint (any of the
/// five) outside the image.
pub fn lift_keypoints(
    regions: &[Keypoints2d],
    depth: &DepthImage,
    camera: &CameraIntrinsics,
    symmetry: &[(Affordance, Symmetry)],
    search_px: usize,
    path: &Path,
) -> Result<Lifted> {
    let (w, h) = depth.size();
    if (w, h) != camera.size() {
        return Err(DataError::SizeMismatch {
            path: path.to_owned(),
            what: "depth image",
            actual: (w, h),
            expected: camera.size(),
        });
    }
    let mut out = Lifted::default();
    for (i, r) in regions.iter().enumerate() {
        for (j, &[x, y]) in r.pixels.iter().enumerate() {
            if !(x >= -0.5 && y >= -0.5 && x < w as f64 - 0.5 && y < h as f64 - 0.5) {
                return Err(DataError::KeypointOutsideImage {
                    path: path.to_owned(),
                    affordance: r.affordance.name().into(),
                    index: j + 1,
                    u: x,
                    v: y,
                    width: w,
                    height: h,
                });
            }
        }
        let mut pts = [Point3::origin(); 4];
        let mut ok = true;
        for (j, &[x, y]) in r.pixels[..4].iter().enumerate() {
            match nearest_depth(depth, x.round() as usize, y.round() as usize, search_px) {
                Some(mm) => pts[j] = camera.backproject(x, y, mm as f64 / 1000.0),
                None => {
                    ok = false;
                    out.invalid.push(InvalidKeypoint {
                        region: i,
                        affordance: r.affordance,
                        keypoint: j + 1,
                        pixel: [x, y],
                    });
                }
            }
        }
        if ok {
            let sym = symmetry
                .iter()
                .find(|(a, _)| *a == r.affordance)
                .map(|(_, s)| *s)
                .unwrap_or_default();
            out.regions.push(SampleRegion::new(
                affkp_core::GtRegion {
                    affordance: r.affordance,
                    keypoints: Keypoints::new(pts),
                    symmetry: sym,
                },
                1,
                0,
            ));
        }
    }
    Ok(out)
}

/// The depth of the nearest valid pixel within a square of `radius`
/// (Euclidean distance, ties to the first in row order).
fn nearest_depth(depth: &DepthImage, u: usize, v: usize, radius: usize) -> Option<u16> {
    let mut best: Option<(usize, u16)> = None;
    // A radius beyond the image adds nothing (and must not overflow).
    let r = radius.min(depth.width().max(depth.height())) as isize;
    for dv in -r..=r {
        for du in -r..=r {
            let (uu, vv) = (u as isize + du, v as isize + dv);
            if uu < 0 || vv < 0 {
                continue;
            }
            if let Some(mm) = depth.get(uu as usize, vv as usize).filter(|&m| m > 0) {
                let d2 = (du * du + dv * dv) as usize;
                if best.is_none_or(|(b, _)| d2 < b) {
                    best = Some((d2, mm));
                }
            }
        }
    }
    best.map(|(_, mm)| mm)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: &str = "k.txt";

    #[test]
    fn parses_blocks_and_names() {
        let text =
            "grasp\n10 20\n11 21\n12 22\n13 23\n11.5 21.5\nwgrasp\n1 2\n3 4\n5 6\n7 8\n4 5\n\n";
        let r = parse_keypoint_txt(text, Path::new(P)).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].affordance, Affordance::Grasp);
        assert_eq!(r[0].pixels[4], [11.5, 21.5]);
        assert_eq!(r[1].affordance, Affordance::WrapGrasp);
        assert_eq!(r[1].pixels[3], [7.0, 8.0]);
    }

    #[test]
    fn bad_text_names_the_line() {
        let cases = [
            ("hold\n1 2\n", 1, "hold"),
            ("cut\n1 2\n3 4\n", 1, "after 2"),
            ("cut\n1 2\n3 x\n", 3, "two numbers"),
            ("cut\n1 2\n3 4 5\n", 3, "two"),
            ("cut\n1 2\n3 NaN\n", 3, "finite"),
            ("background\n", 1, "background"),
        ];
        for (text, line, needle) in cases {
            match parse_keypoint_txt(text, Path::new(P)) {
                Err(DataError::Parse {
                    line: l, reason, ..
                }) => {
                    assert_eq!(l, line, "{text:?}");
                    assert!(reason.contains(needle), "{reason:?} vs {needle}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn symmetry_and_split_files() {
        let s = parse_sym_flags("grasp 2\n\ncontain 3\nwgrasp 1\n", Path::new(P)).unwrap();
        assert_eq!(
            s,
            vec![
                (Affordance::Grasp, Symmetry::Swap34),
                (Affordance::Contain, Symmetry::Both),
                (Affordance::WrapGrasp, Symmetry::Swap12)
            ]
        );
        assert!(matches!(
            parse_sym_flags("grasp 4\n", Path::new(P)),
            Err(DataError::Parse { line: 1, .. })
        ));
        assert!(matches!(
            parse_sym_flags("grasp\n", Path::new(P)),
            Err(DataError::Parse { line: 1, .. })
        ));
        let sp = parse_affkp_split("a.jpg\ta.png\ta.txt\n", Path::new(P)).unwrap();
        assert_eq!(sp[0][2], PathBuf::from("a.txt"));
        assert!(parse_affkp_split("a.jpg a.png a.txt\n", Path::new(P)).is_err());
    }

    #[test]
    fn lifting_by_hand() {
        // 8x6 camera, f = 4, c = (4, 3); depth 500 mm everywhere but (1, 1).
        let cam = CameraIntrinsics::new(4.0, 4.0, 4.0, 3.0, 8, 6).unwrap();
        let mut d = ndarray::Array2::<u16>::from_elem((6, 8), 500);
        d[[1, 1]] = 0;
        let depth = DepthImage::from_array(d);
        let r = Keypoints2d {
            affordance: Affordance::Cut,
            pixels: [[0.0, 0.0], [6.0, 3.0], [4.0, 5.0], [1.0, 1.0], [3.0, 3.0]],
        };
        let strict =
            lift_keypoints(std::slice::from_ref(&r), &depth, &cam, &[], 0, Path::new(P)).unwrap();
        assert!(strict.regions.is_empty());
        assert_eq!(
            strict.invalid,
            vec![InvalidKeypoint {
                region: 0,
                affordance: Affordance::Cut,
                keypoint: 4,
                pixel: [1.0, 1.0]
            }]
        );
        let near = lift_keypoints(
            std::slice::from_ref(&r),
            &depth,
            &cam,
            &[(Affordance::Cut, Symmetry::Swap34)],
            1,
            Path::new(P),
        )
        .unwrap();
        let k = near.regions[0].keypoints;
        // (0,0) at 0.5 m: x = (0-4)*0.5/4 = -0.5, y = (0-3)*0.5/4 = -0.375.
        assert_eq!(k.0[0], Point3::new(-0.5, -0.375, 0.5));
        assert_eq!(k.0[1], Point3::new(0.25, 0.0, 0.5));
        assert_eq!(k.0[3], Point3::new(-0.375, -0.25, 0.5));
        assert_eq!(near.regions[0].symmetry, Symmetry::Swap34);
        let far = lift_keypoints(
            std::slice::from_ref(&r),
            &depth,
            &cam,
            &[],
            usize::MAX,
            Path::new(P),
        )
        .unwrap();
        assert_eq!(far.regions.len(), 1, "any radius is safe");
        let mut out = r.clone();
        out.pixels[4] = [8.0, 1.0];
        match lift_keypoints(&[out], &depth, &cam, &[], 0, Path::new(P)) {
            Err(DataError::KeypointOutsideImage { index: 5, .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
