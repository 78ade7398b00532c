//! `affkp`: the affkp command-line tool.
//!
//! Every subcommand reads and writes plain files (PNG, JSON, `.npy`) so that
//! it can be scripted; results go to stdout (or the named output file),
//! errors to stderr with a non-zero exit code.

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

mod arrays;
mod cloud;
mod detect;
mod eval;
mod evaluate;
mod fk;
mod frames;
mod ik;
mod kp_metrics;
mod meanshift;
mod output;
mod plan;
mod plot_metrics;
mod show;
mod source;
mod synth;
mod train;
mod trial;
mod vote;
mod wfb;

/// Affordance keypoints for robot manipulation, on plain files.
#[derive(Parser)]
#[command(name = "affkp", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands; each module under `src/` holds one.
#[derive(Subcommand)]
enum Command {
    /// Sample a point cloud with normals from an RGB-D image and write it as PLY.
    Cloud(cloud::Args),
    /// Turn regions (four keypoints each) into SE(3) frames with task extras, as JSON.
    Frames(frames::Args),
    /// Write a synthetic RGB-D affordance data set (scenes in parallel, with a progress bar).
    Synth(synth::Args),
    /// Draw a sample's labels in the paper's colours with numbered keypoints, as PNG.
    Show(show::Args),
    /// Weighted F-measure (Margolin et al. 2014, as WFb.m) of a foreground map .npy against a GT mask .npy.
    Wfb(wfb::Args),
    /// NMSE and PCK3D of predicted keypoints against ground truth (JSON in, report JSON out).
    KpMetrics(kp_metrics::Args),
    /// Forward kinematics of the Panda / FR3: joint vectors to flange or TCP poses (4x4 row-major).
    Fk(fk::Args),
    /// Inverse kinematics of the Panda / FR3 (analytic with q7 sweep, or numerical), one result per pose.
    Ik(ik::Args),
    /// Plan a paper task (tomato, cut, scoop, wrap) from base-frame affordance frames to a timed joint trajectory.
    Plan(plan::Args),
    /// scikit-learn-compatible mean shift of an (N, 3) .npy array: centres, counts, labels as JSON.
    Meanshift(meanshift::Args),
    /// Vote regions (label, 4 keypoints, members, score) from points, class probabilities and offsets .npy, as JSON.
    Vote(vote::Args),
    /// Train FAKP-Net (resumable, with a validation pass, metrics.jsonl and the best model folder).
    Train(train::Args),
    /// Detect regions, keypoints and frames in one RGB-D frame with FAKP-Net (regions.json, frames.json, overlay.png).
    Detect(detect::Args),
    /// Score a network on a data split: the paper's Tables I and II (report.json, pck.png).
    Eval(eval::Args),
    /// Draw a training run's metrics.jsonl (loss, validation PCK and wFb per epoch) as PNG.
    PlotMetrics(plot_metrics::Args),
    /// Run a paper task (tomato, cut, scoop, wrap) as simulated trials in rapier3d: perception, planning with collisions, physics (Table III).
    Trial(trial::Args),
}

fn main() -> ExitCode {
    // `--bandwidth -1` is a value (to be checked), not an unknown flag.
    let matches = Cli::command()
        .mut_subcommands(|c| c.allow_negative_numbers(true))
        .get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Command::Cloud(args) => cloud::run(args),
        Command::Frames(args) => frames::run(args),
        Command::Synth(args) => synth::run(args),
        Command::Show(args) => show::run(args),
        Command::Wfb(args) => wfb::run(args),
        Command::KpMetrics(args) => kp_metrics::run(args),
        Command::Fk(args) => fk::run(args),
        Command::Ik(args) => ik::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Meanshift(args) => meanshift::run(args),
        Command::Vote(args) => vote::run(args),
        Command::Train(args) => train::run(args),
        Command::Detect(args) => detect::run(args),
        Command::Eval(args) => eval::run(args),
        Command::PlotMetrics(args) => plot_metrics::run(args),
        Command::Trial(args) => trial::run(args),
    };
    output::exit(result)
}
