//! `affkp train`: resumable training of FAKP-Net with a validation pass per
//! epoch, `metrics.jsonl`, atomic checkpoints and the best model folder.
//!
//! Run folder:
//!
//! ```text
//! RUN_DIR/state.json        the last finished epoch, its checkpoint folder, best PCK, ...
//! RUN_DIR/ckpt-EEEE/        weights, optimiser state and config after epoch E
//! RUN_DIR/best/             a model folder (load_model) of the best validation PCK
//! RUN_DIR/metrics.jsonl     one JSON line per finished epoch
//! RUN_DIR/curve.png         loss and validation PCK / wFb per epoch
//! RUN_DIR/val-samples.txt   the held-out samples it validates on, a name a line
//! ```
//!
//! The hold-out split is a shuffle seeded by `--split-seed` (default
//! `--seed`): fine-tunes of one data set should share it.
//!
//! Crash safety: a checkpoint folder is complete before `state.json` (written
//! to a temporary file, then renamed) names it, so a run killed at any
//! moment, even by SIGKILL, resumes from the last finished epoch.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use affkp_core::{Affordance, CloudConfig};
use affkp_data::{Augment, ExampleConfig, TrainingExample, mix, training_example};
use affkp_model::{
    FakpConfig, FakpModel, FakpNet, LossConfig, LrSchedule, NUM_CLASSES, OffsetNormalisation,
    OffsetSymmetry, SideTally, Trainer, default_device, parse_config, prior_correction, save_model,
};
use affkp_vote::VoteConfig;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::evaluate::Evaluation;
use crate::source::{Item, Sources, SplitArg};

/// The learning-rate schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScheduleArg {
    /// PVN3D's cyclic rate between LR/100 and LR, one half cycle per epoch.
    Cyclic,
    /// Cosine decay from LR to LR/100 over the run.
    Cosine,
}

