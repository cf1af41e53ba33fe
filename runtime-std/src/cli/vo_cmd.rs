//! `liftfeat vo DIR`: frame-to-frame visual odometry over the frames of a
//! folder (sorted by name), with ATE / RPE against KITTI ground truth and a
//! top-view trajectory picture.

use std::path::{Path, PathBuf};

use clap::Args;
use liftfeat::eval::{self, Alignment, RigidTransform};
use liftfeat::geometry::{AlignConfig, Intrinsics, RobustConfig, ESSENTIAL_THRESHOLD_PX};
use liftfeat::vo::FrameToFrame;
use liftfeat::Error;
use serde::Serialize;

use super::eval_cmd::progress;
use super::eval_cmd::PERCENT;
use super::plot::{save_chart, Chart, Series};
use super::{matcher, output, paths, trust, CliError, CommonArgs};

/// File with `fx fy cx cy` read when `--intrinsics` is not given.
const INTRINSICS_FILE: &str = "intrinsics.txt";

/// Arguments of `liftfeat vo`.
#[derive(Args, Debug)]
pub struct VoArgs {
    /// Folder of frames (PNG, JPEG or PNM), in name order. A frame that
    /// cannot be read or decoded, or whose size differs from the first
    /// good frame's, is skipped with a note on stderr, and listed in the
    /// summary and the JSON.
    dir: PathBuf,
    /// Camera intrinsics `fx,fy,cx,cy` in pixels (default: DIR/intrinsics.txt).
    #[arg(long, value_name = "FX,FY,CX,CY", value_parser = parse_intrinsics)]
    intrinsics: Option<[f64; 4]>,
    /// Ground-truth poses, KITTI format (one 3x4 camera-to-world line per
    /// frame): gives each step its true length and enables ATE / RPE.
    #[arg(long, value_name = "POSES")]
    gt: Option<PathBuf>,
    /// Write the trajectory, top view (x right, z forward), as a picture
    /// (.png, .jpg or .jpeg).
    #[arg(long, value_name = "PICTURE")]
    out: Option<PathBuf>,
    /// Write poses, per-step statistics and metrics as JSON.
    #[arg(long, value_name = "JSON")]
    json: Option<PathBuf>,
    /// Write the estimated poses in KITTI format.
    #[arg(long, value_name = "TXT")]
    poses: Option<PathBuf>,
    /// Match the int8 descriptors (exact integer dot products) instead of
    /// the f32 ones. The network's weights are `--precision`.
    #[arg(long = "int8-descriptors")]
    int8: bool,
    /// Epipolar (Sampson) inlier threshold of the essential matrix, in pixels.
    #[arg(long, value_name = "PX", default_value_t = ESSENTIAL_THRESHOLD_PX, value_parser = super::parse_pixels)]
    epipolar_px: f64,
    /// Scoring of the essential matrix's consensus.
    #[arg(long, value_enum, default_value_t)]
    scoring: super::ScoringArg,
    /// Align each step's matches to sub-pixel (translation-only ZNCC of
    /// their patches) and estimate the pose from those that align.
    #[arg(long)]
    align: bool,
    #[command(flatten)]
    pub(super) common: CommonArgs,
}

/// Four finite numbers with positive focal lengths.
fn intrinsics_values(text: &str, sep: char) -> Result<[f64; 4], String> {
    let v: Vec<f64> = text
        .split(sep)
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse::<f64>().map_err(|e| format!("`{s}`: {e}")))
        .collect::<Result<_, _>>()?;
    match *v.as_slice() {
        [fx, fy, cx, cy] if fx > 0.0 && fy > 0.0 && cx.is_finite() && cy.is_finite() => {
            if fx.is_finite() && fy.is_finite() {
                Ok([fx, fy, cx, cy])
            } else {
                Err("focal lengths must be finite".into())
            }
        }
        [_, _, _, _] => Err("fx and fy must be positive, cx and cy finite".into()),
        _ => Err(format!("expected 4 numbers fx fy cx cy, found {}", v.len())),
    }
}

