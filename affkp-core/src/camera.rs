//! Pinhole camera intrinsics (OpenCV convention: x right, y down, z forward).

use std::path::Path;

use nalgebra::{Point2, Point3};
use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};

/// Pinhole intrinsics of a depth camera, in pixels, and its image size.
///
/// Pixel `(u, v)` is column `u`, row `v`; the centre of pixel `(0, 0)` is at
/// `(0.0, 0.0)`, as in PVN3D's back-projection `x = (u - cx) z / fx`,
/// `y = (v - cy) z / fy`.
///
/// JSON form: `{"fx": 570.3, "fy": 570.3, "cx": 320.0, "cy": 240.0,
/// "width": 640, "height": 480}`; deserialising validates the values.
///
/// ```
/// use affkp_core::CameraIntrinsics;
/// use nalgebra::Point3;
/// let cam = CameraIntrinsics::umd_kinect();
/// let p = cam.backproject(100.0, 50.0, 0.8);
/// let uv = cam.project(&p).unwrap();
/// assert!((uv.x - 100.0).abs() < 1e-12 && (uv.y - 50.0).abs() < 1e-12);
/// assert!(cam.project(&Point3::new(0.0, 0.0, -1.0)).is_none());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawIntrinsics")]
pub struct CameraIntrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

#[derive(Deserialize)]
struct RawIntrinsics {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: u32,
    height: u32,
}

impl TryFrom<RawIntrinsics> for CameraIntrinsics {
    type Error = CoreError;
    fn try_from(r: RawIntrinsics) -> Result<Self> {
        CameraIntrinsics::new(r.fx, r.fy, r.cx, r.cy, r.width, r.height)
    }
}

impl CameraIntrinsics {
    /// Checked constructor.
    ///
    /// # Errors
    /// [`CoreError::InvalidIntrinsic`] when a focal length is not finite and
    /// positive or a principal point coordinate is not finite;
    /// [`CoreError::OutOfRange`] for a focal length outside
    /// [`crate::FOCAL_RANGE_PX`] or a principal point beyond
    /// [`crate::MAX_PRINCIPAL_POINT_PX`] (values that make every
    /// back-projected point overflow or vanish);
    /// [`CoreError::InvalidCameraSize`] for a zero width or height and
    /// [`CoreError::ImageTooLarge`] beyond [`crate::MAX_IMAGE_SIDE`] /
    /// [`crate::MAX_IMAGE_PIXELS`].
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Result<Self> {
        let cam = CameraIntrinsics {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// The UMD part-affordance data set's Kinect: f = 570.3, c = (320, 240),
    /// 640x480 (the Kinect default of the UMD authors' SRF code,
    /// `aalibash/SRFAff_v1`).
    pub const fn umd_kinect() -> Self {
        CameraIntrinsics {
            fx: 570.3,
            fy: 570.3,
            cx: 320.0,
            cy: 240.0,
            width: 640,
            height: 480,
        }
    }

    /// Checks the values (the fields are public, so a value built by hand may
    /// be invalid).
    ///
    /// # Errors
    /// As [`CameraIntrinsics::new`].
    pub fn validate(&self) -> Result<()> {
        let (f_min, f_max) = crate::limits::FOCAL_RANGE_PX;
        for (name, value) in [("fx", self.fx), ("fy", self.fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CoreError::InvalidIntrinsic {
                    name,
                    value,
                    positive: true,
                });
            }
            if !(f_min..=f_max).contains(&value) {
                return Err(CoreError::OutOfRange {
                    what: name,
                    value,
                    allowed: "1 to 1e6 pixels",
                });
            }
        }
        for (name, value) in [("cx", self.cx), ("cy", self.cy)] {
            if !value.is_finite() {
                return Err(CoreError::InvalidIntrinsic {
                    name,
                    value,
                    positive: false,
                });
            }
            if value.abs() > crate::limits::MAX_PRINCIPAL_POINT_PX {
                return Err(CoreError::OutOfRange {
                    what: name,
                    value,
                    allowed: "|c| <= 1e6 pixels",
                });
            }
        }
        if self.width == 0 || self.height == 0 {
            return Err(CoreError::InvalidCameraSize {
                width: self.width,
                height: self.height,
            });
        }
        crate::limits::check_image_size(
            "the camera image",
            u64::from(self.width),
            u64::from(self.height),
        )
    }

    /// Image size as `(width, height)`.
    pub const fn size(&self) -> (usize, usize) {
        (self.width as usize, self.height as usize)
    }

    /// Projects a camera-frame point (metres) to pixel coordinates `(u, v)`.
    /// `None` when the point is not in front of the camera (`z <= 0`) or not
    /// finite. The result may lie outside the image; see [`Self::contains`].
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) || p.z <= 0.0 {
            return None;
        }
        Some(Point2::new(
            self.fx * p.x / p.z + self.cx,
            self.fy * p.y / p.z + self.cy,
        ))
    }

    /// Back-projects pixel `(u, v)` with depth `z` (metres along the optical
    /// axis) to a camera-frame point.
    pub fn backproject(&self, u: f64, v: f64, z: f64) -> Point3<f64> {
        Point3::new((u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z)
    }

    /// Whether pixel coordinates fall inside the image (the pixel whose
    /// centre is nearest lies in `0..width` x `0..height`).
    pub fn contains(&self, uv: &Point2<f64>) -> bool {
        let (u, v) = (uv.x.round(), uv.y.round());
        u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64
    }

    /// Reads intrinsics from a JSON file in the form above.
    ///
    /// # Errors
    /// [`CoreError::Io`] when the file cannot be read, [`CoreError::Json`]
    /// when it is not valid JSON of that form or its values are invalid.
    pub fn from_json_file(path: impl AsRef<Path>) -> Result<Self> {
        crate::files::read_json(path)
    }

    /// Writes intrinsics as pretty JSON.
    ///
    /// # Errors
    /// [`CoreError::Write`] when the file cannot be written (atomically:
    /// a previous file stays whole).
    pub fn write_json_file(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::files::write_json(path, self)
    }
}

