//! `affkp eval`: the network and voting on every sample of a split, scored
//! as the paper's Table I (wFb per class) and Table II (NMSE, PCK@0.3).

use std::path::PathBuf;

use crate::detect::MirrorsArg;
use affkp_metrics::{KeypointEvaluation, PckRule, Report, write_pck_curves_png};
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
    /// defaults (always, for `--network ground-truth`). Repeat to score
    /// several on one network run: the K-th file's report goes to
    /// `OUT/vote-K/`, and `OUT/votes.md` compares them.
    #[arg(long)]
    vote: Vec<PathBuf>,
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
    let model_dir = model
        .is_some()
        .then(|| crate::detect::model_dir(args.model.as_deref()));
    let votes = if args.vote.is_empty() {
        vec![crate::detect::vote_config(None, model_dir.as_deref())?]
    } else {
        args.vote
            .iter()
            .map(|f| crate::detect::vote_config(Some(f), model_dir.as_deref()))
            .collect::<Result<Vec<_>>>()?
    };
    let mut evals: Vec<Evaluation> = votes.iter().map(|_| Evaluation::new()).collect();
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
        Evaluation::add_each(&mut evals, &name, &sample, net, points, &votes)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    // Every evaluation skipped the same samples.
    for (name, why) in &evals[0].skipped {
        crate::output::note(format!("skipped {name}: {why}"));
    }
    if evals.len() > 1 {
        return write_several(&args, &evals);
    }
    let eval = &evals[0];
    let (report, kp) = eval.report(0.3)?;
    let markdown = write_report(&args.out, &report, &kp)?;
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

/// Writes `dir/report.json`, `dir/report.md` and `dir/pck.png` (the
/// folder created); returns the Markdown.
fn write_report(dir: &std::path::Path, report: &Report, kp: &KeypointEvaluation) -> Result<String> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let markdown = report.to_markdown();
    affkp_core::write_json(dir.join("report.json"), &report.to_json())?;
    affkp_core::write_bytes(dir.join("report.md"), markdown.as_bytes())?;
    write_pck_curves_png(kp, PckRule::Mean, &dir.join("pck.png"))?;
    Ok(markdown)
}

/// The reports of several voting configurations (`--vote` repeated): the
/// K-th in `OUT/vote-K/`, and a table of them in `OUT/votes.md`, printed.
fn write_several(args: &Args, evals: &[Evaluation]) -> Result<()> {
    let mut table = String::from(
        "| --vote | wFb | NMSE | PCK@0.3 | grasp | cut | scoop | contain | pound | w-grasp | matched |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (k, (eval, file)) in evals.iter().zip(&args.vote).enumerate() {
        let (report, kp) = eval.report_with(0.3, &evals[0])?;
        write_report(&args.out.join(format!("vote-{}", k + 1)), &report, &kp)?;
        let json = report.to_json();
        let num = |v: &serde_json::Value, digits: usize| {
            v.as_f64()
                .map_or("-".to_string(), |x| format!("{x:.digits$}"))
        };
        let classes: Vec<String> = affkp_core::Affordance::ALL[1..]
            .iter()
            .map(|a| num(&json["pck"][a.name()], 2))
            .collect();
        table += &format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            file.display(),
            num(&json["wfb"]["mean"], 2),
            num(&json["nmse"]["mean"], 2),
            num(&json["pck"]["mean"], 2),
            classes.join(" | "),
            json["matched"]
        );
    }
    affkp_core::write_bytes(args.out.join("votes.md"), table.as_bytes())?;
    crate::output::print(format!(
        "{} samples scored ({} skipped), {} voting configurations on one network run\n\n{table}",
        evals[0].gt.len(),
        evals[0].skipped.len(),
        evals.len()
    ))
}
