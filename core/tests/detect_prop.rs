//! Property tests: the fused detector equals the naive reference (full
//! heatmap, brute-force NMS, sort) bit for bit, in both modes, for f32 and
//! int8 logits, with plateaus, non-finite cells and partial valid regions.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod detect_support;

use detect_support::{heatmap, reference_from_heatmap, run_detect, sort_ranked, PIXELS};
use liftfeat_core::detect::{DetectConfig, DetectMode, PeakTies, SubPixel};
use liftfeat_core::error::{CapacityError, Error};
use liftfeat_core::view::{GridSize, Logits, LogitsView, QuantLogitsView};
use liftfeat_core::{CELL, KEYPOINT_CHANNELS};
use proptest::prelude::*;

const MAX_CELL_ROWS: usize = 6;
const MAX_CELL_COLS: usize = 7;
const MAX_RADIUS: usize = 20;
const MAX_K: usize = 24;
const MAX_BORDER: usize = 10;
/// Thresholds from "everything passes" to "rarely anything passes".
const THRESHOLDS: [f32; 7] = [0.0, 1e-7, 0.005, 0.016, 0.05, 0.1, 0.4];

/// One random case: grid, valid size, config and quantized logit levels.
#[derive(Debug, Clone)]
struct Case {
    cells: GridSize,
    valid: GridSize,
    cfg: DetectConfig,
    /// Level of every logit; few levels make many exact ties.
    levels: Vec<i8>,
    /// Logit = step * level, plus `dustbin_boost` on channel 64.
    step: f32,
    dustbin_boost: Vec<f32>,
    /// Indices replaced by NaN, +inf or -inf.
    poison: Vec<(usize, u8)>,
}

fn mode() -> impl Strategy<Value = DetectMode> {
    prop_oneof![
        Just(DetectMode::Parity),
        (0..=MAX_K).prop_map(DetectMode::TopK)
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (1..=MAX_CELL_ROWS, 1..=MAX_CELL_COLS, 2i8..=6)
        .prop_flat_map(|(h, w, n_levels)| {
            let cells = GridSize::new(h, w);
            let n = KEYPOINT_CHANNELS * h * w;
            (
                Just(cells),
                (0..=h * CELL, 0..=w * CELL).prop_map(|(vh, vw)| GridSize::new(vh, vw)),
                (0..THRESHOLDS.len(), 0..=MAX_RADIUS, mode()),
                (
                    0..=MAX_BORDER,
                    prop_oneof![Just(SubPixel::Off), Just(SubPixel::Quadratic)],
                    prop_oneof![Just(PeakTies::Keep), Just(PeakTies::First)],
                ),
                prop::collection::vec(0..n_levels, n),
                prop_oneof![Just(0.5f32), Just(1.0), Just(2.5)],
                prop::collection::vec(prop_oneof![Just(0.0f32), Just(3.0), Just(8.0)], h * w),
                prop::collection::vec((0..n, 0u8..3), 0..3),
            )
        })
        .prop_map(
            |(
                cells,
                valid,
                (t, radius, mode),
                (border, subpixel, ties),
                levels,
                step,
                dustbin_boost,
                poison,
            )| Case {
                cells,
                valid,
                cfg: DetectConfig::new()
                    .with_threshold(THRESHOLDS[t])
                    .with_nms_radius(radius)
                    .with_border(border)
                    .with_subpixel(subpixel)
                    .with_ties(ties)
                    .with_mode(mode),
                levels,
                step,
                dustbin_boost,
                poison,
            },
        )
}

impl Case {
    fn logits(&self) -> Vec<f32> {
        let plane = self.cells.height * self.cells.width;
        let mut data: Vec<f32> = self
            .levels
            .iter()
            .map(|&l| self.step * f32::from(l))
            .collect();
        for (cell, boost) in self.dustbin_boost.iter().enumerate() {
            data[PIXELS * plane + cell] += boost;
        }
        for &(i, kind) in &self.poison {
            data[i] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][usize::from(kind)];
        }
        data
    }

    fn image(&self) -> GridSize {
        GridSize::new(self.cells.height * CELL, self.cells.width * CELL)
    }
}