impl Default for CameraIntrinsics {
    /// The UMD Kinect ([`CameraIntrinsics::umd_kinect`]).
    fn default() -> Self {
        Self::umd_kinect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn invalid_values_are_named() {
        let bad = CameraIntrinsics::new(f64::NAN, 1.0, 0.0, 0.0, 10, 10);
        assert!(matches!(
            bad,
            Err(CoreError::InvalidIntrinsic { name: "fx", .. })
        ));
        let bad = CameraIntrinsics::new(1.0, -3.0, 0.0, 0.0, 10, 10);
        assert!(matches!(
            bad,
            Err(CoreError::InvalidIntrinsic { name: "fy", .. })
        ));
        let bad = CameraIntrinsics::new(1.0, 1.0, f64::INFINITY, 0.0, 10, 10);
        assert!(matches!(
            bad,
            Err(CoreError::InvalidIntrinsic { name: "cx", .. })
        ));
        let bad = CameraIntrinsics::new(1.0, 1.0, 0.0, 0.0, 0, 10);
        assert!(matches!(
            bad,
            Err(CoreError::InvalidCameraSize { width: 0, .. })
        ));
    }

    #[test]
    fn json_round_trip_and_validation() {
        let cam = CameraIntrinsics::umd_kinect();
        let json = serde_json::to_string(&cam).unwrap();
        assert_eq!(
            json,
            r#"{"fx":570.3,"fy":570.3,"cx":320.0,"cy":240.0,"width":640,"height":480}"#
        );
        assert_eq!(
            serde_json::from_str::<CameraIntrinsics>(&json).unwrap(),
            cam
        );
        let bad = r#"{"fx":0,"fy":570.3,"cx":320.0,"cy":240.0,"width":640,"height":480}"#;
        let err = serde_json::from_str::<CameraIntrinsics>(bad).unwrap_err();
        assert!(err.to_string().contains("fx"), "{err}");
    }

    #[test]
    fn principal_point_maps_to_axis() {
        let cam = CameraIntrinsics::umd_kinect();
        assert_eq!(
            cam.backproject(320.0, 240.0, 1.5),
            Point3::new(0.0, 0.0, 1.5)
        );
        // Hand-computed: u = 570.3 * 0.1 / 0.5 + 320 = 434.06
        let uv = cam.project(&Point3::new(0.1, -0.2, 0.5)).unwrap();
        assert!((uv.x - 434.06).abs() < 1e-9);
        assert!((uv.y - 11.88).abs() < 1e-9);
    }

    proptest! {
        #[test]
        fn project_backproject_round_trip(
            u in 0.0f64..640.0, v in 0.0f64..480.0, z in 0.05f64..10.0,
            fx in 100.0f64..2000.0, fy in 100.0f64..2000.0,
            cx in 0.0f64..640.0, cy in 0.0f64..480.0,
        ) {
            let cam = CameraIntrinsics::new(fx, fy, cx, cy, 640, 480).unwrap();
            let p = cam.backproject(u, v, z);
            prop_assert!((p.z - z).abs() == 0.0);
            let uv = cam.project(&p).unwrap();
            prop_assert!((uv.x - u).abs() < 1e-9 * (1.0 + u));
            prop_assert!((uv.y - v).abs() < 1e-9 * (1.0 + v));
            // and the other way round, from a point
            let q = cam.backproject(uv.x, uv.y, p.z);
            prop_assert!((q - p).norm() < 1e-9);
        }
    }
}
