//! PointNet++'s index computations against brute-force references.

use affkp_model::geometry::{ball_query, farthest_point_sample, three_nn, three_nn_brute};
use proptest::prelude::*;

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// FPS by its definition, O(n * count), ties to the lower index.
fn fps_reference(p: &[[f32; 3]], count: usize) -> Vec<u32> {
    let mut chosen = vec![0usize];
    while chosen.len() < count.min(p.len()) {
        let mut best = (-1.0f32, 0usize);
        for (i, &q) in p.iter().enumerate() {
            let d = chosen
                .iter()
                .map(|&c| d2(q, p[c]))
                .fold(f32::INFINITY, f32::min);
            if d > best.0 {
                best = (d, i);
            }
        }
        chosen.push(best.1);
    }
    chosen.into_iter().map(|i| i as u32).collect()
}

fn cloud() -> impl Strategy<Value = Vec<[f32; 3]>> {
    prop::collection::vec(prop::array::uniform3(-1.0f32..1.0), 1..300)
}

proptest! {
    #[test]
    fn fps_matches_its_definition(p in cloud(), count in 1usize..64) {
        prop_assert_eq!(farthest_point_sample(&p, count), fps_reference(&p, count));
    }

    #[test]
    fn ball_query_takes_the_first_points_in_reach(p in cloud(), r in 0.05f32..1.0, k in 1usize..20) {
        let centres: Vec<[f32; 3]> = p.iter().step_by(7).copied().collect();
        let idx = ball_query(&p, &centres, r, k);
        prop_assert_eq!(idx.len(), centres.len() * k);
        for (j, c) in centres.iter().enumerate() {
            let inside: Vec<u32> = (0..p.len() as u32).filter(|&i| d2(p[i as usize], *c) <= r * r).collect();
            let row = &idx[j * k..(j + 1) * k];
            let m = inside.len().min(k);
            prop_assert_eq!(&row[..m], &inside[..m]);
            // Padding repeats the first one found.
            prop_assert!(row[m..].iter().all(|&x| x == inside[0]));
        }
    }

    #[test]
    fn three_nn_finds_the_nearest_and_weights_sum_to_one(known in cloud(), query in cloud()) {
        let (idx, w) = three_nn(&known, &query);
        let (bidx, bw) = three_nn_brute(&known, &query);
        for q in 0..query.len() {
            let mut got: Vec<f32> = idx[3 * q..3 * q + 3].iter().map(|&i| d2(known[i as usize], query[q])).collect();
            let mut want: Vec<f32> = bidx[3 * q..3 * q + 3].iter().map(|&i| d2(known[i as usize], query[q])).collect();
            got.sort_by(f32::total_cmp);
            want.sort_by(f32::total_cmp);
            for (a, b) in got.iter().zip(&want) {
                prop_assert!((a - b).abs() <= 1e-6 * (1.0 + b));
            }
            let s: f32 = w[3 * q..3 * q + 3].iter().sum();
            prop_assert!((s - 1.0).abs() < 1e-5);
            let sb: f32 = bw[3 * q..3 * q + 3].iter().sum();
            prop_assert!((sb - 1.0).abs() < 1e-5);
            // The nearest neighbour gets the largest weight.
            prop_assert!(w[3 * q] + 1e-6 >= w[3 * q + 1] && w[3 * q + 1] + 1e-6 >= w[3 * q + 2]);
        }
    }
}

