//! The evaluation report: per-class wFb, NMSE and PCK@t as the paper's
//! Tables I and II print them, and as JSON for tools.
//!
//! JSON shape (fixed; tools read it):
//!
//! ```json
//! {
//!   "wfb":  {"grasp": 0.74, "cut": 0.89, "scoop": null, "contain": 0.92, "pound": null, "wrap-grasp": 0.92, "mean": 0.87},
//!   "nmse": {"grasp": 0.39, ..., "mean": 0.27},
//!   "pck":  {"grasp": 42.91, ..., "mean": 67.61},
//!   "matched": 120, "missed": 7,
//!   "threshold": 0.3, "rule": "mean",
//!   "regions": {"grasp": {"gt": 40, "matched": 38, "missed": 2}, ...}
//! }
//! ```
//!
//! An evaluation that measured the network's offsets against the truth
//! adds `"offset_lengths": [{"from_m": 0.0, "to_m": 0.04, "count": 26512,
//! "true_mean_m": 0.024, "predicted_mean_m": 0.028, "error_mean_m": 0.03},
//! ...]` ([`crate::OffsetBin`]; the last bin's `to_m` is `null`), and
//! `"pair_direction": {"grasp": 97.1, "cut": 51.3, ..., "mean": 80.2}`,
//! the percentage of region points whose predicted kp1 -> kp2 points the
//! true way ([`crate::PairDirection`]; `null` for a class with no region
//! whose kp1 and kp2 are fixed).
//!
//! PCK is in percent, as the paper prints it; `null` marks a class absent
//! from the ground truth (or, for NMSE, a class with no matched region);
//! `mean` is the mean over the classes that have a value.

use std::fmt::Write as _;

use affkp_core::Affordance;
use serde::{Deserialize, Serialize};

use crate::classwise::WfbAccumulator;
use crate::keypoint_metrics::{KeypointEvaluation, PckRule};
use crate::offsets::{OffsetBin, OffsetCalibration, PairDirection};

/// One value per foreground class and their mean; serialised as an object
/// keyed by class name plus `"mean"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "ClassTableJson", into = "ClassTableJson")]
pub struct ClassTable {
    /// Values in [`Affordance::FOREGROUND`] order.
    pub values: [Option<f64>; 6],
}

impl ClassTable {
    /// A table of the given values.
    pub fn new(values: [Option<f64>; 6]) -> Self {
        ClassTable { values }
    }

    /// The value of `class` (`None` for background or no value).
    pub fn get(&self, class: Affordance) -> Option<f64> {
        Affordance::FOREGROUND
            .iter()
            .position(|&a| a == class)
            .and_then(|k| self.values[k])
    }

    /// The mean over the classes that have a value.
    pub fn mean(&self) -> Option<f64> {
        let v: Vec<f64> = self.values.iter().flatten().copied().collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

#[derive(Serialize, Deserialize)]
struct ClassTableJson {
    grasp: Option<f64>,
    cut: Option<f64>,
    scoop: Option<f64>,
    contain: Option<f64>,
    pound: Option<f64>,
    #[serde(rename = "wrap-grasp")]
    wrap_grasp: Option<f64>,
    mean: Option<f64>,
}

impl From<ClassTable> for ClassTableJson {
    fn from(t: ClassTable) -> Self {
        let [grasp, cut, scoop, contain, pound, wrap_grasp] = t.values;
        ClassTableJson {
            grasp,
            cut,
            scoop,
            contain,
            pound,
            wrap_grasp,
            mean: t.mean(),
        }
    }
}

impl From<ClassTableJson> for ClassTable {
    fn from(j: ClassTableJson) -> Self {
        ClassTable::new([j.grasp, j.cut, j.scoop, j.contain, j.pound, j.wrap_grasp])
    }
}

/// Region counts of one class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionCounts {
    /// GT regions.
    pub gt: usize,
    /// GT regions with a matched prediction.
    pub matched: usize,
    /// GT regions without one.
    pub missed: usize,
}

/// Per-class region counts, keyed by class name in JSON.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassCounts {
    /// grasp.
    pub grasp: RegionCounts,
    /// cut.
    pub cut: RegionCounts,
    /// scoop.
    pub scoop: RegionCounts,
    /// contain.
    pub contain: RegionCounts,
    /// pound.
    pub pound: RegionCounts,
    /// wrap-grasp.
    #[serde(rename = "wrap-grasp")]
    pub wrap_grasp: RegionCounts,
}