/// Arguments of `affkp train`.
#[derive(clap::Args)]
pub struct Args {
    /// A data folder (our layout or UMD's); repeat for several. Its train split is used.
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// `small`, `paper` or a config JSON file.
    #[arg(long, default_value = "small")]
    config: String,
    /// Epochs to train (in total, counting those a resumed run already did).
    #[arg(long)]
    epochs: u64,
    /// Samples per optimiser step.
    #[arg(long, default_value_t = 4)]
    batch: usize,
    /// The peak learning rate (Adam).
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Seed of weights, sample order, augmentation and dropout.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The run folder (created).
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out from its last finished epoch.
    #[arg(long)]
    resume: bool,
    /// Share of the samples held out for validation.
    #[arg(long, default_value_t = 0.1)]
    val_share: f64,
    /// Seed of the hold-out split (default: --seed). Fine-tunes of one
    /// data set should share it, so that no run trains on the samples an
    /// earlier run validated on.
    #[arg(long)]
    split_seed: Option<u64>,
    /// Validate on at most this many held-out samples (0 = all).
    #[arg(long, default_value_t = 0)]
    max_val: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Learning-rate schedule.
    #[arg(long, value_enum, default_value_t = ScheduleArg::Cyclic)]
    schedule: ScheduleArg,
    /// Gradient clipping: the largest global gradient norm.
    #[arg(long, default_value_t = affkp_model::DEFAULT_CLIP_NORM)]
    clip_norm: f32,
    /// Train on at most this many samples per epoch (0 = all; for quick runs).
    #[arg(long, default_value_t = 0)]
    max_train: usize,
    /// Torchvision ResNet weights (SafeTensors) to start the RGB branch from.
    #[arg(long)]
    imagenet: Option<PathBuf>,
    /// Start from the weights of this model folder (its config.json must be
    /// the --config; the optimiser starts fresh): fine-tuning. The one
    /// differences allowed: --config may turn `fp_rel_xyz` and / or
    /// `up_skips` on for a model trained without them (the new inputs
    /// start at zero weight, so the run starts from the same predictions),
    /// and may set `shuffle_points`
    /// and the RGB input's size (`image_width`, `image_height`) otherwise
    /// (no weight depends on them: a model trained at 160 x 120 can
    /// fine-tune at 320 x 240).
    #[arg(long)]
    init: Option<PathBuf>,
    /// lambda, the weight of the semantic term in L = L_kp + lambda L_sem (paper: 100).
    #[arg(long, default_value_t = affkp_model::loss::SEMANTIC_WEIGHT)]
    sem_weight: f32,
    /// The offset loss's denominator: all points (the paper's Eq. 2) or the
    /// points inside regions (PVN3D's code).
    #[arg(long, value_enum, default_value_t = OffsetNormArg::AllPoints)]
    offset_norm: OffsetNormArg,
    /// How the offset loss orders keypoint pairs that a region's symmetry
    /// lets swap: as stored (the paper) or, per region, the allowed order
    /// nearest the prediction (as the metrics score it).
    #[arg(long, value_enum, default_value_t = OffsetSymmetryArg::Fixed)]
    offset_symmetry: OffsetSymmetryArg,
    /// `AFFORDANCE=W` (repeatable, e.g. `--offset-weight cut=8`): the
    /// offset loss counts the region points of that class W times (default
    /// 1 each, the paper's loss); with `--offset-norm region-points` the
    /// term stays a weighted mean over region points.
    #[arg(long = "offset-weight", value_parser = parse_offset_weight)]
    offset_weights: Vec<(Affordance, f32)>,
    /// Draw this share (0..1) of each training sample's points from pixels
    /// inside affordance regions, the rest from the others (default: uniform,
    /// PVN3D's sampling). Validation samples uniformly, as inference does,
    /// with the class prior corrected: each epoch measures the class shares
    /// of the points it trained on and of the same samples' valid pixels,
    /// validates with `class_logit_bias` = ln(pixel share / trained share)
    /// and writes it into `best/config.json` (the run's own config stays
    /// without it).
    #[arg(long)]
    foreground_share: Option<f64>,
    /// The weight of the side head's loss (a binary cross-entropy per
    /// keypoint pair, `affkp_model::loss::side_loss`) in the total; only
    /// for a --config with `side_head` (which --init grafts, freshly
    /// initialised, onto a model trained without one).
    #[arg(long, default_value_t = affkp_model::loss::SIDE_WEIGHT)]
    side_weight: f32,
    /// Train one part alone, every other weight kept: `side-head`, the
    /// side head on a detached feature with its loss only (for a side head
    /// added to a trained model whose offsets should stay as they are).
    #[arg(long, value_enum)]
    train_only: Option<TrainOnlyArg>,
}

/// `--train-only`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TrainOnlyArg {
    /// The side head (`affkp_model::Trainer::with_side_head_only`).
    SideHead,
}

/// `--offset-norm`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OffsetNormArg {
    /// 1/N over all points (paper).
    AllPoints,
    /// 1/(points in regions) (PVN3D's `of_l1_loss`).
    RegionPoints,
}

/// `--offset-symmetry`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OffsetSymmetryArg {
    /// The stored keypoint order (paper, PVN3D).
    Fixed,
    /// Per region, the allowed order nearest the prediction.
    BestOrdering,
}

impl Args {
    fn loss(&self) -> LossConfig {
        LossConfig {
            semantic_weight: self.sem_weight,
            offset_normalisation: match self.offset_norm {
                OffsetNormArg::AllPoints => OffsetNormalisation::AllPoints,
                OffsetNormArg::RegionPoints => OffsetNormalisation::RegionPoints,
            },
            offset_symmetry: match self.offset_symmetry {
                OffsetSymmetryArg::Fixed => OffsetSymmetry::Fixed,
                OffsetSymmetryArg::BestOrdering => OffsetSymmetry::BestOrdering,
            },
            offset_class_weights: {
                let mut w = LossConfig::default().offset_class_weights;
                for &(a, x) in &self.offset_weights {
                    w[a.index()] = x;
                }
                w
            },
            side_weight: self.side_weight,
        }
    }
}

