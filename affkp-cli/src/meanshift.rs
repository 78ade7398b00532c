//! `affkp meanshift`: scikit-learn-compatible mean-shift clustering of an
//! (N, D) `.npy` array.

use std::path::PathBuf;

use affkp_vote::{Kernel, MAX_ITER, MeanShift};
use anyhow::{Context, Result, bail};
use ndarray::Array2;
use serde_json::json;

use crate::arrays::read_f64_2d;
use crate::output::{bad_flag, check_count, print};

/// Arguments of `affkp meanshift`.
#[derive(clap::Args)]
pub struct Args {
    /// Points or votes, an (N, 3) array (any width 1..=6 works) of float64 or float32.
    #[arg(long)]
    points: PathBuf,
    /// Kernel bandwidth (the window radius for the flat kernel), in the points' unit.
    #[arg(long)]
    bandwidth: f64,
    /// Kernel profile.
    #[arg(long, value_enum, default_value_t = KernelArg::Flat)]
    kernel: KernelArg,
    /// Seed from the occupied bins of a grid with the bandwidth as spacing (scikit-learn's bin_seeding).
    #[arg(long)]
    bin_seeding: bool,
    /// Only bins with at least this many points seed (scikit-learn's min_bin_freq).
    #[arg(long, default_value_t = 1)]
    min_bin_freq: usize,
    /// Maximum iterations per seed.
    #[arg(long, default_value_t = 300)]
    max_iter: usize,
    /// Label points farther than one bandwidth from every centre -1 (scikit-learn's cluster_all=False).
    #[arg(long)]
    no_cluster_all: bool,
}

/// The kernel as a command-line value.
#[derive(Clone, Copy, clap::ValueEnum)]
enum KernelArg {
    Flat,
    Gaussian,
}

fn rows<const D: usize>(a: &Array2<f64>) -> Vec<[f64; D]> {
    a.outer_iter()
        .map(|r| std::array::from_fn(|k| r[k]))
        .collect()
}

fn cluster<const D: usize>(ms: &MeanShift, a: &Array2<f64>) -> Result<serde_json::Value> {
    let c = ms.fit(&rows::<D>(a))?;
    let labels: Vec<i64> = c
        .labels
        .iter()
        .map(|l| l.map_or(-1, |l| l as i64))
        .collect();
    Ok(json!({
        "centers": c.centers.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
        "counts": c.strengths,
        "labels": labels,
        "sizes": c.sizes(),
        "n_iter": c.iterations,
    }))
}

/// Runs `affkp meanshift`: prints `{"centers", "counts", "labels"}` in
/// scikit-learn's order (strongest centre first). `counts` are the centres'
/// strengths (points in the last window, what scikit-learn sorts by);
/// `labels` are -1 for unassigned points; the extra `sizes` (points labelled
/// per centre) and `n_iter` follow.
pub fn run(args: Args) -> Result<()> {
    if !(args.bandwidth.is_finite() && args.bandwidth > 0.0) {
        return Err(bad_flag(
            "--bandwidth",
            args.bandwidth,
            "must be a finite number > 0",
        ));
    }
    check_count(
        "--max-iter",
        args.max_iter,
        MAX_ITER,
        "every seed's work is bounded",
    )?;
    let a = read_f64_2d(&args.points, "an (N, 3) float64 or float32 array")?;
    if a.nrows() == 0 {
        bail!("{}: the array has no rows", args.points.display());
    }
    let ms = MeanShift {
        kernel: match args.kernel {
            KernelArg::Flat => Kernel::Flat,
            KernelArg::Gaussian => Kernel::Gaussian,
        },
        bin_seeding: args.bin_seeding,
        min_bin_freq: args.min_bin_freq,
        max_iter: args.max_iter,
        cluster_all: !args.no_cluster_all,
        ..MeanShift::new(args.bandwidth)
    };
    let out = match a.ncols() {
        1 => cluster::<1>(&ms, &a),
        2 => cluster::<2>(&ms, &a),
        3 => cluster::<3>(&ms, &a),
        4 => cluster::<4>(&ms, &a),
        5 => cluster::<5>(&ms, &a),
        6 => cluster::<6>(&ms, &a),
        d => bail!(
            "{}: {d} columns; expected an (N, 3) array (widths 1..=6 work)",
            args.points.display()
        ),
    }
    .with_context(|| format!("mean shift of {}", args.points.display()))?;
    print(out)
}