fn all_pixels(cells: GridSize) -> usize {
    cells.height * cells.width * PIXELS
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn f32_matches_reference(case in case()) {
        let data = case.logits();
        let view = LogitsView::new(&data, case.cells).unwrap();
        let map = heatmap(&|c, cy, cx| view.get(c, cy, cx), case.cells);
        let expected = reference_from_heatmap(&map, case.image(), case.valid, &case.cfg);
        let got = run_detect(&Logits::F32(view), case.valid, &case.cfg, all_pixels(case.cells)).unwrap();
        prop_assert_eq!(got, expected);
    }

    #[test]
    fn int8_matches_reference(case in case(), zero_point in -3i8..=3, scale in 0.2f32..3.0) {
        let q: Vec<i8> = case.levels.iter().enumerate().map(|(i, &l)| {
            let boost = if i >= PIXELS * case.cells.height * case.cells.width { 3 } else { 0 };
            l + boost + zero_point
        }).collect();
        let view = QuantLogitsView::new(&q, case.cells, scale, zero_point).unwrap();
        let map = heatmap(&|c, cy, cx| view.get(c, cy, cx), case.cells);
        let expected = reference_from_heatmap(&map, case.image(), case.valid, &case.cfg);
        let got = run_detect(&Logits::Int8(view), case.valid, &case.cfg, all_pixels(case.cells)).unwrap();
        prop_assert_eq!(got, expected);
    }

    #[test]
    fn parity_needs_exactly_the_keypoint_count(case in case()) {
        let cfg = case.cfg.with_mode(DetectMode::Parity);
        let data = case.logits();
        let logits = Logits::F32(LogitsView::new(&data, case.cells).unwrap());
        let all = run_detect(&logits, case.valid, &cfg, all_pixels(case.cells)).unwrap();
        let exact = run_detect(&logits, case.valid, &cfg, all.len()).unwrap();
        prop_assert_eq!(&exact, &all);
        if let Some(fewer) = all.len().checked_sub(1) {
            let err = run_detect(&logits, case.valid, &cfg, fewer).unwrap_err();
            let expected = Error::Capacity(CapacityError { what: "keypoints", needed: all.len(), capacity: fewer });
            prop_assert_eq!(err, expected);
        }
    }

    #[test]
    fn top_k_is_a_prefix_of_the_sorted_parity_set(case in case(), k in 0..=MAX_K) {
        let data = case.logits();
        let logits = Logits::F32(LogitsView::new(&data, case.cells).unwrap());
        let all = run_detect(&logits, case.valid, &case.cfg.with_mode(DetectMode::Parity), all_pixels(case.cells)).unwrap();
        let top = run_detect(&logits, case.valid, &case.cfg.with_mode(DetectMode::TopK(k)), k).unwrap();
        let mut sorted = all.clone();
        sort_ranked(&mut sorted);
        sorted.truncate(k);
        prop_assert_eq!(top, sorted);
    }
}

/// Threshold for the near-threshold cases.
const NEAR_T: f32 = 0.03;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every cell's best score is set close to the threshold (from half to
    /// one and a half times it) with all logits near the maximum, so that the
    /// lower bound behind the cell skip is tight: the case where skipping
    /// cells without computing their softmax is most delicate.
    #[test]
    fn cells_near_the_threshold_match_reference(
        h in 1..=4usize,
        w in 1..=4usize,
        radius in 0..=10usize,
        seed in any::<u64>(),
        top in any::<bool>(),
    ) {
        let cells = GridSize::new(h, w);
        let plane = h * w;
        let mut rng = detect_support::Rng(seed | 1);
        let mut data = vec![0.0f32; KEYPOINT_CHANNELS * plane];
        for cell in 0..plane {
            // Softmax sum relative to the best pixel (logit 0): 1 / best score.
            let sum = 1.0 / (f64::from(NEAR_T) * f64::from(rng.range(0.5, 1.5)));
            let others = PIXELS as f64 - 1.0;
            let base = ((sum - 2.0) / others).ln() as f32;
            let best = (rng.next_u64() % PIXELS as u64) as usize;
            let mut mass = 0.0f64;
            for c in 0..PIXELS {
                let l = if c == best { 0.0 } else { (base + rng.range(-0.1, 0.1)).min(-0.01) };
                data[c * plane + cell] = l;
                mass += f64::from(l).exp();
            }
            data[PIXELS * plane + cell] = (sum - mass).max(0.05).ln() as f32;
        }
        let mode = if top { DetectMode::TopK(5) } else { DetectMode::Parity };
        let cfg = DetectConfig::new().with_threshold(NEAR_T).with_nms_radius(radius).with_mode(mode);
        let valid = GridSize::new(h * CELL, w * CELL);
        let view = LogitsView::new(&data, cells).unwrap();
        let map = heatmap(&|c, cy, cx| view.get(c, cy, cx), cells);
        let expected = reference_from_heatmap(&map, valid, valid, &cfg);
        let got = run_detect(&Logits::F32(view), valid, &cfg, all_pixels(cells)).unwrap();
        prop_assert_eq!(got, expected);
    }
}