/// Parses `--offset-weight`'s `AFFORDANCE=W`: a foreground affordance's
/// name and a finite weight >= 0.
fn parse_offset_weight(s: &str) -> std::result::Result<(Affordance, f32), String> {
    let (name, w) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected AFFORDANCE=WEIGHT, e.g. cut=8"))?;
    let a: Affordance = name.trim().parse().map_err(|e| format!("`{s}`: {e}"))?;
    if a == Affordance::Background {
        return Err(format!(
            "`{s}`: background points have no offsets to weight"
        ));
    }
    let w: f32 = w
        .trim()
        .parse()
        .map_err(|e| format!("`{s}`: weight: {e}"))?;
    if !(w.is_finite() && w >= 0.0) {
        return Err(format!("`{s}`: the weight must be finite and >= 0"));
    }
    Ok((a, w))
}

/// What `state.json` records after each finished epoch.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    /// Epochs finished.
    epoch: u64,
    /// Optimiser steps taken.
    step: u64,
    /// The checkpoint folder (relative to the run folder).
    checkpoint: String,
    /// The best validation PCK so far and its epoch.
    best_pck: Option<f64>,
    /// The best epoch's validation wFb (breaks PCK ties).
    #[serde(default)]
    best_wfb: Option<f64>,
    best_epoch: Option<u64>,
    /// The run's seed; each epoch's RNG (order, augmentation, dropout) is
    /// `mix(seed, epoch)`, so it is fully restored from these two numbers.
    seed: u64,
    rng_epoch_seed: u64,
    /// The config the run trains (a resumed run must match it).
    config: FakpConfig,
    /// The schedule.
    schedule: LrSchedule,
    /// Batch size.
    batch: usize,
    /// The loss weights (runs before this field existed trained the paper's).
    #[serde(default)]
    loss: LossConfig,
    /// The model folder the run started from (`--init`), if any.
    #[serde(default)]
    init: Option<PathBuf>,
    /// `--foreground-share` (runs before this field existed sampled uniformly).
    #[serde(default)]
    foreground_share: Option<f64>,
    /// The hold-out split's seed (`--split-seed`; runs before this field
    /// existed split with their `seed`).
    #[serde(default)]
    split_seed: Option<u64>,
}

/// Class counts of one epoch for the prior correction of
/// `--foreground-share`.
#[derive(Default)]
struct PriorCounts {
    /// The labels of the points training sampled.
    sampled: [u64; NUM_CLASSES],
    /// The labels of the same samples' valid pixels, which uniform
    /// sampling (validation, inference) draws from.
    pixels: [u64; NUM_CLASSES],
}

impl PriorCounts {
    fn add(&mut self, e: &TrainingExample, cloud: &CloudConfig) {
        let class = |l: u8| usize::from(l).min(NUM_CLASSES - 1);
        for &l in &e.labels {
            self.sampled[class(l)] += 1;
        }
        let depth = e.sample.depth.as_slice();
        for (&z, &l) in depth.iter().zip(e.sample.label.as_slice()) {
            if cloud.is_valid_depth(z) {
                self.pixels[class(l)] += 1;
            }
        }
    }
}

fn load_config(spec: &str) -> Result<FakpConfig> {
    match spec {
        "small" | "paper" => Ok(FakpConfig::preset(spec)?),
        path => {
            let p = Path::new(path);
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("--config {path}: cannot read the file"))?;
            Ok(parse_config(&text, p)?)
        }
    }
}

