//! Our on-disk layout: a synthesized data set reads back bit for bit, and
//! broken files give typed errors naming the file.

use std::sync::atomic::{AtomicUsize, Ordering};

use affkp_core::{CoreError, LabelImage};
use affkp_data::{
    DataError, Dataset, ExampleConfig, Sample, SceneConfig, Split, SynthConfig, generate, mix,
    sample_id, synthesize,
};

fn small_set(dir: &std::path::Path, scenes: usize) -> SynthConfig {
    let config = SynthConfig {
        scene: SceneConfig::with_size(64, 48).unwrap(),
        scenes,
        seed: 5,
        test_share: 0.25,
    };
    let calls = AtomicUsize::new(0);
    let summary = synthesize(dir, &config, &|| {
        calls.fetch_add(1, Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(
        calls.load(Ordering::Relaxed),
        scenes,
        "one progress call per sample"
    );
    assert_eq!(summary.train.len() + summary.test.len(), scenes);
    config
}

#[test]
fn synthesized_set_reads_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let config = small_set(dir.path(), 8);
    let train = Dataset::open(dir.path(), Split::Train).unwrap();
    let test = Dataset::open(dir.path(), Split::Test).unwrap();
    let all = Dataset::open(dir.path(), Split::All).unwrap();
    assert_eq!((train.len(), test.len(), all.len()), (6, 2, 8));
    assert_eq!(*all.camera(), config.scene.camera);
    let mut ids: Vec<_> = all.ids().to_vec();
    ids.sort();
    assert_eq!(ids, (0..8).map(sample_id).collect::<Vec<_>>());
    for (i, id) in all.ids().iter().enumerate() {
        let n: u64 = id.parse().unwrap();
        let expected = generate(&config.scene, mix(config.seed, n)).unwrap();
        let read = all.sample(i).unwrap();
        // PNG is lossless: the images are equal.
        assert_eq!(
            (&read.rgb, &read.depth, &read.label, &read.instance),
            (
                &expected.rgb,
                &expected.depth,
                &expected.label,
                &expected.instance
            ),
            "sample {id}"
        );
        // JSON keeps the keypoints to the last bit or two (serde_json's
        // default float parser is not exactly round-trip).
        assert_eq!(read.regions.len(), expected.regions.len());
        for (a, b) in read.regions.iter().zip(&expected.regions) {
            assert_eq!(
                (a.affordance, a.instance, a.symmetry, a.points, &a.tool),
                (b.affordance, b.instance, b.symmetry, b.points, &b.tool)
            );
            assert!(a.keypoints.mean_distance(&b.keypoints) < 1e-15);
        }
        assert_eq!(all.regions(i).unwrap(), read.regions);
    }
    assert!(matches!(
        all.sample(8),
        Err(DataError::IndexOutOfRange { index: 8, len: 8 })
    ));
    // The same seed on fewer threads writes the same files.
    let again = tempfile::tempdir().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    pool.install(|| synthesize(again.path(), &config, &|| {}).unwrap());
    for id in all.ids() {
        for suffix in ["rgb.png", "depth.png", "keypoints.json"] {
            let f = format!("{id}_{suffix}");
            assert_eq!(
                std::fs::read(dir.path().join(&f)).unwrap(),
                std::fs::read(again.path().join(&f)).unwrap(),
                "{f}"
            );
        }
    }
}

#[test]
fn broken_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    small_set(dir.path(), 2);
    let ds = Dataset::open(dir.path(), Split::All).unwrap();
    let cam = *ds.camera();
    let id = ds.ids()[0].clone();
    let p = |s: &str| dir.path().join(format!("{id}_{s}"));
    let read = || Sample::read(dir.path(), &id, &cam);
    let original_rgb = std::fs::read(p("rgb.png")).unwrap();

    // Truncated PNG.
    std::fs::write(p("rgb.png"), &original_rgb[..original_rgb.len() / 2]).unwrap();
    let e = read().unwrap_err();
    assert!(matches!(e, DataError::Core(CoreError::Image { .. })), "{e}");
    assert!(e.to_string().contains("rgb.png"), "{e}");
    std::fs::write(p("rgb.png"), &original_rgb).unwrap();

    // A label image of the wrong size.
    let original_label = std::fs::read(p("label.png")).unwrap();
    LabelImage::from_array(ndarray::Array2::zeros((10, 10)))
        .write_png(p("label.png"))
        .unwrap();
    match read() {
        Err(DataError::SizeMismatch {
            path,
            actual: (10, 10),
            expected: (64, 48),
            ..
        }) => {
            assert!(path.ends_with(format!("{id}_label.png")))
        }
        other => panic!("{other:?}"),
    }
    // A label id that is not an affordance.
    let mut bad = ndarray::Array2::<u8>::zeros((48, 64));
    bad[[3, 7]] = 9;
    LabelImage::from_array(bad)
        .write_png(p("label.png"))
        .unwrap();
    assert!(matches!(
        read(),
        Err(DataError::BadLabel {
            u: 7,
            v: 3,
            id: 9,
            ..
        })
    ));
    std::fs::write(p("label.png"), original_label).unwrap();

    // Missing and corrupt keypoint files.
    let kp = std::fs::read_to_string(p("keypoints.json")).unwrap();
    std::fs::remove_file(p("keypoints.json")).unwrap();
    let e = read().unwrap_err();
    assert!(
        matches!(e, DataError::Io { .. }) && e.to_string().contains("keypoints.json"),
        "{e}"
    );
    std::fs::write(
        p("keypoints.json"),
        kp.replacen("\"affordance\": \"", "\"affordance\": \"x", 1),
    )
    .unwrap();
    let e = read().unwrap_err();
    assert!(
        matches!(e, DataError::Json { .. }) && e.to_string().contains("keypoints.json"),
        "{e}"
    );
    std::fs::write(p("keypoints.json"), &kp).unwrap();
    assert!(read().is_ok());

    // A bad split file and a missing camera.
    std::fs::write(dir.path().join("test.txt"), "000001\nnot/an/id\n").unwrap();
    assert!(matches!(
        Dataset::open(dir.path(), Split::Test),
        Err(DataError::Parse { line: 2, .. })
    ));
    std::fs::remove_file(dir.path().join("camera.json")).unwrap();
    assert!(
        Dataset::open(dir.path(), Split::Train)
            .unwrap_err()
            .to_string()
            .contains("camera.json")
    );
}

#[test]
fn bad_configurations_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = SynthConfig {
        scene: SceneConfig::with_size(32, 24).unwrap(),
        scenes: 1,
        seed: 0,
        test_share: 1.5,
    };
    assert!(matches!(
        synthesize(dir.path(), &config, &|| {}),
        Err(DataError::InvalidConfig(_))
    ));
    config.test_share = 0.5;
    config.scene.categories.clear();
    assert!(matches!(
        synthesize(dir.path(), &config, &|| {}),
        Err(DataError::InvalidConfig(_))
    ));
}

#[test]
fn epochs_and_batches() {
    let dir = tempfile::tempdir().unwrap();
    small_set(dir.path(), 6);
    let ds = Dataset::open(dir.path(), Split::All).unwrap();
    let order = ds.epoch_order(3);
    let mut sorted = order.clone();
    sorted.sort();
    assert_eq!(sorted, (0..6).collect::<Vec<_>>());
    assert_eq!(order, ds.epoch_order(3));
    assert!(
        (0..10).any(|e| ds.epoch_order(e) != order),
        "epochs reshuffle"
    );
    let mut config = ExampleConfig::default();
    config.cloud.num_points = Some(100);
    config.cloud.min_valid = 50;
    let batch = ds.batch(&order[..3], &config, 9).unwrap();
    for (k, ex) in batch.iter().enumerate() {
        let i = order[k];
        assert_eq!(*ex, ds.example(i, &config, mix(9, i as u64)).unwrap());
    }
}
