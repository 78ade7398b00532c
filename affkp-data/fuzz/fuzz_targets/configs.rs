//! The configuration readers: `affkp vote --config` (VoteConfig), `affkp
//! plan --config` (PlanConfig), camera.json (CameraIntrinsics), and the
//! other serde configurations. Any text gives a value or a typed error;
//! `validate` on a parsed value returns, never panics.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(c) = serde_json::from_str::<affkp_vote::VoteConfig>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = serde_json::from_str::<affkp_vote::MeanShift>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = serde_json::from_str::<affkp_franka::PlanConfig>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = serde_json::from_str::<affkp_core::CameraIntrinsics>(text) {
        assert!(c.validate().is_ok(), "deserialising validates");
    }
    let _ = serde_json::from_str::<affkp_core::CloudConfig>(text);
    if let Ok(c) = serde_json::from_str::<affkp_frames::FrameTolerance>(text) {
        let _ = c.validate();
    }
    if let Ok(c) = serde_json::from_str::<affkp_data::SynthConfig>(text) {
        let _ = c.scene.validate();
    }
    let _ = affkp_franka::parse_frames(text);
});