/// The run folder's list of validation samples.
const VAL_SAMPLES_FILE: &str = "val-samples.txt";

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_all().ok();
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// Runs `affkp train`.
pub fn run(args: Args) -> Result<()> {
    if let Some(t) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t.max(1))
            .build_global()
            .context("--threads")?;
    }
    if args.batch == 0 {
        bail!("--batch 0: a batch needs at least one sample");
    }
    if !(args.lr.is_finite() && args.lr > 0.0 && args.lr < 1.0) {
        bail!("--lr {}: must be in (0, 1)", args.lr);
    }
    if !(args.sem_weight.is_finite() && args.sem_weight >= 0.0) {
        bail!("--sem-weight {}: must be finite and >= 0", args.sem_weight);
    }
    if !(0.0..1.0).contains(&args.val_share) {
        bail!("--val-share {}: must be in [0, 1)", args.val_share);
    }
    if let Some(f) = args.foreground_share
        && !(0.0..=1.0).contains(&f)
    {
        bail!("--foreground-share {f}: must be in [0, 1]");
    }
    let config = load_config(&args.config)?;
    let sources = Sources::open(&args.data, SplitArg::Train)?;
    if sources.items.is_empty() {
        bail!("the data folders hold no training samples");
    }
    // Hold-out split: a seeded shuffle, the first share is validation.
    let mut order: Vec<usize> = (0..sources.items.len()).collect();
    let split_seed = args.split_seed.unwrap_or(args.seed);
    order.shuffle(&mut rand::rngs::StdRng::seed_from_u64(mix(
        split_seed, 0x5a11,
    )));
    let n_val = (args.val_share * order.len() as f64).round() as usize;
    let (val_idx, train_idx) = order.split_at(n_val.min(order.len().saturating_sub(1)));
    let mut val_idx = val_idx.to_vec();
    val_idx.sort_unstable();
    if args.max_val > 0 {
        val_idx.truncate(args.max_val);
    }
    let train_idx = train_idx.to_vec();
    let steps_per_epoch = {
        let n = if args.max_train > 0 {
            train_idx.len().min(args.max_train)
        } else {
            train_idx.len()
        };
        n.div_ceil(args.batch) as u64
    };
    let schedule = match args.schedule {
        ScheduleArg::Cyclic => LrSchedule::Cyclic {
            min: args.lr / 100.0,
            max: args.lr,
            half_cycle: steps_per_epoch.max(1),
        },
        ScheduleArg::Cosine => LrSchedule::Cosine {
            max: args.lr,
            min: args.lr / 100.0,
            total: (steps_per_epoch * args.epochs).max(1),
        },
    };

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let state_path = args.out.join("state.json");
    let metrics_path = args.out.join("metrics.jsonl");
    let mut trainer = Trainer::new(&config, args.seed)?;
    let mut state = if args.resume && state_path.is_file() {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("cannot read {}", state_path.display()))?;
        let st: State = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a run state", state_path.display()))?;
        if st.config != config {
            bail!(
                "--resume: {} trains the config {:?}, not the {:?} given by --config {} (use another --out, or the run's config)",
                args.out.display(),
                st.config.name,
                config.name,
                args.config
            );
        }
        if st.loss != args.loss() {
            bail!(
                "--resume: {} trains with the loss {:?}, not {:?} (repeat the run's --sem-weight / --offset-norm / --offset-symmetry / --offset-weight)",
                args.out.display(),
                st.loss,
                args.loss()
            );
        }
        if st.seed != args.seed || st.split_seed.unwrap_or(st.seed) != split_seed {
            bail!(
                "--resume: {} ran with --seed {} and --split-seed {}, not {} and {} (repeat the run's values)",
                args.out.display(),
                st.seed,
                st.split_seed.unwrap_or(st.seed),
                args.seed,
                split_seed
            );
        }
        if st.foreground_share != args.foreground_share {
            bail!(
                "--resume: {} samples with --foreground-share {:?}, not {:?} (repeat the run's value)",
                args.out.display(),
                st.foreground_share,
                args.foreground_share
            );
        }
        trainer = Trainer::from_net(
            config.clone(),
            affkp_model::FakpNet::new(&config, trainer.device())?,
            trainer.device().clone(),
            args.clip_norm,
        )
        .with_loss(st.loss);
        trainer
            .load_state(&args.out.join(&st.checkpoint))
            .with_context(|| format!("--resume: loading the checkpoint {}", st.checkpoint))?;
        // Drop metric lines of an epoch that had not finished its checkpoint.
        if metrics_path.is_file() {
            let text = std::fs::read_to_string(&metrics_path)?;
            let kept: String = text
                .lines()
                .filter(|l| {
                    serde_json::from_str::<serde_json::Value>(l)
                        .ok()
                        .and_then(|v| v["epoch"].as_u64())
                        .is_some_and(|e| e <= st.epoch)
                })
                .map(|l| format!("{l}\n"))
                .collect();
            write_atomic(&metrics_path, kept.as_bytes())?;
        }
        eprintln!(
            "resuming {} after epoch {} (step {})",
            args.out.display(),
            st.epoch,
            st.step
        );
        st
    } else {
        if state_path.is_file() {
            bail!(
                "{} already holds a run (state.json); pass --resume to continue it or choose another --out",
                args.out.display()
            );
        }
        if let Some(dir) = &args.init {
            let cpath = dir.join(affkp_model::CONFIG_FILE);
            let text = std::fs::read_to_string(&cpath).with_context(|| {
                format!("--init {}: cannot read {}", dir.display(), cpath.display())
            })?;
            let init_config = parse_config(&text, &cpath)?;
            let weights = dir.join(affkp_model::WEIGHTS_FILE);
            if same_weights(&init_config, &config) {
                if init_config.shuffle_points != config.shuffle_points {
                    eprintln!(
                        "--init {}: shuffle_points {:?} -> {:?} (the first level's ball query visits the points in another order; no weight changes)",
                        dir.display(),
                        init_config.shuffle_points,
                        config.shuffle_points
                    );
                }
                let (from, to) = (
                    (init_config.image_width, init_config.image_height),
                    (config.image_width, config.image_height),
                );
                if from != to {
                    eprintln!(
                        "--init {}: RGB input {}x{} -> {}x{} (the convolutions slide over another size; no weight changes)",
                        dir.display(),
                        from.0,
                        from.1,
                        to.0,
                        to.1
                    );
                }
                trainer
                    .load_weights(&weights)
                    .with_context(|| format!("--init {}", dir.display()))?;
            } else if let Some(grafts) = grafts(&init_config, &weightless_as(&config, &init_config))
            {
                // The --config differs only by options turned on that
                // widen the trained network (zero weights for the new
                // inputs): the same outputs at the start.
                let mut net = FakpNet::new(&init_config, trainer.device())?;
                affkp_model::load_weights(&mut net, &weights)
                    .with_context(|| format!("--init {}", dir.display()))?;
                let mut now = init_config.clone();
                if grafts.fp_rel_xyz {
                    (net, now) = net.graft_fp_rel_xyz(&now)?;
                    eprintln!(
                        "--init {}: fp_rel_xyz turned on (its 9 new inputs per feature-propagation layer start at zero weight)",
                        dir.display()
                    );
                }
                if grafts.up_skips {
                    (net, now) = net.graft_up_skips(&now)?;
                    eprintln!(
                        "--init {}: up_skips turned on (each upsampling stage's skip inputs start at zero weight)",
                        dir.display()
                    );
                }
                if let Some(widths) = &grafts.side_head {
                    (net, now) = net.graft_side_head(&now, widths, trainer.device())?;
                    eprintln!(
                        "--init {}: side head {widths:?} added (fresh weights; the other outputs start as they were)",
                        dir.display()
                    );
                }
                debug_assert_eq!(now, weightless_as(&config, &init_config));
                *trainer.net_mut() = net;
            } else {
                bail!(
                    "--init {}: its config {:?} is not the {:?} given by --config {} (they may differ only by fp_rel_xyz or up_skips turned on, a side_head added, shuffle_points, side_decoding and the image size)",
                    dir.display(),
                    init_config.name,
                    config.name,
                    args.config
                );
            }
            eprintln!("starting from the weights of {}", dir.display());
        }
        if let Some(p) = &args.imagenet {
            let n = affkp_model::load_imagenet_resnet(trainer.net_mut(), p)?;
            eprintln!("ImageNet weights: {n} tensors from {}", p.display());
        }
        trainer = Trainer::from_net(
            config.clone(),
            trainer.net().clone(),
            trainer.device().clone(),
            args.clip_norm,
        )
        .with_loss(args.loss());
        State {
            epoch: 0,
            step: 0,
            checkpoint: String::new(),
            best_pck: None,
            best_wfb: None,
            best_epoch: None,
            seed: args.seed,
            rng_epoch_seed: mix(args.seed, 0),
            config: config.clone(),
            schedule,
            batch: args.batch,
            loss: args.loss(),
            init: args.init.clone(),
            foreground_share: args.foreground_share,
            split_seed: Some(split_seed),
        }
    };
    if args.train_only == Some(TrainOnlyArg::SideHead) {
        trainer = trainer.with_side_head_only()?;
        eprintln!("training the side head alone (every other weight kept)");
    }
    let schedule = state.schedule;
    let example_config = ExampleConfig {
        cloud: CloudConfig {
            num_points: Some(config.num_points),
            ..CloudConfig::default()
        },
        augment: Augment::training(),
        foreground_share: state.foreground_share,
    };

    // The held-out samples, by name, one a line: which samples this run
    // validates on and never trains on.
    let val_names: String = val_idx
        .iter()
        .map(|&i| format!("{}\n", sources.name(&sources.items[i])))
        .collect();
    write_atomic(&args.out.join(VAL_SAMPLES_FILE), val_names.as_bytes())?;
    eprintln!(
        "training {} on {} samples ({} held out), batch {}, {} steps per epoch, epochs {}..{}",
        config.name,
        train_idx.len(),
        val_idx.len(),
        args.batch,
        steps_per_epoch,
        state.epoch + 1,
        args.epochs
    );
    for epoch in state.epoch + 1..=args.epochs {
        let t_epoch = Instant::now();
        let epoch_seed = mix(args.seed, epoch);
        trainer.device().seed(epoch_seed);
        let mut ord = train_idx.clone();
        ord.shuffle(&mut rand::rngs::StdRng::seed_from_u64(epoch_seed));
        if args.max_train > 0 {
            ord.truncate(args.max_train);
        }
        let bar = ProgressBar::new(ord.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "epoch {prefix} {bar:30} {pos}/{len} {msg} {per_sec} eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(format!("{epoch}/{}", args.epochs));
        let (mut sum, mut sum_sem, mut sum_kp, mut count) = (0.0, 0.0, 0.0, 0usize);
        let mut sum_side = 0.0;
        let mut prior = PriorCounts::default();
        let mut skipped = 0usize;
        let mut lr = schedule.at(state.step);
        for (k, chunk) in ord.chunks(args.batch).enumerate() {
            let loaded: Vec<(usize, Result<TrainingExample>)> = chunk
                .par_iter()
                .map(|&i| {
                    let item = &sources.items[i];
                    let r = sources.read(item).and_then(|s| {
                        Ok(training_example(
                            &s,
                            &example_config,
                            mix(epoch_seed, i as u64),
                        )?)
                    });
                    (i, r)
                })
                .collect();
            let mut examples = Vec::with_capacity(chunk.len());
            for (i, r) in loaded {
                match r {
                    Ok(e) => examples.push(e),
                    Err(e) => {
                        skipped += 1;
                        let name = sources.name(&sources.items[i]);
                        bar.suspend(|| eprintln!("skipping sample {name}: {e:#}"));
                    }
                }
            }
            if examples.is_empty() {
                bar.inc(chunk.len() as u64);
                continue;
            }
            if state.foreground_share.is_some() {
                for e in &examples {
                    prior.add(e, &example_config.cloud);
                }
            }
            lr = schedule.at(state.step);
            let refs: Vec<&TrainingExample> = examples.iter().collect();
            let l = trainer
                .step(&refs, lr)
                .with_context(|| format!("epoch {epoch}, step {k}"))?;
            state.step += 1;
            let nb = refs.len();
            sum += l.total * nb as f64;
            sum_sem += l.semantic * nb as f64;
            sum_kp += l.keypoints * nb as f64;
            sum_side += l.sides * nb as f64;
            count += nb;
            let side = if config.side_head.is_some() {
                format!(", side {:.4}", sum_side / count as f64)
            } else {
                String::new()
            };
            bar.set_message(format!(
                "loss {:.4} (sem {:.5}, kp {:.4}{side}) lr {lr:.1e}",
                sum / count as f64,
                sum_sem / count as f64,
                sum_kp / count as f64
            ));
            bar.inc(chunk.len() as u64);
        }
        bar.finish_and_clear();
        let train_seconds = t_epoch.elapsed().as_secs_f64();

        // Validation, with the prior correction of --foreground-share: the
        // points of this epoch's samples against their valid pixels.
        let mut infer_config = config.clone();
        if state.foreground_share.is_some() {
            infer_config.class_logit_bias = Some(prior_correction(&prior.pixels, &prior.sampled));
        }
        let model = FakpModel::new(infer_config.clone(), trainer.net(), default_device());
        let mut eval = Evaluation::new();
        let vote_config = VoteConfig::default();
        let vbar = ProgressBar::new(val_idx.len() as u64);
        vbar.set_style(
            ProgressStyle::with_template("validation {bar:30} {pos}/{len} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        for &i in &val_idx {
            let item: &Item = &sources.items[i];
            let name = sources.name(item);
            match sources.read(item) {
                Ok(s) => eval.add(&name, &s, &model, config.num_points, &vote_config)?,
                Err(e) => vbar.suspend(|| eprintln!("skipping validation sample {name}: {e:#}")),
            }
            vbar.inc(1);
        }
        vbar.finish_and_clear();
        let report = if eval.gt.is_empty() {
            affkp_metrics::Report::new()
        } else {
            eval.report(0.3)?.0
        };
        let j = report.to_json();
        let pck = report.pck.mean();

        // Checkpoint, then the metrics line, then the state that names both.
        let ckpt = format!("ckpt-{epoch:04}");
        let ckpt_dir = args.out.join(&ckpt);
        if ckpt_dir.exists() {
            std::fs::remove_dir_all(&ckpt_dir).ok();
        }
        trainer.save_state(&ckpt_dir)?;
        // Best by validation PCK; equal PCK (e.g. 0 early on) by wFb.
        let wfb = report.wfb.mean();
        let improved = match (pck, state.best_pck) {
            (Some(p), Some(b)) if p == b => wfb.unwrap_or(0.0) > state.best_wfb.unwrap_or(0.0),
            (Some(p), Some(b)) => p > b,
            (Some(_), None) => true,
            (None, _) => state.best_pck.is_none(),
        };
        if improved {
            let fresh = args.out.join(format!("best-{epoch:04}"));
            save_model(&fresh, &infer_config, trainer.net())?;
            let best = args.out.join("best");
            let old = args.out.join("best.old");
            if best.exists() {
                std::fs::remove_dir_all(&old).ok();
                std::fs::rename(&best, &old)?;
            }
            std::fs::rename(&fresh, &best)?;
            std::fs::remove_dir_all(&old).ok();
            state.best_pck = pck;
            state.best_wfb = wfb;
            state.best_epoch = Some(epoch);
        }
        let seconds = t_epoch.elapsed().as_secs_f64();
        let line = serde_json::json!({
            "epoch": epoch,
            "step": state.step,
            "train_loss": sum / count.max(1) as f64,
            "train_loss_sem": sum_sem / count.max(1) as f64,
            "train_loss_kp": sum_kp / count.max(1) as f64,
            "train_loss_side": config.side_head.as_ref().map(|_| sum_side / count.max(1) as f64),
            "val_side": config.side_head.as_ref().map(|_| side_json(&eval.sides)),
            "val_wfb_mean": report.wfb.mean(),
            "val_pck_mean": pck,
            "val_nmse_mean": report.nmse.mean(),
            "val_wfb": j["wfb"],
            "val_pck": j["pck"],
            "val_nmse": j["nmse"],
            "val_pair_direction": j["pair_direction"],
            "lr": lr,
            "seconds": seconds,
            "train_seconds": train_seconds,
            "samples_per_second": count as f64 / train_seconds.max(1e-9),
            "train_samples": count,
            "skipped": skipped,
            "val_samples": eval.gt.len(),
            "class_logit_bias": infer_config.class_logit_bias,
        });
        {
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&metrics_path)
                .with_context(|| format!("cannot open {}", metrics_path.display()))?;
            writeln!(f, "{line}")
                .with_context(|| format!("cannot write {}", metrics_path.display()))?;
            f.sync_all().ok();
        }
        let previous = std::mem::replace(&mut state.checkpoint, ckpt);
        state.epoch = epoch;
        state.rng_epoch_seed = mix(args.seed, epoch + 1);
        write_atomic(
            &state_path,
            (serde_json::to_string_pretty(&state)? + "\n").as_bytes(),
        )?;
        if !previous.is_empty() && previous != state.checkpoint {
            std::fs::remove_dir_all(args.out.join(previous)).ok();
        }
        crate::plot_metrics::plot_file(&metrics_path, &args.out.join("curve.png")).ok();
        eprintln!(
            "epoch {epoch}: loss {:.4} (sem {:.5}, kp {:.4}), val wFb {}, PCK@0.3 {}, NMSE {}, {:.1} samples/s, {seconds:.0} s",
            sum / count.max(1) as f64,
            sum_sem / count.max(1) as f64,
            sum_kp / count.max(1) as f64,
            fmt(report.wfb.mean(), 3),
            fmt(pck, 1),
            fmt(report.nmse.mean(), 3),
            count as f64 / train_seconds.max(1e-9)
        );
        println!("{line}");
    }
    Ok(())
}

