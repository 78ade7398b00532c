//! Generates one synthetic 640x480 sample and writes it to a folder.
//!
//! `cargo run -p affkp-data --example synth_one -- OUT_DIR [SEED]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: synth_one OUT_DIR [SEED]")?);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0);
    std::fs::create_dir_all(&out)?;
    let config = affkp_data::SceneConfig::default();
    let start = std::time::Instant::now();
    let sample = affkp_data::generate(&config, seed)?;
    println!("generated in {:?}", start.elapsed());
    sample.write(&out, "000000")?;
    for r in &sample.regions {
        println!(
            "{} {} {:?} {} px",
            r.instance, r.affordance, r.tool, r.points
        );
    }
    Ok(())
}