/// The evaluation report (module docs give its JSON form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Weighted F-measure per class.
    pub wfb: ClassTable,
    /// NMSE_aff per class.
    pub nmse: ClassTable,
    /// PCK_aff@threshold per class, percent.
    pub pck: ClassTable,
    /// Matched GT regions, all classes.
    pub matched: usize,
    /// Missed GT regions, all classes.
    pub missed: usize,
    /// The PCK threshold, in units of d_aff.
    pub threshold: f64,
    /// The PCK rule.
    pub rule: PckRule,
    /// Region counts per class.
    pub regions: ClassCounts,
    /// The network's keypoint offsets binned by true length
    /// ([`crate::OffsetCalibration`]), where the evaluation measured them
    /// (key `offset_lengths`, absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_lengths: Option<Vec<OffsetBin>>,
    /// Per class, the percentage of region points whose predicted
    /// kp1 -> kp2 points the true way ([`crate::PairDirection`]), where the
    /// evaluation measured it (key `pair_direction`, absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pair_direction: Option<ClassTable>,
}

impl Default for Report {
    fn default() -> Self {
        Report {
            wfb: ClassTable::default(),
            nmse: ClassTable::default(),
            pck: ClassTable::default(),
            matched: 0,
            missed: 0,
            threshold: 0.3,
            rule: PckRule::Mean,
            regions: ClassCounts::default(),
            offset_lengths: None,
            pair_direction: None,
        }
    }
}

fn fmt_value(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |x| format!("{x:.2}"))
}

/// The paper's short column names (Table I/II write "w-grasp").
fn paper_name(a: Affordance) -> &'static str {
    match a {
        Affordance::WrapGrasp => "w-grasp",
        other => other.name(),
    }
}

impl Report {
    /// An empty report (every value `null`) with PCK threshold 0.3, rule mean.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the wFb row from per-class accumulated scores.
    pub fn with_wfb(mut self, wfb: &WfbAccumulator) -> Self {
        self.wfb = ClassTable::new(wfb.class_scores());
        self
    }

    /// Sets NMSE, PCK@`threshold` (rule `rule`) and the counts.
    pub fn with_keypoints(
        mut self,
        kp: &KeypointEvaluation,
        threshold: f64,
        rule: PckRule,
    ) -> Self {
        let mut nmse = [None; 6];
        let mut pck = [None; 6];
        let mut counts = [RegionCounts::default(); 6];
        for (k, &a) in Affordance::FOREGROUND.iter().enumerate() {
            if let Some(c) = kp.class(a) {
                nmse[k] = c.nmse();
                pck[k] = c.pck(threshold, rule).map(|p| 100.0 * p);
                counts[k] = RegionCounts {
                    gt: c.gt_regions,
                    matched: c.matched(),
                    missed: c.missed(),
                };
            }
        }
        self.nmse = ClassTable::new(nmse);
        self.pck = ClassTable::new(pck);
        self.matched = kp.matched();
        self.missed = kp.missed();
        self.threshold = threshold;
        self.rule = rule;
        let [grasp, cut, scoop, contain, pound, wrap_grasp] = counts;
        self.regions = ClassCounts {
            grasp,
            cut,
            scoop,
            contain,
            pound,
            wrap_grasp,
        };
        self
    }

    /// Sets the offset lengths (`offset_lengths` in JSON) from a
    /// calibration; an empty one (no pair added) leaves them absent.
    pub fn with_offset_calibration(mut self, c: &OffsetCalibration) -> Self {
        self.offset_lengths = (c.count() > 0).then(|| c.bins());
        self
    }

