//! Each rule's axes on hand-built keypoints of real tools (a knife, a mug,
//! a bowl, a spoon, a hammer), in the camera frame (x right, y down, z
//! forward). Every expected axis below is worked out by hand in the
//! comment next to it from the design's rules (the table in
//! `affkp_frames::rules`).

use affkp_core::{Affordance, Keypoints};
use affkp_frames::{
    AffordanceFrame, FrameTolerance, Preference, frame_from, natural_symmetry, preferred_frame,
};
use nalgebra::{Point3, Vector3};

const EPS: f64 = 1e-12;

fn kp(p: [[f64; 3]; 4]) -> Keypoints {
    Keypoints::from_arrays(p)
}

fn assert_vec(actual: Vector3<f64>, expected: [f64; 3], what: &str) {
    let e = Vector3::from(expected);
    assert!((actual - e).norm() < EPS, "{what}: {actual:?} != {e:?}");
}

fn assert_point(actual: Point3<f64>, expected: [f64; 3], what: &str) {
    assert_vec(actual.coords, expected, what);
}

fn assert_axes(f: &AffordanceFrame, x: [f64; 3], y: [f64; 3], z: [f64; 3]) {
    assert_vec(f.x_axis().into_inner(), x, "x");
    assert_vec(f.y_axis().into_inner(), y, "y");
    assert_vec(f.z_axis().into_inner(), z, "z");
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < EPS
}

