//! `affkp eval`: the network and voting on every sample of a split, scored
//! as the paper's Table I (wFb per class) and Table II (NMSE, PCK@0.3).

use std::path::PathBuf;

use crate::detect::MirrorsArg;
use affkp_metrics::{PckRule, write_pck_curves_png};
use affkp_model::{
    AffordanceNetwork, Borrowed, ChunkedNetwork, GroundTruthNetwork, MirroredNetwork, MixedNetwork,
};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};

use crate::evaluate::Evaluation;
use crate::source::{Sources, SplitArg};

/// Which network answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum NetworkArg {
    /// FAKP-Net from --model (default: the shipped model).
    Fakp,
    /// The ground truth (one-hot labels, exact offsets): checks the evaluation itself.
    GroundTruth,
}

/// Which output of the model the ground truth replaces (`--oracle`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OracleArg {
    /// The true labels with the model's offsets: scores the keypoint head alone.
    Labels,
    /// The model's labels with the true offsets: scores segmentation and clustering alone.
    Offsets,
}

/// Arguments of `affkp eval`.
#[derive(clap::Args)]
pub struct Args {
    /// A data folder (our layout or UMD's); repeat for several.
    #[arg(long, required = true)]
    data: Vec<PathBuf>,
    /// The split to score.
    #[arg(long, value_enum, default_value_t = SplitArg::Test)]
    split: SplitArg,
    /// A model folder; default: the shipped `models/fakp-small`.
    #[arg(long, conflicts_with = "network")]
    model: Option<PathBuf>,
    /// `ground-truth` to score the truth itself.
    #[arg(long, value_enum)]
    network: Option<NetworkArg>,
    /// Points sampled per image. Default: the model's `num_points`, or
    /// 12,288 for the ground truth. A model may be run on more points than
    /// it was trained with (its layers sample and interpolate to any N):
    /// denser points find small regions a sparse sample misses.
    #[arg(long)]
    points: Option<usize>,
    /// Run the model on disjoint chunks of at most this many points and
    /// vote on their union (affkp_model::ChunkedNetwork). Default: the
    /// model's `num_points`, so that `--points` above it keeps the point
    /// density the model trained on; 0: the whole cloud at once.
    #[arg(long)]
    chunk: Option<usize>,
    /// An oracle ablation: the ground truth's labels or offsets in place of
    /// the model's (affkp_model::MixedNetwork).
    #[arg(long, value_enum, conflicts_with = "network")]
    oracle: Option<OracleArg>,
    /// Voting parameters: a VoteConfig JSON file (missing fields take
    /// their defaults); default: the model folder's `vote.json`, else the
    /// defaults (always, for `--network ground-truth`).
    #[arg(long)]
    vote: Option<PathBuf>,
    /// Test-time mirror averaging: the model also runs on the image's
    /// mirrors and its answers are averaged (affkp_model::MirroredNetwork;
    /// 2 or 4 runs per image). Not with the ground truth or an oracle,
    /// whose truth answers from the unmirrored sample's pixels.
    #[arg(long, value_enum, conflicts_with_all = ["network", "oracle"])]
    mirrors: Option<MirrorsArg>,
    /// Score at most this many samples (0 = all).
    #[arg(long, default_value_t = 0)]
    limit: usize,
    /// Output folder: report.json, report.md, pck.png.
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
}

/// Runs `affkp eval`.
pub fn run(args: Args) -> Result<()> {
    if let Some(n) = args.points {
        crate::output::check_points(n)?;
    }
    let sources = Sources::open(&args.data, args.split)?;
    let mut items = sources.items.clone();
    if args.limit > 0 {
        items.truncate(args.limit);
    }
    if items.is_empty() {
        bail!(
            "the {:?} split of the data folders holds no samples",
            args.split
        );
    }
    let model = match args.network {
        Some(NetworkArg::GroundTruth) => None,
        _ => Some(crate::detect::load(args.model.as_deref())?),
    };
    let points = args
        .points
        .unwrap_or_else(|| model.as_ref().map_or(12_288, |m| m.config().num_points));
    // Chunks only for a model, and only where they split the cloud.
    let chunk = model
        .as_ref()
        .and_then(|m| crate::detect::chunk_points(args.chunk, m.config().num_points, points));
    let bar = ProgressBar::new(items.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("eval {bar:30} {pos}/{len} {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut eval = Evaluation::new();
    let model_dir = model
        .is_some()
        .then(|| crate::detect::model_dir(args.model.as_deref()));
    let vote = crate::detect::vote_config(args.vote.as_deref(), model_dir.as_deref())?;
    for item in &items {
        let name = sources.name(item);
        let sample = sources
            .read(item)
            .with_context(|| format!("reading {name}"))?;
        // The truth (a copy of the sample) only where it answers.
        let (truth, mixed);
        let net: &dyn AffordanceNetwork = match (&model, args.oracle) {
            (Some(m), None) => m,
            (Some(m), Some(o)) => {
                let borrowed = match o {
                    OracleArg::Labels => Borrowed::Labels,
                    OracleArg::Offsets => Borrowed::Offsets,
                };
                truth = GroundTruthNetwork::new(sample.clone());
                mixed = MixedNetwork::new(m, &truth, borrowed);
                &mixed
            }
            (None, _) => {
                truth = GroundTruthNetwork::new(sample.clone());
                &truth
            }
        };
        let chunked;
        let net = match chunk {
            Some(c) => {
                chunked = ChunkedNetwork::new(net, c, 0)?;
                &chunked as &dyn AffordanceNetwork
            }
            None => net,
        };
        let mirrored;
        let net = match args.mirrors {
            Some(m) => {
                mirrored = MirroredNetwork::new(net, m.into());
                &mirrored as &dyn AffordanceNetwork
            }
            None => net,
        };
        eval.add(&name, &sample, net, points, &vote)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    for (name, why) in &eval.skipped {
        crate::output::note(format!("skipped {name}: {why}"));
    }
    let (report, kp) = eval.report(0.3)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let markdown = report.to_markdown();
    affkp_core::write_json(args.out.join("report.json"), &report.to_json())?;
    affkp_core::write_bytes(args.out.join("report.md"), markdown.as_bytes())?;
    write_pck_curves_png(&kp, PckRule::Mean, &args.out.join("pck.png"))?;
    let views = args.mirrors.map_or(String::new(), |m| {
        format!(", averaged with {}", affkp_model::Mirrors::from(m).views())
    });
    crate::output::print(format!(
        "{} samples scored ({} skipped) with {}{views}\n\n{markdown}",
        eval.gt.len(),
        eval.skipped.len(),
        match (&model, args.oracle) {
            (None, _) => "the ground truth".to_string(),
            (Some(m), None) => m.config().name.clone(),
            (Some(m), Some(OracleArg::Labels)) => format!("{} on the true labels", m.config().name),
            (Some(m), Some(OracleArg::Offsets)) =>
                format!("{} with the true offsets", m.config().name),
        }
    ))
}