/// `--intrinsics FX,FY,CX,CY`.
pub(super) fn parse_intrinsics(s: &str) -> Result<[f64; 4], String> {
    intrinsics_values(s, ',')
}

/// The frames of `dir`: files with an image extension, sorted by name.
fn frames(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let out = paths::image_files(dir)?;
    if out.len() < 2 {
        return Err(Error::EvalData {
            path: dir.to_path_buf(),
            reason: format!(
                "visual odometry needs at least 2 frames ({}), found {}",
                paths::IMAGE_EXTENSIONS.join(", "),
                out.len()
            ),
        }
        .into());
    }
    Ok(out)
}

fn intrinsics(args: &VoArgs) -> Result<Intrinsics, CliError> {
    let v = match args.intrinsics {
        Some(v) => v,
        None => {
            let path = args.dir.join(INTRINSICS_FILE);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                CliError::Usage(format!(
                    "no --intrinsics and cannot read {}: {e}",
                    path.display()
                ))
            })?;
            intrinsics_values(&text, ' ').map_err(|reason| Error::EvalData {
                path: path.clone(),
                reason,
            })?
        }
    };
    Ok(Intrinsics::new(v[0], v[1], v[2], v[3]))
}

/// Metrics against ground truth.
#[derive(Serialize)]
struct Metrics {
    ate_rmse: f64,
    ate_mean: f64,
    ate_max: f64,
    rpe_translation_rmse: f64,
    rpe_rotation_rmse_deg: f64,
    rpe_rotation_mean_deg: f64,
    rpe_rotation_max_deg: f64,
}

/// One frame in the JSON.
#[derive(Serialize)]
struct FrameRecord {
    frame: PathBuf,
    /// `T_w_cam`, 3x4 row-major.
    pose: [f64; 12],
    matches: usize,
    inliers: usize,
    /// Matches that aligned (`--align`; 0 otherwise).
    aligned: usize,
    estimated: bool,
    /// Why the step's pose is not to be trusted (too few inliers, see
    /// `trust`), or `null`.
    note: Option<String>,
}

/// A frame left out of the trajectory.
#[derive(Serialize)]
struct SkippedFrame {
    frame: PathBuf,
    /// Why it was skipped.
    reason: String,
}

/// `liftfeat vo` as JSON.
#[derive(Serialize)]
struct VoJson {
    dir: PathBuf,
    intrinsics: [f64; 4],
    /// The essential matrix's inlier threshold, pixels.
    epipolar_px: f64,
    /// The essential matrix's scoring.
    scoring: super::ScoringArg,
    /// Matches aligned to sub-pixel before the pose (`--align`).
    align: bool,
    scale_from_gt: bool,
    estimated_steps: usize,
    /// Estimated steps reported as unreliable (see each frame's `note`).
    unreliable_steps: usize,
    metrics: Option<Metrics>,
    /// The frames of the trajectory (skipped frames are not among them).
    frames: Vec<FrameRecord>,
    /// Frames left out: unreadable, undecodable, or of another size.
    skipped: Vec<SkippedFrame>,
}