#[test]
fn three_nn_weights_by_hand() {
    // Query at the origin; known points at distances 1, 2 and 4.
    let known = [
        [1.0, 0.0, 0.0],
        [0.0, 2.0, 0.0],
        [0.0, 0.0, 4.0],
        [9.0, 9.0, 9.0],
    ];
    let (idx, w) = three_nn(&known, &[[0.0, 0.0, 0.0]]);
    assert_eq!(idx, vec![0, 1, 2]);
    // 1/1 : 1/2 : 1/4 normalised = 4/7, 2/7, 1/7.
    for (got, want) in w.iter().zip([4.0 / 7.0, 2.0 / 7.0, 1.0 / 7.0]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

#[test]
fn fps_of_a_line_takes_the_ends_first() {
    let p: Vec<[f32; 3]> = (0..11).map(|i| [i as f32, 0.0, 0.0]).collect();
    assert_eq!(farthest_point_sample(&p, 3), vec![0, 10, 5]);
    assert!(farthest_point_sample(&[], 3).is_empty());
    assert_eq!(farthest_point_sample(&p[..2], 5), vec![0, 1]);
}

/// The `small` preset cut to two SA levels of 8 and 2 centres, and a
/// curled line of 40 points around z = 0.5 m whose size `scale` multiplies.
fn two_levels(scale: f32) -> (affkp_model::FakpConfig, Vec<[f32; 3]>) {
    let mut c = affkp_model::FakpConfig::small();
    c.sa.truncate(2);
    c.fp.truncate(2);
    c.sa[0].npoint = 8;
    c.sa[1].npoint = 2;
    let pts = (0..40)
        .map(|i| {
            let t = i as f32;
            [
                scale * 0.01 * (t * 0.7).sin(),
                scale * 0.002 * t,
                0.5 + scale * 0.01 * (t * 1.3).cos(),
            ]
        })
        .collect();
    (c, pts)
}

#[test]
fn fp_rel_xyz_gives_each_point_its_offsets_from_its_three_coarse_neighbours() {
    let (mut c, pts) = two_levels(2.0);
    c.fp_rel_xyz = Some(true);
    let plan = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
    // The last FP step interpolates SA level 0's centres (FPS of the input)
    // back to the input points; the unit is that level's largest radius.
    let centres: Vec<[f32; 3]> = farthest_point_sample(&pts, 8)
        .into_iter()
        .map(|i| pts[i as usize])
        .collect();
    let unit = c.sa[0].radii_m.iter().copied().fold(0.0, f32::max);
    let last = &plan.fp[1];
    assert_eq!(last.rel_xyz.len(), pts.len() * 9);
    for (q, p) in pts.iter().enumerate() {
        let (nn, _) = three_nn_brute(&centres, std::slice::from_ref(p));
        for j in 0..3 {
            let k = last.index[3 * q + j] as usize;
            // Ties may pick either centre; the distance must be the brute
            // force's j-th nearest.
            assert!((d2(*p, centres[k]) - d2(*p, centres[nn[j] as usize])).abs() < 1e-9);
            for a in 0..3 {
                let want = (p[a] - centres[k][a]) / unit;
                let got = last.rel_xyz[9 * q + 3 * j + a];
                assert!(
                    (want - got).abs() <= 1e-5,
                    "point {q} nn {j} axis {a}: {got} != {want}"
                );
            }
        }
    }
    // Each FP step has one row of 9 per fine point.
    assert_eq!(plan.fp[0].rel_xyz.len(), 8 * 9);
    // Off, or absent (older model folders): no offsets.
    for off in [Some(false), None] {
        c.fp_rel_xyz = off;
        let plan = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
        assert!(plan.fp.iter().all(|f| f.rel_xyz.is_empty()));
    }
}

#[test]
fn normalize_xyz_divides_the_grouped_offsets_by_each_balls_radius() {
    let (mut c, pts) = two_levels(1.0);
    c.normalize_xyz = Some(false);
    let raw = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
    c.normalize_xyz = Some(true);
    let unit = affkp_model::GeometryPlan::new(&c, &[pts]);
    for (l, (a, b)) in raw.sa.iter().zip(&unit.sa).enumerate() {
        for (s, (ga, gb)) in a.groups.iter().zip(&b.groups).enumerate() {
            let r = c.sa[l].radii_m[s];
            assert_eq!(ga.index, gb.index, "same neighbours");
            for (x, y) in ga.rel_xyz.iter().zip(&gb.rel_xyz) {
                assert!(
                    (x / r - y).abs() <= 1e-6,
                    "level {l} scale {s}: {x} / {r} != {y}"
                );
                // Inside the ball, so within the unit cube once normalised.
                assert!(y.abs() <= 1.0 + 1e-6);
            }
        }
    }
    // Absent (older model folders) means off.
    c.normalize_xyz = None;
    let old = affkp_model::GeometryPlan::new(
        &c,
        &[(0..40).map(|i| [0.0, 0.002 * i as f32, 0.5]).collect()],
    );
    assert!(
        old.sa[0].groups[0]
            .rel_xyz
            .iter()
            .all(|v| v.abs() <= 0.02 + 1e-6)
    );
}

#[test]
fn shuffle_points_groups_a_balls_points_from_all_around_its_centre() {
    // A 60 x 60 grid, 5 mm apart, in raster order (rows of increasing y),
    // as a depth image's cloud comes. A 4 cm ball holds about 200 of its
    // points; the first 16 in index order are its lowest rows, a cap on
    // one side of the centre. Shuffled, the 16 are spread around it.
    let mut c = affkp_model::FakpConfig::small();
    c.sa.truncate(1);
    c.fp.truncate(1);
    c.sa[0].npoint = 64;
    c.normalize_xyz = Some(true);
    let pts: Vec<[f32; 3]> = (0..3600)
        .map(|i| [0.005 * (i % 60) as f32, 0.005 * (i / 60) as f32, 0.5])
        .collect();
    let mut mean_rel_y = |shuffle: Option<bool>| {
        c.shuffle_points = shuffle;
        let plan = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
        // The larger scale (radius 4 cm), centres at least a radius inside
        // the grid; offsets in radii.
        let g = &plan.sa[0].groups[1];
        let (mut sum, mut n) = (0.0f64, 0usize);
        for (j, group) in g.rel_xyz.chunks(3 * g.nsample).enumerate() {
            // The centre, from the first grouped point and its offset.
            let first = g.index[j * g.nsample] as usize;
            let cy = pts[first][1] - group[1] * c.sa[0].radii_m[1];
            if !(0.04..=0.255).contains(&cy) {
                continue;
            }
            sum += group.chunks(3).map(|o| o[1] as f64).sum::<f64>();
            n += g.nsample;
        }
        assert!(n >= 16 * 10, "{n} grouped points inside");
        sum / n as f64
    };
    let raster = mean_rel_y(None);
    let shuffled = mean_rel_y(Some(true));
    assert!(raster < -0.5, "raster order: mean offset {raster} radii");
    assert!(
        shuffled.abs() < 0.1,
        "shuffled: mean offset {shuffled} radii"
    );
    // Shuffled or not, every group holds points of its ball only.
    c.shuffle_points = Some(true);
    let plan = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
    for g in &plan.sa[0].groups {
        assert!(g.rel_xyz.chunks(3).all(|o| o[0].hypot(o[1]) <= 1.0 + 1e-5));
    }
    // The same order on every call: inference is deterministic.
    assert_eq!(
        affkp_model::shuffled_order(3600),
        affkp_model::shuffled_order(3600)
    );
    let again = affkp_model::GeometryPlan::new(&c, std::slice::from_ref(&pts));
    assert_eq!(plan.sa[0].groups[1].index, again.sa[0].groups[1].index);
}
