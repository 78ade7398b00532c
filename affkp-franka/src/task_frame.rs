//! Affordance frames as the tasks read them: affkp-frames'
//! [`AffordanceFrame`], taken as it is (no conversion, no JSON round trip).
//!
//! A frame read from JSON (what `affkp frames` prints and `affkp plan`
//! reads) has the form `{"affordance": "grasp", "origin": [x,y,z],
//! "rotation": [[r00,r01,r02],[r10,r11,r12],[r20,r21,r22]], "quaternion":
//! [x,y,z,w], ...extras}`: `rotation` is row-major and its columns are the
//! frame's x, y, z axes in the robot base frame; either `rotation` or
//! `quaternion` may be left out, and when both are present they must agree.
//! Extras: `width_m` (grasp, wrap-grasp), `contact` and `direction` (cut;
//! pound's `direction`), `opening_center` and `opening_size_m` (contain,
//! scoop). Unknown fields are ignored; the affordance must be one of the six
//! foreground names exactly (`"wrap-grasp"`). The rules are those of
//! [`affkp_frames::json`].

use affkp_frames::AffordanceFrame;

use crate::error::{FrankaError, Result};

/// One affordance frame in the robot base frame: affkp-frames'
/// [`AffordanceFrame`] (the name is kept for code written before the two
/// were one type).
pub type TaskFrame = AffordanceFrame;

/// Parses a JSON array of frames (what `affkp frames` prints) with
/// [`AffordanceFrame`]'s serde form; `serde_json::from_str::<Vec<AffordanceFrame>>`
/// reads the same.
///
/// Frames made in Rust by affkp-frames need no parsing: pass them to
/// [`crate::plan_task`] directly.
///
/// # Errors
/// [`FrankaError::TaskInput`] with serde's message (missing `origin`, a
/// rotation that is not orthonormal, an unknown affordance name, ...).
pub fn parse_frames(json: &str) -> Result<Vec<AffordanceFrame>> {
    serde_json::from_str(json).map_err(|e| FrankaError::TaskInput {
        task: "frames",
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn frame(extra: &str) -> String {
        format!(
            r#"[{{"affordance": "cut", "origin": [0.5, 0, 0.1], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]{extra}}}]"#
        )
    }

    #[test]
    fn a_huge_finite_direction_normalises_instead_of_vanishing() {
        let f = parse_frames(&frame(r#", "direction": [1e300, 1e300, 0]"#)).unwrap();
        let d = f[0].direction.unwrap().into_inner();
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((d - Vector3::new(h, h, 0.0)).norm() < 1e-12, "{d}");
    }

    #[test]
    fn absurd_extras_are_rejected() {
        for (extra, needle) in [
            (r#", "opening_size_m": [-0.1, 0.2]"#, "opening_size_m"),
            (r#", "opening_size_m": [0.1, 0]"#, "opening_size_m"),
            (r#", "contact": [1e200, 0, 0]"#, "contact"),
            (r#", "direction": [0, 0, 0]"#, "direction"),
        ] {
            let e = parse_frames(&frame(extra)).unwrap_err().to_string();
            assert!(e.contains(needle), "{extra}: {e}");
        }
    }

    #[test]
    fn a_misspelt_affordance_is_a_parse_error_naming_it() {
        let json = r#"[{"affordance": "wrap_grasp", "origin": [0.5, 0, 0.1], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]"#;
        let e = parse_frames(json).unwrap_err().to_string();
        assert!(e.contains("wrap_grasp") && e.contains("wrap-grasp"), "{e}");
    }
}
