//! [`FrameToFrame`]: a monocular visual-odometry front end. Each frame is
//! matched against the previous one (mutual nearest neighbours), the
//! relative pose comes from the essential matrix, and the camera poses are
//! chained. Each frame is extracted once: the previous frame's features are kept.
//!
//! A monocular pose has no scale: each step gets the length the caller
//! gives (for example from ground truth) or 1. When the essential matrix
//! cannot be estimated (too few matches, a degenerate scene), the previous
//! step's motion is repeated (a constant-velocity guess) and the step is
//! marked as not estimated.
//!
//! With [`FrameToFrame::with_alignment`] each step's matches are aligned to
//! sub-pixel first ([`geometry::align_matches()`]) and only those that align
//! enter the essential matrix: on the rendered corridor that lowers the
//! rotation error per step about threefold (GEOMETRY.md). It keeps the
//! previous frame in gray (8 bytes per pixel).
//!
//! ```no_run
//! use liftfeat::geometry::{Intrinsics, RigidTransform, RobustConfig};
//! use liftfeat::vo::FrameToFrame;
//! use liftfeat::{ExtractConfig, Extractor, Image, Matcher, MatchOptions, Model, ModelConfig};
//! # fn main() -> liftfeat::Result<()> {
//! let frame = Image::open("000000.png", liftfeat::DEFAULT_MAX_PIXELS)?;
//! let model = Model::from_path("liftfeat.onnx", ModelConfig::for_image(frame.width(), frame.height()))?;
//! let extractor = Extractor::new(model, ExtractConfig::new().with_top_k(Some(4096)))?;
//! let k = Intrinsics::new(500.0, 500.0, 320.0, 240.0);
//! let mut vo = FrameToFrame::new(extractor, Matcher::new(MatchOptions::new())?, k, RobustConfig::essential());
//! let step = vo.push(&frame.view(), None)?;
//! assert_eq!(step.pose, RigidTransform::IDENTITY);
//! # Ok(()) }
//! ```

use liftfeat_core::backend::Backend;

use crate::error::{Error, Result};
use crate::extract::Extractor;
use crate::features::Features;
use crate::geometry::align::Gray;
use crate::geometry::align_matches::{align_gray, aligned_pairs};
use crate::geometry::{self, AlignConfig, Intrinsics, RigidTransform, RobustConfig};
use crate::image_view::ImageView;
use crate::matcher::{Matcher, Matches};
use crate::model::Model;

/// Step length used when the caller gives none.
pub const UNIT_STEP: f64 = 1.0;
/// Fewest aligned matches used instead of the unaligned ones (the essential
/// matrix's minimal sample).
pub const MIN_ALIGNED_MATCHES: usize = 5;

/// What [`FrameToFrame::push`] did with one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The frame's camera-to-world pose `T_w_cam` (the first frame is the identity).
    pub pose: RigidTransform,
    /// Mutual nearest neighbours with the previous frame (0 for the first frame).
    pub matches: usize,
    /// Inliers of the essential matrix (0 when not estimated).
    pub inliers: usize,
    /// Matches that aligned, with alignment on (0 otherwise). Fewer than
    /// [`MIN_ALIGNED_MATCHES`]: the unaligned matches were used.
    pub aligned: usize,
    /// Whether the relative pose was estimated (false for the first frame
    /// and for a repeated previous motion).
    pub estimated: bool,
}

/// Frame-to-frame visual odometry (see the module documentation).
#[derive(Debug)]
pub struct FrameToFrame<B = Model> {
    extractor: Extractor<B>,
    matcher: Matcher,
    intrinsics: Intrinsics,
    robust: RobustConfig,
    previous: Features,
    current: Features,
    matches: Matches,
    pose: RigidTransform,
    /// The last step as `T_cur_prev` (x_cur = R x_prev + t).
    last_motion: RigidTransform,
    frames: usize,
    /// Alignment settings, and the previous frame in gray, when alignment is on.
    align: Option<AlignConfig>,
    previous_gray: Option<Gray>,
}

