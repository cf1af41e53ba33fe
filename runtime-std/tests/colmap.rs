//! `liftfeat colmap` end to end on frames of the rendered corridor
//! (tests/data/vo/rendered): the database read back with SQLite, checked
//! against COLMAP's layout and conventions and against `liftfeat extract`.
// Helpers outside #[test] functions fail the test by panicking, as tests do.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::collections::HashSet;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use rusqlite::Connection;

mod common;
use common::{check_ok, data, liftfeat, slow_tests};

/// COLMAP's pair id factor: the pair `a < b` is `a * PAIR_FACTOR + b`.
const PAIR_FACTOR: i64 = 2_147_483_647;
/// `TwoViewGeometry::UNCALIBRATED`.
const UNCALIBRATED: i64 = 3;
/// liftfeat's default Sampson threshold of `colmap`, pixels.
const EPIPOLAR_PX: f64 = 1.0;
/// Slack on that threshold: keypoints are stored as float32.
const EPIPOLAR_SLACK_PX: f64 = 1e-3;

fn scratch(name: &str) -> PathBuf {
    common::scratch("colmap", name)
}

/// A folder with copies of the rendered frames `frames`.
fn frames(name: &str, frames: &[usize]) -> PathBuf {
    let dir = scratch(name).join("images");
    std::fs::create_dir_all(&dir).unwrap();
    for i in frames {
        let file = format!("{i:06}.png");
        std::fs::copy(data().join("vo/rendered").join(&file), dir.join(file)).unwrap();
    }
    dir
}

/// `liftfeat colmap DIR --database DB EXTRA...`.
fn colmap(dir: &Path, db: &Path, extra: &[&str]) -> std::process::Output {
    let mut args: Vec<&OsStr> = vec![
        "colmap".as_ref(),
        dir.as_os_str(),
        "--database".as_ref(),
        db.as_os_str(),
    ];
    args.extend(extra.iter().map(OsStr::new));
    liftfeat(&args)
}

fn count(db: &Connection, table: &str) -> i64 {
    db.query_row(&format!("SELECT COUNT(*) FROM {table}"), [], |r| r.get(0))
        .unwrap()
}