#[test]
fn knife_handle_grasp() {
    // Handle along camera x; kp2 - kp1 = (0.1, 0.02, 0) is not orthogonal
    // to y, so Gram-Schmidt must drop its y part.
    let k = kp([
        [-0.10, -0.01, 0.5],
        [0.0, 0.01, 0.5],
        [-0.05, -0.01, 0.5],
        [-0.05, 0.01, 0.5],
    ]);
    let f = frame_from(Affordance::Grasp, &k).unwrap();
    // origin = mean: x (-0.1 + 0 - 0.05 - 0.05) / 4 = -0.05, y 0, z 0.5
    assert_point(f.origin(), [-0.05, 0.0, 0.5], "origin");
    // y = kp3 -> kp4 = (0, 0.02, 0)/0.02; x = (0.1, 0.02, 0) minus its y part;
    // z = x × y = (1,0,0) × (0,1,0) = (0,0,1).
    assert_axes(&f, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    assert!(close(f.width_m.unwrap(), 0.02));
    assert_eq!(f.contact, None);
    assert_eq!(f.direction, None);
    assert_eq!(f.opening_size_m, None);

    // z points away from the camera; the preferred frame swaps kp3/kp4:
    // y = (0,-1,0), x unchanged, z = (1,0,0) × (0,-1,0) = (0,0,-1).
    let p = preferred_frame(
        Affordance::Grasp,
        &k,
        natural_symmetry(Affordance::Grasp),
        &Preference::default(),
        &FrameTolerance::default(),
    )
    .unwrap();
    assert_axes(&p, [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]);
    assert_point(p.origin(), [-0.05, 0.0, 0.5], "preferred origin");
    assert!(close(p.width_m.unwrap(), 0.02));
}

#[test]
fn knife_blade_cut() {
    // Spine kp1 above the edge kp2 (y down), heel kp3, tip kp4 slightly low.
    let k = kp([
        [0.06, -0.012, 0.5],
        [0.06, 0.012, 0.5],
        [0.0, 0.0, 0.5],
        [0.12, 0.004, 0.5],
    ]);
    let f = frame_from(Affordance::Cut, &k).unwrap();
    // origin = mean = (0.06, 0.001, 0.5)
    assert_point(f.origin(), [0.06, 0.001, 0.5], "origin");
    // y = (0, 0.024, 0)/0.024; x = (0.12, 0.004, 0) minus y part = (1,0,0);
    // z = (0,0,1).
    assert_axes(&f, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    assert_point(f.contact.unwrap(), [0.06, 0.012, 0.5], "contact = kp2");
    assert_vec(
        f.direction.unwrap().into_inner(),
        [0.0, 1.0, 0.0],
        "direction",
    );
    assert_eq!(f.width_m, None);
}

#[test]
fn mug_seen_from_the_side_contain_and_wrap_grasp() {
    // Upright mug (axis along camera -y), centre x = 0, z = 0.6, radius 0.04,
    // rim at y = -0.05.
    let rim = kp([
        [-0.04, -0.05, 0.6],
        [0.04, -0.05, 0.6],
        [0.0, -0.05, 0.56],
        [0.0, -0.05, 0.64],
    ]);
    let f = frame_from(Affordance::Contain, &rim).unwrap();
    assert_point(f.origin(), [0.0, -0.05, 0.6], "origin");
    // y = kp3 -> kp4 = (0,0,1); z = kp1 -> kp2 = (1,0,0);
    // x = y × z = (0,0,1) × (1,0,0) = (0,1,0).
    assert_axes(&f, [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]);
    assert_point(
        f.opening_center.unwrap(),
        [0.0, -0.05, 0.6],
        "opening centre",
    );
    let [long, short] = f.opening_size_m.unwrap();
    assert!(close(long, 0.08) && close(short, 0.08));

    // "From above" in the camera frame is -y: the preferred frame turns the
    // opening axis x up, (0,-1,0). Two orderings give that x; the first in
    // `Symmetry::orderings` is kp1/kp2 swapped: y = (0,0,1), z = (-1,0,0),
    // x = (0,0,1) × (-1,0,0) = (0,-1,0).
    let up = preferred_frame(
        Affordance::Contain,
        &rim,
        natural_symmetry(Affordance::Contain),
        &Preference::AlongDirection(Vector3::new(0.0, -1.0, 0.0)),
        &FrameTolerance::default(),
    )
    .unwrap();
    assert_axes(&up, [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]);

    // Wrap-grasp: kp1, kp2 across the body at y = 0; kp3 top edge and kp4
    // base on the side facing the camera (z = 0.56).
    let body = kp([
        [-0.04, 0.0, 0.6],
        [0.04, 0.0, 0.6],
        [0.0, -0.05, 0.56],
        [0.0, 0.05, 0.56],
    ]);
    let w = frame_from(Affordance::WrapGrasp, &body).unwrap();
    // origin = (kp3 + kp4)/2 = (0, 0, 0.56), not the quadruplet mean.
    assert_point(w.origin(), [0.0, 0.0, 0.56], "origin");
    // y = (1,0,0); x = kp3 -> kp4 = (0,1,0); z = (0,1,0) × (1,0,0) = (0,0,-1).
    assert_axes(&w, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]);
    assert!(close(w.width_m.unwrap(), 0.08));
    // z already faces the camera: the preferred frame keeps the detected order.
    let p = preferred_frame(
        Affordance::WrapGrasp,
        &body,
        natural_symmetry(Affordance::WrapGrasp),
        &Preference::default(),
        &FrameTolerance::default(),
    )
    .unwrap();
    assert_eq!(p, w);
}

#[test]
fn bowl_and_spoon_differ_in_opening_size() {
    // Bowl seen from above, rim slightly elliptical in view.
    let bowl = kp([
        [-0.08, 0.0, 0.5],
        [0.08, 0.0, 0.5],
        [0.0, -0.07, 0.5],
        [0.0, 0.07, 0.5],
    ]);
    let b = frame_from(Affordance::Contain, &bowl).unwrap();
    // y = (0,1,0); z = (1,0,0); x = (0,1,0) × (1,0,0) = (0,0,-1): toward the camera.
    assert_axes(&b, [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
    assert_point(b.origin(), [0.0, 0.0, 0.5], "bowl origin");
    let [bl, bs] = b.opening_size_m.unwrap();
    assert!(close(bl, 0.16) && close(bs, 0.14));

    // Spoon bowl, tilted: kp1 (nearer the handle) deeper than kp2.
    let spoon = kp([
        [0.10, 0.0, 0.52],
        [0.16, 0.0, 0.49],
        [0.13, -0.02, 0.505],
        [0.13, 0.02, 0.505],
    ]);
    let s = frame_from(Affordance::Scoop, &spoon).unwrap();
    // y = (0,1,0); z = (0.06, 0, -0.03)/|.| = (2,0,-1)/sqrt5;
    // x = y × z = (0,1,0) × (2,0,-1)/sqrt5 = (-1, 0, -2)/sqrt5.
    let r5 = 5f64.sqrt();
    assert_axes(
        &s,
        [-1.0 / r5, 0.0, -2.0 / r5],
        [0.0, 1.0, 0.0],
        [2.0 / r5, 0.0, -1.0 / r5],
    );
    // origin = mean: (0.13, 0, (0.52 + 0.49 + 0.505 + 0.505)/4 = 0.505)
    assert_point(s.origin(), [0.13, 0.0, 0.505], "spoon origin");
    let [sl, ss] = s.opening_size_m.unwrap();
    assert!(close(sl, (0.06f64 * 0.06 + 0.03 * 0.03).sqrt()) && close(ss, 0.04));
    assert!(
        sl < bl / 2.0 && ss < bs / 2.0,
        "a spoon is much smaller than a bowl"
    );
}

#[test]
fn spoon_handle_grasp() {
    // Handle along camera x, kp1 free end at x = 0, kp2 at the scoop x = 0.10,
    // gripper closing across it along -y this time.
    let k = kp([
        [0.0, 0.0, 0.5],
        [0.10, 0.0, 0.5],
        [0.05, 0.008, 0.5],
        [0.05, -0.008, 0.5],
    ]);
    let f = frame_from(Affordance::Grasp, &k).unwrap();
    // y = (0,-1,0); x = (1,0,0); z = (1,0,0) × (0,-1,0) = (0,0,-1).
    assert_axes(&f, [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]);
    assert!(close(f.width_m.unwrap(), 0.016));
    assert_point(f.origin(), [0.05, 0.0, 0.5], "origin");
}

#[test]
fn hammer_grasp_and_pound() {
    // Handle along camera y from its free end (y = 0.15) up to the head (y = 0).
    let handle = kp([
        [0.0, 0.15, 0.5],
        [0.0, 0.0, 0.5],
        [-0.012, 0.075, 0.5],
        [0.012, 0.075, 0.5],
    ]);
    let g = frame_from(Affordance::Grasp, &handle).unwrap();
    // y = (1,0,0); x = kp1 -> kp2 = (0,-1,0); z = (0,-1,0) × (1,0,0) = (0,0,1).
    assert_axes(&g, [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    assert!(close(g.width_m.unwrap(), 0.024));
    assert_point(g.origin(), [0.0, 0.075, 0.5], "grasp origin");

    // Head along camera x above the handle: back kp1, face kp2, handle
    // joint kp3 at the head's bottom, kp4 opposite at its top.
    let head = kp([
        [-0.05, -0.02, 0.5],
        [0.05, -0.02, 0.5],
        [0.0, 0.0, 0.5],
        [0.0, -0.04, 0.5],
    ]);
    let p = frame_from(Affordance::Pound, &head).unwrap();
    // y = striking direction (1,0,0); x = kp3 -> kp4 = (0,-1,0), from the
    // handle into the head; z = (0,-1,0) × (1,0,0) = (0,0,1).
    assert_axes(&p, [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    assert_point(p.origin(), [0.0, -0.02, 0.5], "pound origin");
    assert_point(p.contact.unwrap(), [0.05, -0.02, 0.5], "striking point kp2");
    assert_vec(
        p.direction.unwrap().into_inner(),
        [1.0, 0.0, 0.0],
        "striking direction",
    );
    // The head's x continues the handle's x (both point toward the head).
    assert!((p.x_axis().into_inner() - g.x_axis().into_inner()).norm() < EPS);
}

#[test]
fn tcp_and_approach_poses_of_a_grasp() {
    // The knife handle's preferred frame: x (1,0,0), y (0,-1,0), z (0,0,-1).
    let k = kp([
        [-0.10, 0.0, 0.5],
        [0.0, 0.0, 0.5],
        [-0.05, 0.01, 0.5],
        [-0.05, -0.01, 0.5],
    ]);
    let f = frame_from(Affordance::Grasp, &k).unwrap();
    assert_axes(&f, [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]);
    let tcp = f.tcp_pose();
    // z_tcp = -z = (0,0,1) (into the scene), y_tcp = y = (0,-1,0),
    // x_tcp = y × z = (0,-1,0) × (0,0,1) = (-1,0,0).
    assert_vec(tcp.rotation * Vector3::x(), [-1.0, 0.0, 0.0], "x_tcp");
    assert_vec(tcp.rotation * Vector3::y(), [0.0, -1.0, 0.0], "y_tcp");
    assert_vec(tcp.rotation * Vector3::z(), [0.0, 0.0, 1.0], "z_tcp");
    assert_vec(tcp.translation.vector, [-0.05, 0.0, 0.5], "tcp at origin");
    // 0.1 m back toward the camera.
    let pre = f.approach_pose(0.1).unwrap();
    assert_vec(pre.translation.vector, [-0.05, 0.0, 0.4], "pre-grasp");
    assert!(pre.rotation.angle_to(&tcp.rotation) < EPS);
    assert!(f.approach_pose(f64::NAN).is_err());

    // Contain approaches along x: z_tcp = -x.
    let bowl = kp([
        [-0.08, 0.0, 0.5],
        [0.08, 0.0, 0.5],
        [0.0, -0.07, 0.5],
        [0.0, 0.07, 0.5],
    ]);
    let b = frame_from(Affordance::Contain, &bowl).unwrap();
    let t = b.tcp_pose();
    // x = (0,0,-1), y = (0,1,0), z = (1,0,0): z_tcp = (0,0,1), y_tcp = (0,1,0),
    // x_tcp = (0,1,0) × (0,0,1) = (1,0,0).
    assert_vec(t.rotation * Vector3::z(), [0.0, 0.0, 1.0], "contain z_tcp");
    assert_vec(t.rotation * Vector3::x(), [1.0, 0.0, 0.0], "contain x_tcp");
    assert_vec(
        b.approach_pose(0.2).unwrap().translation.vector,
        [0.0, 0.0, 0.3],
        "above the bowl",
    );
}