    /// Sets the kp1 -> kp2 direction shares (`pair_direction` in JSON);
    /// an empty accumulator leaves them absent.
    pub fn with_pair_direction(mut self, d: &PairDirection) -> Self {
        self.pair_direction = (d.count() > 0).then(|| ClassTable::new(d.right_percent()));
        self
    }

    /// The report as JSON (module docs).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("a report is plain data")
    }

    /// The report as Markdown in the paper's layout: Table I (one row per
    /// class, wFb) and Table II (NMSE and PCK rows, one column per class),
    /// two decimals, `-` for no value; then, where the evaluation measured
    /// them, the kp1 -> kp2 direction shares (percent) and the offset
    /// lengths per bin (centimetres, one decimal).
    ///
    /// ```
    /// use affkp_metrics::{ClassTable, Report};
    /// let mut r = Report::new();
    /// r.wfb = ClassTable::new([Some(0.74), Some(0.891), None, None, None, None]);
    /// let md = r.to_markdown();
    /// assert!(md.contains("| grasp | 0.74 |"));
    /// assert!(md.contains("| average | 0.82 |"));
    /// assert!(md.contains("| NMSE | - | - | - | - | - | - | - |"));
    /// ```
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "| Affordance | wFb |");
        let _ = writeln!(s, "|---|---|");
        for (k, &a) in Affordance::FOREGROUND.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {} |",
                paper_name(a),
                fmt_value(self.wfb.values[k])
            );
        }
        let _ = writeln!(s, "| average | {} |", fmt_value(self.wfb.mean()));
        s.push('\n');
        let names: Vec<&str> = Affordance::FOREGROUND
            .iter()
            .map(|&a| paper_name(a))
            .collect();
        let _ = writeln!(s, "| Affordance | {} | mean |", names.join(" | "));
        let _ = writeln!(s, "|---|{}---|", "---|".repeat(6));
        for (label, table) in [
            ("NMSE".to_owned(), &self.nmse),
            (format!("PCK@{}", self.threshold), &self.pck),
        ] {
            let cells: Vec<String> = table.values.iter().map(|&v| fmt_value(v)).collect();
            let _ = writeln!(
                s,
                "| {label} | {} | {} |",
                cells.join(" | "),
                fmt_value(table.mean())
            );
        }
        let _ = writeln!(
            s,
            "\nGT regions matched: {}, missed: {} (PCK rule: {}).",
            self.matched, self.missed, self.rule
        );
        if let Some(d) = &self.pair_direction {
            let cells: Vec<String> = d.values.iter().map(|&v| fmt_value(v)).collect();
            let _ = writeln!(
                s,
                "\nPoints whose predicted kp1 -> kp2 points the true way (%):\n\n\
                 | Affordance | {} | mean |\n|---|{}---|\n| kp1 -> kp2 | {} | {} |",
                names.join(" | "),
                "---|".repeat(6),
                cells.join(" | "),
                fmt_value(d.mean())
            );
        }
        if let Some(bins) = &self.offset_lengths {
            let _ = writeln!(
                s,
                "\nKeypoint offsets by true length (cm):\n\n\
                 | true length | pairs | true mean | predicted mean | error |\n\
                 |---|---|---|---|---|"
            );
            let cm = |v: Option<f64>| v.map_or("-".to_owned(), |m| format!("{:.1}", 100.0 * m));
            for b in bins {
                let range = match b.to_m {
                    Some(to) => format!("{:.0}-{:.0}", 100.0 * b.from_m, 100.0 * to),
                    None => format!(">= {:.0}", 100.0 * b.from_m),
                };
                let _ = writeln!(
                    s,
                    "| {range} | {} | {} | {} | {} |",
                    b.count,
                    cm(b.true_mean_m),
                    cm(b.predicted_mean_m),
                    cm(b.error_mean_m)
                );
            }
        }
        s
    }
}