/// The side head's validation accuracy per class (per cent, `null` where
/// no pair was counted) and its mean over the classes counted.
fn side_json(t: &SideTally) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    let mut acc = Vec::new();
    for a in Affordance::FOREGROUND {
        let v = t.percent(a.index());
        acc.extend(v);
        m.insert(a.name().to_string(), serde_json::json!(v));
    }
    let mean = (!acc.is_empty()).then(|| acc.iter().sum::<f64>() / acc.len() as f64);
    m.insert("mean".into(), serde_json::json!(mean));
    serde_json::Value::Object(m)
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// Whether `a` and `b` describe the same weights: equal but perhaps for
/// the fields no layer depends on ([`weightless_as`]).
fn same_weights(a: &FakpConfig, b: &FakpConfig) -> bool {
    *a == weightless_as(b, a)
}

/// `c` with `like`'s values of the fields no weight depends on:
/// [`FakpConfig::shuffle_points`] (the order of a ball query's visits) and
/// the RGB input's size (convolutions and the PSP's adaptive pooling run
/// on any size).
fn weightless_as(c: &FakpConfig, like: &FakpConfig) -> FakpConfig {
    FakpConfig {
        shuffle_points: like.shuffle_points,
        side_decoding: like.side_decoding,
        image_width: like.image_width,
        image_height: like.image_height,
        ..c.clone()
    }
}