/// Runs `liftfeat vo`.
pub fn run(args: &VoArgs) -> Result<(), CliError> {
    let c = &args.common;
    crate::cli::paths::check_picture("--out", args.out.as_deref())?;
    crate::cli::paths::check_outputs(&[
        ("--json", args.json.as_deref()),
        ("--poses", args.poses.as_deref()),
    ])?;
    let paths = frames(&args.dir)?;
    let k = intrinsics(args)?;
    let gt = match &args.gt {
        Some(p) => {
            let poses = eval::read_kitti_poses(p)?;
            if poses.len() < paths.len() {
                return Err(CliError::Usage(format!(
                    "{} has {} poses for {} frames",
                    p.display(),
                    poses.len(),
                    paths.len()
                )));
            }
            Some(poses[..paths.len()].to_vec())
        }
        None => None,
    };
    let mut skipped = Vec::new();
    let mut skip = |path: &Path, reason: String| {
        eprintln!("skipping frame {}: {reason}", path.display());
        skipped.push(SkippedFrame {
            frame: path.to_path_buf(),
            reason,
        });
    };
    let mut first = None;
    for (i, path) in paths.iter().enumerate() {
        match c.open(path) {
            Ok(img) => {
                first = Some((i, img));
                break;
            }
            Err(e) => skip(path, e.to_string()),
        }
    }
    let Some((first_index, first)) = first else {
        return Err(CliError::Usage(format!(
            "no frame of {} could be read",
            args.dir.display()
        )));
    };
    let (w, h) = (first.width(), first.height());
    let bytes = c.model_bytes()?;
    let extractor = c.extractor(&bytes, w, h)?;
    let mut vo = FrameToFrame::new(
        extractor,
        matcher(args.int8, c.threads())?,
        k,
        RobustConfig::essential()
            .with_threshold_px(args.epipolar_px)
            .with_scoring(args.scoring.into()),
    );
    if args.align {
        vo = vo.with_alignment(AlignConfig::default())?;
    }
    // Poses start at the true pose of the first frame used, so both
    // trajectories share a world.
    let origin = gt
        .as_ref()
        .map_or(RigidTransform::IDENTITY, |g| g[first_index]);
    let mut records = Vec::with_capacity(paths.len());
    let mut estimate = Vec::with_capacity(paths.len());
    // The ground truth of the frames used, for the metrics.
    let mut gt_used = Vec::with_capacity(paths.len());
    let mut previous: Option<usize> = None;
    let bar = progress(paths.len(), "frames");
    bar.inc(first_index as u64);
    let mut first = Some(first);
    for (i, path) in paths.iter().enumerate().skip(first_index) {
        bar.inc(1);
        let img = match first.take() {
            Some(img) => img,
            None => match c.open(path) {
                Ok(img) => img,
                Err(e) => {
                    bar.suspend(|| skip(path, e.to_string()));
                    continue;
                }
            },
        };
        if (img.width(), img.height()) != (w, h) {
            let reason = format!(
                "it is {}x{}, the first frame {w}x{h}: all frames must have one size",
                img.width(),
                img.height()
            );
            bar.suspend(|| skip(path, reason));
            continue;
        }
        let length = match (&gt, previous) {
            (Some(g), Some(p)) => Some(g[p].inverse().compose(&g[i]).translation_norm()),
            _ => None,
        };
        let step = vo.push(&img.view(), length)?;
        let pose = origin.compose(&step.pose);
        estimate.push(pose);
        if let Some(g) = &gt {
            gt_used.push(g[i]);
        }
        let note = if step.estimated {
            trust::unreliable_note("pose", step.inliers, step.matches)
        } else if previous.is_some() {
            Some("pose not estimated: the previous motion was repeated".to_owned())
        } else {
            None
        };
        records.push(FrameRecord {
            frame: path.clone(),
            pose: pose.to_rows(),
            matches: step.matches,
            inliers: step.inliers,
            aligned: step.aligned,
            estimated: step.estimated,
            note,
        });
        previous = Some(i);
    }
    bar.finish_and_clear();
    if records.len() < 2 {
        return Err(CliError::Usage(format!(
            "visual odometry needs at least 2 usable frames; {} of {} were skipped",
            skipped.len(),
            paths.len()
        )));
    }
    let estimated = records.iter().filter(|r| r.estimated).count();
    let unreliable = records
        .iter()
        .filter(|r| r.estimated && r.note.is_some())
        .count();
    let steps = records.len() - 1;
    let mean = |f: fn(&FrameRecord) -> usize| {
        records.iter().skip(1).map(f).sum::<usize>() as f64 / steps as f64
    };
    println!(
        "VO {}: {} frames {w}x{h}, {estimated}/{steps} steps estimated, mean {:.0} matches, \
         {:.0} inliers, step lengths {}",
        args.dir.display(),
        records.len(),
        mean(|r| r.matches),
        mean(|r| r.inliers),
        if gt.is_some() {
            "from ground truth"
        } else {
            "1 (no scale)"
        },
    );
    if unreliable > 0 {
        println!(
            "{unreliable} of {estimated} estimated steps are unreliable (fewer than {} inliers \
             or under {:.0} % of the matches; see the JSON notes)",
            trust::MIN_TRUSTED_INLIERS,
            trust::MIN_TRUSTED_INLIER_RATIO * PERCENT
        );
    }
    if !skipped.is_empty() {
        let names: Vec<String> = skipped
            .iter()
            .map(|s| s.frame.display().to_string())
            .collect();
        println!("{} frame(s) skipped: {}", skipped.len(), names.join(", "));
    }
    if args.align {
        println!(
            "matches aligned to sub-pixel (--align): mean {:.0} per step",
            mean(|r| r.aligned)
        );
    }
    let gt_used = gt.as_ref().map(|_| gt_used);
    let metrics = match &gt_used {
        Some(g) => {
            let ate = eval::absolute_trajectory_error(&estimate, g, Alignment::Rigid)?;
            let rpe = eval::relative_pose_error(&estimate, g)?;
            println!(
                "| ATE RMSE | RPE t RMSE | RPE R RMSE (deg) | RPE R mean (deg) | RPE R max (deg) |"
            );
            println!(
                "|---------:|-----------:|-----------------:|-----------------:|----------------:|"
            );
            println!(
                "| {:8.4} | {:10.4} | {:16.3} | {:16.3} | {:15.3} |",
                ate.rmse,
                rpe.translation_rmse,
                rpe.rotation_rmse_deg,
                rpe.rotation_mean_deg,
                rpe.rotation_max_deg
            );
            Some(Metrics {
                ate_rmse: ate.rmse,
                ate_mean: ate.mean,
                ate_max: ate.max,
                rpe_translation_rmse: rpe.translation_rmse,
                rpe_rotation_rmse_deg: rpe.rotation_rmse_deg,
                rpe_rotation_mean_deg: rpe.rotation_mean_deg,
                rpe_rotation_max_deg: rpe.rotation_max_deg,
            })
        }
        None => None,
    };
    if let Some(path) = &args.out {
        save_chart(&trajectory_chart(&estimate, gt_used.as_deref()), path)?;
    }
    if let Some(path) = &args.poses {
        eval::write_kitti_poses(path, &estimate)?;
    }
    if let Some(path) = &args.json {
        let report = VoJson {
            dir: args.dir.clone(),
            intrinsics: [k.fx, k.fy, k.cx, k.cy],
            epipolar_px: args.epipolar_px,
            scoring: args.scoring,
            align: args.align,
            scale_from_gt: gt.is_some(),
            estimated_steps: estimated,
            unreliable_steps: unreliable,
            metrics,
            frames: records,
            skipped,
        };
        output::write_json(path, &report)?;
    }
    Ok(())
}

