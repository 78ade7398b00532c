//! Runs N ground-truth trials per task and prints the success table in the
//! form of the paper's Table III, writing one picture per task.
//!
//! `cargo run --release -p affkp-sim --example trials -- [N] [SEED] [OUT_DIR] [TASK]`

use affkp_sim::{
    PlanConfig, RenderConfig, SceneSpec, Task, TrialConfig, TrialScene, ground_truth_frames,
    hand_trajectory, run_trial, save_trial_png,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).map_or(Ok(30), |s| s.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let out = args.get(3).cloned();
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir)?;
    }
    let (spec, plan, cfg) = (
        SceneSpec::default(),
        PlanConfig::default(),
        TrialConfig::default(),
    );
    println!("| task | success | trials |\n|---|---|---|");
    let only: Option<Task> = args.get(4).map(|s| s.parse()).transpose()?;
    for task in [Task::Tomato, Task::Cut, Task::Scoop, Task::Wrap] {
        if only.is_some_and(|t| t != task) {
            continue;
        }
        let mut ok = 0;
        for i in 0..n {
            let s = seed.wrapping_mul(1_000_003).wrapping_add(i);
            let scene = TrialScene::random(task, &spec, s)?;
            let frames = ground_truth_frames(&scene)?;
            let outcome = match hand_trajectory(task, &frames, &scene.camera_position(), &plan) {
                Ok(path) => run_trial(task, &scene, &path, &cfg)?,
                Err(e) => {
                    eprintln!("{task} trial {i} (seed {s}): not planned: {e}");
                    continue;
                }
            };
            if outcome.success {
                ok += 1;
            } else {
                eprintln!(
                    "{task} trial {i} (seed {s}): {}",
                    outcome.reason.clone().unwrap_or_default()
                );
            }
            if let (0, Some(dir)) = (i, &out) {
                save_trial_png(
                    format!("{dir}/{task}.png"),
                    &scene,
                    &outcome.snapshots,
                    &RenderConfig::default(),
                )?;
            }
        }
        println!(
            "| {task} | {ok}/{n} ({:.0}%) | {n} |",
            100.0 * ok as f64 / n.max(1) as f64
        );
    }
    Ok(())
}