impl<B> FrameToFrame<B>
where
    B: Backend,
    Error: From<B::Error>,
{
    /// A front end for a camera with `intrinsics`.
    pub fn new(
        extractor: Extractor<B>,
        matcher: Matcher,
        intrinsics: Intrinsics,
        robust: RobustConfig,
    ) -> Self {
        Self {
            extractor,
            matcher,
            intrinsics,
            robust,
            previous: Features::new(),
            current: Features::new(),
            matches: Matches::new(),
            pose: RigidTransform::IDENTITY,
            last_motion: RigidTransform::IDENTITY,
            frames: 0,
            align: None,
            previous_gray: None,
        }
    }

    /// The same front end with each step's matches aligned to sub-pixel by
    /// `cfg` (see the module documentation).
    ///
    /// # Errors
    /// [`Error::Config`] for a bad `cfg`.
    pub fn with_alignment(mut self, cfg: AlignConfig) -> Result<Self> {
        cfg.validate()?;
        self.align = Some(cfg);
        Ok(self)
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The features of the last frame pushed.
    pub fn last_features(&self) -> &Features {
        &self.previous
    }

    /// Adds the next frame; `step_length` is the camera's travel since the
    /// previous frame (`None`: [`UNIT_STEP`]).
    ///
    /// # Errors
    /// The extractor's and matcher's errors, and [`Error::Config`] for a
    /// negative or non-finite `step_length`. A failed pose estimate is not
    /// an error (see the module documentation).
    pub fn push(&mut self, frame: &ImageView<'_>, step_length: Option<f64>) -> Result<Step> {
        let length = step_length.unwrap_or(UNIT_STEP);
        if !(length >= 0.0 && length.is_finite()) {
            return Err(Error::Config {
                field: "step_length",
                requirement: "finite and not negative",
            });
        }
        self.extractor.extract_into(frame, &mut self.current)?;
        let mut step = Step {
            pose: RigidTransform::IDENTITY,
            matches: 0,
            inliers: 0,
            aligned: 0,
            estimated: false,
        };
        let gray = self.align.map(|_| Gray::new(frame));
        if self.frames > 0 {
            self.matcher
                .match_into(&self.previous, &self.current, &mut self.matches)?;
            step.matches = self.matches.len();
            let (mut p0, mut p1) =
                geometry::matched_points(&self.previous, &self.current, &self.matches);
            if let (Some(cfg), Some(g0), Some(g1)) = (&self.align, &self.previous_gray, &gray) {
                let (a, q) = aligned_pairs(&p0, &align_gray(g0, g1, &p0, &p1, cfg));
                step.aligned = a.len();
                if a.len() >= MIN_ALIGNED_MATCHES {
                    (p0, p1) = (a, q);
                }
            }
            let k = &self.intrinsics;
            let motion = match geometry::estimate_pose(&p0, &p1, k, k, &self.robust) {
                Ok(est) => {
                    step.inliers = est.inliers.iter().filter(|&&i| i).count();
                    step.estimated = true;
                    RigidTransform::new(est.r, est.t)
                }
                Err(_) => self.last_motion,
            };
            self.last_motion = with_length(&motion, length);
            self.pose = self.pose.compose(&self.last_motion.inverse());
        }
        step.pose = self.pose;
        std::mem::swap(&mut self.previous, &mut self.current);
        self.previous_gray = gray;
        self.frames += 1;
        Ok(step)
    }
}

/// `m` with its translation scaled to `length` (kept at zero when it is zero).
fn with_length(m: &RigidTransform, length: f64) -> RigidTransform {
    let n = m.translation_norm();
    let s = if n > 0.0 { length / n } else { 0.0 };
    RigidTransform::new(m.r, m.t.map(|v| v * s))
}