/// Top view: x to the right, z up the picture, same scale on both axes.
fn trajectory_chart(estimate: &[RigidTransform], gt: Option<&[RigidTransform]>) -> Chart {
    let xz = |poses: &[RigidTransform]| poses.iter().map(|p| (p.t[0], p.t[2])).collect();
    let mut series = vec![Series {
        label: "estimate".into(),
        points: xz(estimate),
    }];
    if let Some(g) = gt {
        series.push(Series {
            label: "ground truth".into(),
            points: xz(g),
        });
    }
    let mut chart = Chart {
        title: "visual odometry: camera positions, top view".into(),
        x_label: "x".into(),
        y_label: "z".into(),
        x_range: (0.0, 1.0),
        y_range: (0.0, 1.0),
        series,
    };
    chart.fit_equal_aspect();
    chart
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intrinsics_need_four_numbers_and_positive_focals() {
        assert_eq!(
            parse_intrinsics("500,501,320,240"),
            Ok([500.0, 501.0, 320.0, 240.0])
        );
        assert!(parse_intrinsics("500,501,320").is_err());
        assert!(parse_intrinsics("0,501,320,240").is_err());
        assert!(parse_intrinsics("nan,501,320,240").is_err());
        assert!(parse_intrinsics("inf,501,320,240").is_err());
        assert_eq!(
            intrinsics_values("1 2 3 4\n", ' '),
            Ok([1.0, 2.0, 3.0, 4.0])
        );
    }
}