fn f32s(blob: &[u8]) -> Vec<f32> {
    blob.chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

fn u32s(blob: &[u8]) -> Vec<u32> {
    blob.chunks_exact(4)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

fn f64s(blob: &[u8]) -> Vec<f64> {
    blob.chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// `(rows, cols, data)` of the keypoints of image `id`.
fn keypoints(db: &Connection, id: i64) -> (i64, i64, Vec<f32>) {
    db.query_row(
        "SELECT rows, cols, data FROM keypoints WHERE image_id = ?1",
        [id],
        |r| Ok((r.get(0)?, r.get(1)?, f32s(&r.get::<_, Vec<u8>>(2)?))),
    )
    .unwrap()
}

/// Match pairs of a `rows x 2` uint32 blob.
fn pairs_of(blob: &[u8]) -> Vec<(u32, u32)> {
    u32s(blob).chunks_exact(2).map(|m| (m[0], m[1])).collect()
}

/// The Sampson distance of `x1^T F x0`, pixels.
fn sampson(f: &[f64], x0: [f64; 2], x1: [f64; 2]) -> f64 {
    let fx0 = |r: usize| f[3 * r] * x0[0] + f[3 * r + 1] * x0[1] + f[3 * r + 2];
    let ftx1 = |c: usize| f[c] * x1[0] + f[3 + c] * x1[1] + f[6 + c];
    let num = x1[0] * fx0(0) + x1[1] * fx0(1) + fx0(2);
    let den = fx0(0).powi(2) + fx0(1).powi(2) + ftx1(0).powi(2) + ftx1(1).powi(2);
    (num * num / den).sqrt()
}

#[test]
fn the_database_has_colmaps_layout_and_conventions() {
    if !slow_tests("the_database_has_colmaps_layout_and_conventions") {
        return;
    }
    let dir = frames("layout", &[0, 1, 2]);
    std::fs::write(dir.join("broken.png"), b"not a picture").unwrap();
    let db_path = dir.parent().unwrap().join("db.db");
    let out = colmap(&dir, &db_path, &[]);
    let stdout = check_ok(&out);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stdout.contains("3 images, 3 camera(s), 3 pairs"),
        "{stdout}"
    );
    assert!(stdout.contains("1 image(s) skipped"), "{stdout}");
    assert!(
        stderr.contains("skipping image") && stderr.contains("broken.png"),
        "{stderr}"
    );

    let db = Connection::open(&db_path).unwrap();
    for (table, n) in [
        ("cameras", 3),
        ("rigs", 3),
        ("frames", 3),
        ("frame_data", 3),
        ("images", 3),
        ("keypoints", 3),
        ("descriptors", 3),
        ("matches", 3),
        ("two_view_geometries", 3),
    ] {
        assert_eq!(count(&db, table), n, "{table}");
    }
    let (model, params): (i64, Vec<u8>) = db
        .query_row("SELECT model, params FROM cameras LIMIT 1", [], |r| {
            Ok((r.get(0)?, r.get(1)?))
        })
        .unwrap();
    assert_eq!((model, f64s(&params)), (2, vec![384.0, 160.0, 120.0, 0.0]));

    // Keypoints: those of `liftfeat extract`, moved by half a pixel.
    let json = dir.parent().unwrap().join("f.json");
    let first = dir.join("000000.png");
    check_ok(&liftfeat(&[
        "extract".as_ref(),
        first.as_os_str(),
        "--json".as_ref(),
        json.as_os_str(),
    ]));
    let extracted: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let extracted = extracted["keypoints"].as_array().unwrap();
    let id: i64 = db
        .query_row(
            "SELECT image_id FROM images WHERE name = '000000.png'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    let (rows, cols, xy) = keypoints(&db, id);
    assert_eq!((rows as usize, cols), (extracted.len(), 2));
    for (k, e) in xy.chunks_exact(2).zip(extracted) {
        let (x, y) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
        assert!((f64::from(k[0]) - (x + 0.5)).abs() < 1e-4, "{k:?} {e}");
        assert!((f64::from(k[1]) - (y + 0.5)).abs() < 1e-4, "{k:?} {e}");
    }
    let (dtype, drows, dcols, dlen): (i64, i64, i64, i64) = db
        .query_row(
            "SELECT type, rows, cols, length(data) FROM descriptors WHERE image_id = ?1",
            [id],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
        )
        .unwrap();
    assert_eq!((dtype, drows, dcols, dlen), (-1, rows, 64, rows * 64));

    // Pairs: every pair of the three images, smaller id first.
    let ids: Vec<i64> = db
        .prepare("SELECT image_id FROM images ORDER BY image_id")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let expected: HashSet<i64> = (0..3)
        .flat_map(|a| (a + 1..3).map(move |b| (a, b)))
        .map(|(a, b)| ids[a] * PAIR_FACTOR + ids[b])
        .collect();
    let mut stmt = db
        .prepare(
            "SELECT m.pair_id, m.rows, m.cols, m.data, g.rows, g.cols, g.data, g.config, g.F \
             FROM matches m JOIN two_view_geometries g ON m.pair_id = g.pair_id",
        )
        .unwrap();
    let rows: Vec<_> = stmt
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, i64>(2)?,
                r.get::<_, Vec<u8>>(3)?,
                r.get::<_, i64>(4)?,
                r.get::<_, i64>(5)?,
                r.get::<_, Vec<u8>>(6)?,
                r.get::<_, i64>(7)?,
                r.get::<_, Vec<u8>>(8)?,
            ))
        })
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(rows.iter().map(|r| r.0).collect::<HashSet<_>>(), expected);
    for (pair, n, cols, data, n_in, cols_in, inl, config, f) in rows {
        let (a, b) = (pair / PAIR_FACTOR, pair % PAIR_FACTOR);
        let (ka, kb) = (keypoints(&db, a), keypoints(&db, b));
        let matches = pairs_of(&data);
        assert_eq!((matches.len() as i64, cols, cols_in), (n, 2, 2));
        assert!(matches
            .iter()
            .all(|&(i, j)| i64::from(i) < ka.0 && i64::from(j) < kb.0));
        let all: HashSet<_> = matches.iter().copied().collect();
        let inliers = pairs_of(&inl);
        assert_eq!(inliers.len() as i64, n_in);
        assert!(
            n_in >= 15 && inliers.iter().all(|m| all.contains(m)),
            "{pair}"
        );
        assert_eq!(config, UNCALIBRATED);
        let f = f64s(&f);
        assert_eq!(f.len(), 9);
        // F maps image a's keypoints (COLMAP pixels) to epipolar lines in b.
        for &(i, j) in &inliers {
            let x0 = [ka.2[2 * i as usize], ka.2[2 * i as usize + 1]].map(f64::from);
            let x1 = [kb.2[2 * j as usize], kb.2[2 * j as usize + 1]].map(f64::from);
            let d = sampson(&f, x0, x1);
            assert!(d <= EPIPOLAR_PX + EPIPOLAR_SLACK_PX, "pair {pair}: {d} px");
        }
    }
    drop(stmt);
    drop(db);

    // A second run into the same database is refused, and changes nothing.
    let again = colmap(&dir, &db_path, &[]);
    assert!(!again.status.success());
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        stderr.contains("already has 3 of these images") && stderr.contains("--overwrite"),
        "{stderr}"
    );
    let db = Connection::open(&db_path).unwrap();
    assert_eq!((count(&db, "images"), count(&db, "matches")), (3, 3));
}

