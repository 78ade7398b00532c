//! Draws one scene per tool category (labels in the paper's colours and
//! numbered keypoints) to check the catalogue by eye.
//!
//! `cargo run -p affkp-data --example gallery -- OUT_DIR`

use affkp_data::{SceneConfig, ToolCategory, draw_sample, generate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(std::env::args().nth(1).ok_or("usage: gallery OUT_DIR")?);
    std::fs::create_dir_all(&out)?;
    for (i, category) in ToolCategory::ALL.into_iter().enumerate() {
        let config = SceneConfig {
            min_tools: 1,
            max_tools: 1,
            categories: vec![category],
            distance_m: [0.45, 0.5],
            ..SceneConfig::default()
        };
        let sample = generate(&config, i as u64)?;
        draw_sample(&sample).write(out.join(format!("{category}.png")))?;
        sample.rgb.write(out.join(format!("{category}_rgb.png")))?;
    }
    Ok(())
}
