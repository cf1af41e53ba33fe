//! The pose-pairs reader and the pose metrics against values computed by
//! hand, on a pairs file written into a temporary folder.
// Test helpers fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::path::PathBuf;

use liftfeat::eval::pairs::{format_pair, parse_pairs};
use liftfeat::eval::pose_metrics::recall;
use liftfeat::eval::{
    pose_auc, pose_error_deg, read_pairs, rotation_error_deg, translation_error_deg,
    RigidTransform, AUC_THRESHOLDS_DEG,
};

const K: [[f64; 3]; 3] = [[500.0, 0.0, 320.0], [0.0, 510.0, 240.0], [0.0, 0.0, 1.0]];

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("liftfeat-eval-pairs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Rotation by `deg` degrees about the z axis.
fn rot_z(deg: f64) -> [[f64; 3]; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn pairs_file_round_trips_with_paths_against_its_folder() {
    let dir = scratch("read");
    let t = RigidTransform::new(rot_z(10.0), [0.5, -0.25, 1.0]);
    let text = format!(
        "# megadepth-style pairs\n\n{}\n{}  # second\n",
        format_pair("a/0.png", "a/1.png", &K, &K, &t),
        format_pair("b.jpg", "c.jpg", &K, &K, &RigidTransform::IDENTITY)
    );
    let file = dir.join("pairs.txt");
    std::fs::write(&file, text).unwrap();
    let pairs = read_pairs(&file, None).unwrap();
    assert_eq!(pairs.len(), 2);
    assert_eq!(pairs[0].image0, dir.join("a/0.png"));
    assert_eq!(pairs[1].image1, dir.join("c.jpg"));
    assert_eq!(pairs[0].k1, K);
    assert_eq!((pairs[0].rot0, pairs[0].rot1), (0, 0));
    assert_eq!(pairs[0].t_0to1, t);
    let root = PathBuf::from("/data/root");
    assert_eq!(
        read_pairs(&file, Some(&root)).unwrap()[0].image0,
        root.join("a/0.png")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A valid line with token `index` replaced by `token`.
fn line_with(index: usize, token: &str) -> String {
    let line = format_pair("x.png", "y.png", &K, &K, &RigidTransform::IDENTITY);
    let mut tokens: Vec<String> = line.split(' ').map(String::from).collect();
    tokens[index] = token.to_string();
    tokens.join(" ")
}

#[test]
fn malformed_lines_are_errors_with_their_line_number() {
    let origin = PathBuf::from("p.txt");
    let parse = |text: &str| {
        parse_pairs(text, &PathBuf::from("."), &origin)
            .unwrap_err()
            .to_string()
    };
    let e = parse("# only a comment\n");
    assert!(e.contains("no image pair"), "{e}");
    let e = parse("\na.png b.png 0 0 1 2 3\n");
    assert!(e.contains("line 2") && e.contains("38 tokens"), "{e}");
    let e = parse(&line_with(2, "4"));
    assert!(e.contains("rotation must be 0, 1, 2 or 3"), "{e}");
    let e = parse(&line_with(10, "inf"));
    assert!(e.contains("finite number"), "{e}");
    // fx of K0 = 0.
    let e = parse(&line_with(4, "0"));
    assert!(e.contains("positive focal"), "{e}");
    // T_0to1[0][0] = 2: not a rotation.
    let e = parse(&line_with(22, "2"));
    assert!(e.contains("not orthonormal"), "{e}");
    // T_0to1[3][3] = 2: last row not 0 0 0 1.
    let e = parse(&line_with(37, "2"));
    assert!(e.contains("last row"), "{e}");
    // EXIF rotations are read (the CLI refuses them).
    let ok = parse_pairs(&line_with(3, "1"), &PathBuf::from("."), &origin).unwrap();
    assert_eq!(ok[0].rot1, 1);
}

#[test]
fn angle_errors_by_hand() {
    let id = rot_z(0.0);
    assert!(close(rotation_error_deg(&rot_z(10.0), &id), 10.0));
    assert!(close(rotation_error_deg(&rot_z(30.0), &rot_z(-15.0)), 45.0));
    assert!(close(rotation_error_deg(&id, &id), 0.0));
    assert!(close(
        translation_error_deg(&[1.0, 0.0, 0.0], &[1.0, 1.0, 0.0]),
        45.0
    ));
    // The sign of t is not observable: opposite directions are no error.
    assert!(close(
        translation_error_deg(&[-2.0, 0.0, 0.0], &[1.0, 0.0, 0.0]),
        0.0
    ));
    assert!(close(
        translation_error_deg(&[-1.0, -1.0, 0.0], &[0.0, 1.0, 0.0]),
        45.0
    ));
    assert!(close(
        translation_error_deg(&[1.0, 0.0, 0.0], &[0.0, 0.0, 3.0]),
        90.0
    ));
    assert_eq!(
        translation_error_deg(&[0.0; 3], &[1.0, 0.0, 0.0]),
        f64::INFINITY
    );
    assert_eq!(
        translation_error_deg(&[f64::NAN; 3], &[1.0, 0.0, 0.0]),
        f64::INFINITY
    );
    assert_eq!(rotation_error_deg(&[[f64::NAN; 3]; 3], &id), f64::INFINITY);
    // The pose error is the larger of both.
    let e = pose_error_deg(&rot_z(5.0), &[1.0, 0.0, 0.0], &id, &[1.0, 1.0, 0.0]);
    assert!(close(e, 45.0));
    let e = pose_error_deg(&rot_z(50.0), &[1.0, 0.0, 0.0], &id, &[1.0, 1.0, 0.0]);
    assert!(close(e, 50.0));
}

#[test]
fn auc_of_a_known_error_list_by_hand() {
    // Sorted 2, 6, 12, inf; recall 1/4 .. 4/4. Curve (0,0) (2,.25) (6,.5) (12,.75).
    // @5:  [2*.25/2 + 3*.25] / 5                          = 1.00 / 5  = 0.2
    // @10: [0.25 + 4*(.25+.5)/2 + 4*.5] / 10              = 3.75 / 10 = 0.375
    // @20: [0.25 + 1.5 + 6*(.5+.75)/2 + 8*.75] / 20       = 11.5 / 20 = 0.575
    let errors = [6.0, f64::INFINITY, 2.0, 12.0];
    let auc = AUC_THRESHOLDS_DEG.map(|t| pose_auc(&errors, t));
    for (a, b) in auc.iter().zip([0.2, 0.375, 0.575]) {
        assert!(close(*a, b), "{auc:?}");
    }
    // Ties: (0,0) (1,1/3) (1,2/3) then flat to 2: (1/6 + 2/3) / 2 = 5/12.
    assert!(close(pose_auc(&[1.0, 3.0, 1.0], 2.0), 5.0 / 12.0));
    // NaN counts as a failure, like infinity.
    assert!(close(
        pose_auc(&[2.0, f64::NAN], 5.0),
        pose_auc(&[2.0, f64::INFINITY], 5.0)
    ));
    assert_eq!(pose_auc(&[], 5.0), 0.0);
    assert_eq!(pose_auc(&[1.0], 0.0), 0.0);
    // All perfect: AUC 1.
    assert!(close(pose_auc(&[0.0, 0.0], 10.0), 1.0));
    assert!(close(recall(&errors, 6.0), 0.5));
}