#[test]
fn overwrite_replaces_the_images_of_the_same_names() {
    if !slow_tests("overwrite_replaces_the_images_of_the_same_names") {
        return;
    }
    let dir = frames("overwrite", &[0, 1]);
    let db_path = dir.parent().unwrap().join("db.db");
    let fast = ["--max-side", "160", "--camera", "single"];
    check_ok(&colmap(&dir, &db_path, &fast));
    let mut replace = fast.to_vec();
    replace.push("--overwrite");
    let stdout = check_ok(&colmap(&dir, &db_path, &replace));
    assert!(stdout.contains("2 image(s) replaced"), "{stdout}");
    let db = Connection::open(&db_path).unwrap();
    for (table, n) in [
        ("cameras", 1),
        ("rigs", 1),
        ("frames", 2),
        ("frame_data", 2),
        ("images", 2),
        ("keypoints", 2),
        ("matches", 1),
        ("two_view_geometries", 1),
    ] {
        assert_eq!(count(&db, table), n, "{table}");
    }
}

#[test]
fn a_pair_list_with_an_unknown_name_is_refused_naming_the_line() {
    let dir = frames("pair-list", &[0, 1]);
    let list = dir.parent().unwrap().join("pairs.txt");
    std::fs::write(&list, "000000.png 000001.png\n000000.png nope.png\n").unwrap();
    let db_path = dir.parent().unwrap().join("db.db");
    let out = colmap(&dir, &db_path, &["--pairs", list.to_str().unwrap()]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("pairs.txt, line 2") && stderr.contains("`nope.png`"),
        "{stderr}"
    );
    assert!(!db_path.exists(), "a failed run leaves no database behind");
}

#[test]
fn a_bad_pairs_value_names_the_flag() {
    let dir = frames("bad-pairs", &[0, 1]);
    let out = colmap(&dir, &dir.join("db.db"), &["--pairs", "sequential:0"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--pairs") && stderr.contains("at least 1"),
        "{stderr}"
    );
}

#[test]
fn a_run_that_fails_leaves_an_existing_database_unchanged() {
    let dir = scratch("all-broken").join("images");
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["a.png", "b.png"] {
        std::fs::write(dir.join(name), b"not a picture").unwrap();
    }
    let db_path = dir.parent().unwrap().join("db.db");
    let db = Connection::open(&db_path).unwrap();
    db.execute_batch("CREATE TABLE kept (x INTEGER); INSERT INTO kept VALUES (7);")
        .unwrap();
    drop(db);
    let out = colmap(&dir, &db_path, &[]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("2 of 2") && stderr.contains("skipped"),
        "{stderr}"
    );
    let db = Connection::open(&db_path).unwrap();
    let tables: i64 = db
        .query_row(
            "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'images'",
            [],
            |r| r.get(0),
        )
        .unwrap();
    assert_eq!(tables, 0, "the rolled-back run created no table");
    assert_eq!(count(&db, "kept"), 1);
}