/// Which options `--init` turns on to make `from` into `to`.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Grafts {
    /// [`FakpConfig::fp_rel_xyz`].
    fp_rel_xyz: bool,
    /// [`FakpConfig::up_skips`].
    up_skips: bool,
    /// [`FakpConfig::side_head`]: the widths of the head to add.
    side_head: Option<Vec<usize>>,
}

/// `Some` when `to` is `from` with [`FakpConfig::fp_rel_xyz`] and / or
/// [`FakpConfig::up_skips`] turned on (at least one, nothing else
/// changed), so that `--init` can widen `from`'s weights.
fn grafts(from: &FakpConfig, to: &FakpConfig) -> Option<Grafts> {
    let on = |o: Option<bool>| o.unwrap_or(false);
    let g = Grafts {
        fp_rel_xyz: !on(from.fp_rel_xyz) && on(to.fp_rel_xyz),
        up_skips: !on(from.up_skips) && on(to.up_skips),
        side_head: from
            .side_head
            .is_none()
            .then(|| to.side_head.clone())
            .flatten(),
    };
    let mut widened = from.clone();
    if g.fp_rel_xyz {
        widened.fp_rel_xyz = to.fp_rel_xyz;
    }
    if g.up_skips {
        widened.up_skips = to.up_skips;
    }
    if g.side_head.is_some() {
        widened.side_head.clone_from(&to.side_head);
    }
    ((g.fp_rel_xyz || g.up_skips || g.side_head.is_some()) && widened == *to).then_some(g)
}
