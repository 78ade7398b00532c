//! The report's JSON contract, Markdown layout and PCK-curve picture.

use affkp_core::{Affordance, Keypoints, Region, Symmetry};
use affkp_metrics::{
    GtImage, GtRegion, PckRule, PredImage, Report, WfbAccumulator, evaluate_keypoints,
};
use ndarray::Array2;

fn quad(x: f64) -> Keypoints {
    Keypoints::from_arrays([
        [x - 1.0, 0.0, 1.0],
        [x + 1.0, 0.0, 1.0],
        [x, 1.0, 1.0],
        [x, -1.0, 1.0],
    ])
}

fn sample_report() -> Report {
    let g = vec![GtImage {
        name: "a".into(),
        regions: vec![
            GtRegion {
                affordance: Affordance::Grasp,
                keypoints: quad(0.0),
                symmetry: Symmetry::None,
            },
            GtRegion {
                affordance: Affordance::Grasp,
                keypoints: quad(5.0),
                symmetry: Symmetry::None,
            },
            GtRegion {
                affordance: Affordance::WrapGrasp,
                keypoints: quad(9.0),
                symmetry: Symmetry::Both,
            },
        ],
    }];
    let p = vec![PredImage {
        name: "a".into(),
        regions: vec![
            Region::new(Affordance::Grasp, quad(0.1), vec![], 0.9),
            Region::new(Affordance::WrapGrasp, quad(9.5), vec![], 0.8),
        ],
    }];
    let kp = evaluate_keypoints(&g, &p).unwrap();
    // wFb: one image where grasp is predicted perfectly (hard labels) and
    // cut is missing from the prediction (score 0: cut GT in the interior).
    let mut labels = Array2::<u8>::zeros((20, 20));
    labels.slice_mut(ndarray::s![3..8, 3..8]).fill(1);
    labels.slice_mut(ndarray::s![11..16, 11..16]).fill(2);
    let mut pred = labels.clone();
    pred.mapv_inplace(|l| if l == 2 { 0 } else { l });
    let mut acc = WfbAccumulator::new();
    acc.add_labels(pred.view(), labels.view()).unwrap();
    Report::new()
        .with_wfb(&acc)
        .with_keypoints(&kp, 0.3, PckRule::Mean)
}

#[test]
fn json_has_the_fixed_shape() {
    let j = sample_report().to_json();
    let names = [
        "grasp",
        "cut",
        "scoop",
        "contain",
        "pound",
        "wrap-grasp",
        "mean",
    ];
    for table in ["wfb", "nmse", "pck"] {
        let obj = j[table].as_object().unwrap();
        assert_eq!(obj.len(), 7, "{table}");
        for n in names {
            assert!(obj.contains_key(n), "{table}.{n}");
        }
    }
    assert_eq!(j["wfb"]["grasp"], 1.0);
    assert_eq!(j["wfb"]["cut"], 0.0);
    assert!(j["wfb"]["scoop"].is_null());
    assert_eq!(j["wfb"]["mean"], 0.5);
    // d_aff = 1 for both classes; grasp: one exact-ish match (0.1) and a
    // miss -> PCK 50 %; wrap-grasp off by 0.5 -> wrong at 0.3.
    assert!((j["nmse"]["grasp"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    assert!((j["nmse"]["wrap-grasp"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert_eq!(j["pck"]["grasp"], 50.0);
    assert_eq!(j["pck"]["wrap-grasp"], 0.0);
    assert_eq!(j["pck"]["mean"], 25.0);
    assert!(j["pck"]["cut"].is_null());
    assert_eq!(j["matched"], 2);
    assert_eq!(j["missed"], 1);
    assert_eq!(j["rule"], "mean");
    assert_eq!(j["regions"]["grasp"]["gt"], 2);
    assert_eq!(j["regions"]["grasp"]["missed"], 1);
    // Round trip.
    let back: Report = serde_json::from_value(j).unwrap();
    assert_eq!(back, sample_report());
}

#[test]
fn markdown_follows_the_paper_tables() {
    let md = sample_report().to_markdown();
    assert!(md.contains("| Affordance | wFb |"));
    assert!(md.contains("| grasp | 1.00 |"));
    assert!(md.contains("| cut | 0.00 |"));
    assert!(md.contains("| scoop | - |"));
    assert!(md.contains("| average | 0.50 |"));
    assert!(md.contains("| Affordance | grasp | cut | scoop | contain | pound | w-grasp | mean |"));
    assert!(
        md.contains("| NMSE | 0.10 | - | - | - | - | 0.50 | 0.30 |"),
        "{md}"
    );
    assert!(
        md.contains("| PCK@0.3 | 50.00 | - | - | - | - | 0.00 | 25.00 |"),
        "{md}"
    );
}

#[cfg(feature = "plot")]
#[test]
fn pck_curve_png_has_one_coloured_line_per_class() {
    let g = vec![GtImage {
        name: "a".into(),
        regions: vec![
            GtRegion {
                affordance: Affordance::Grasp,
                keypoints: quad(0.0),
                symmetry: Symmetry::None,
            },
            GtRegion {
                affordance: Affordance::Cut,
                keypoints: quad(5.0),
                symmetry: Symmetry::None,
            },
        ],
    }];
    let p = vec![PredImage {
        name: "a".into(),
        regions: vec![Region::new(Affordance::Grasp, quad(0.2), vec![], 1.0)],
    }];
    let kp = evaluate_keypoints(&g, &p).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pck.png");
    affkp_metrics::write_pck_curves_png(&kp, PckRule::Mean, &path).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (800, 560));
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count(Affordance::Grasp.color()) > 500);
    assert!(count(Affordance::Cut.color()) > 500);
    // Classes without GT are not drawn.
    assert_eq!(count(Affordance::Scoop.color()), 0);
    // A directory is not a writable file.
    assert!(affkp_metrics::write_pck_curves_png(&kp, PckRule::Mean, dir.path()).is_err());
}
