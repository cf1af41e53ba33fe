//! Shared by the `detect_*` tests: a naive reference detector, ASCII pictures
//! of scores and keypoints, and a small deterministic random generator.
#![allow(dead_code)]

use liftfeat_core::detect::{detect, scratch_len, DetectConfig, DetectMode, PeakTies, SubPixel};
use liftfeat_core::view::{GridSize, Logits, LogitsView};
use liftfeat_core::{math, Error, Keypoint, CELL, KEYPOINT_CHANNELS};

/// Channels per cell that are pixels.
pub const PIXELS: usize = CELL * CELL;

/// Index of channel `c` of cell `(cy, cx)` in a `65 x Hc x Wc` buffer.
pub fn idx(cells: GridSize, c: usize, cy: usize, cx: usize) -> usize {
    (c * cells.height + cy) * cells.width + cx
}

/// The full `H x W` score heatmap, the obvious way: per cell, max-subtracted
/// softmax with `math::exp`, summed in channel order, times `1 / sum`; a cell
/// with a non-finite logit scores 0 everywhere.
pub fn heatmap(logit: &dyn Fn(usize, usize, usize) -> f32, cells: GridSize) -> Vec<f32> {
    let (h, w) = (cells.height * CELL, cells.width * CELL);
    let mut map = vec![0.0f32; h * w];
    for cy in 0..cells.height {
        for cx in 0..cells.width {
            let l: Vec<f32> = (0..KEYPOINT_CHANNELS).map(|c| logit(c, cy, cx)).collect();
            if l.iter().any(|v| !v.is_finite()) {
                continue;
            }
            let m = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let e: Vec<f32> = l.iter().map(|&v| math::exp(v - m)).collect();
            let mut sum = 0.0f32;
            for v in &e {
                sum += v;
            }
            let inv = 1.0 / sum;
            for c in 0..PIXELS {
                map[(cy * CELL + c / CELL) * w + cx * CELL + c % CELL] = e[c] * inv;
            }
        }
    }
    map
}

/// Vertex of the parabola through three samples at -1, 0, 1, within half a
/// pixel; 0 when they are level.
fn parabola_vertex(before: f32, peak: f32, after: f32) -> f32 {
    let curvature = before - 2.0 * peak + after;
    if curvature.is_nan() || curvature >= 0.0 {
        return 0.0;
    }
    (0.5 * (before - after) / curvature).clamp(-0.5, 0.5)
}

/// Brute-force NMS + threshold + mask + border margin over a heatmap,
/// row-major, then the sub-pixel step, then the mode's selection (a full
/// sort for top-k: score descending, then position).
pub fn reference_from_heatmap(
    map: &[f32],
    image: GridSize,
    valid: GridSize,
    cfg: &DetectConfig,
) -> Vec<Keypoint> {
    let (h, w, r) = (image.height, image.width, cfg.nms_radius as isize);
    let b = cfg.border;
    let mut kps = Vec::new();
    for y in 0..valid.height.min(h) {
        for x in 0..valid.width.min(w) {
            let s = map[y * w + x];
            if s <= cfg.threshold {
                continue;
            }
            if y < b || x < b || y + b >= valid.height || x + b >= valid.width {
                continue;
            }
            let mut is_max = true;
            for dy in -r..=r {
                for dx in -r..=r {
                    let (ny, nx) = (y as isize + dy, x as isize + dx);
                    if ny >= 0 && nx >= 0 && (ny as usize) < h && (nx as usize) < w {
                        let other = map[ny as usize * w + nx as usize];
                        is_max &= other <= s;
                        // PeakTies::First: an equal pixel earlier in row-major order wins.
                        let earlier = (ny, nx) < (y as isize, x as isize);
                        is_max &= !(cfg.ties == PeakTies::First && other == s && earlier);
                    }
                }
            }
            if !is_max {
                continue;
            }
            let (mut fx, mut fy) = (x as f32, y as f32);
            if cfg.subpixel == SubPixel::Quadratic {
                if x >= 1 && x + 1 < w {
                    fx += parabola_vertex(map[y * w + x - 1], s, map[y * w + x + 1]);
                }
                if y >= 1 && y + 1 < h {
                    fy += parabola_vertex(map[(y - 1) * w + x], s, map[(y + 1) * w + x]);
                }
            }
            kps.push(Keypoint {
                x: fx,
                y: fy,
                score: s,
            });
        }
    }
    if let DetectMode::TopK(k) = cfg.mode {
        sort_ranked(&mut kps);
        kps.truncate(k);
    }
    kps
}

/// Sorts keypoints as top-k ranks them: score descending, then row, then
/// column (row-major order for whole pixels).
pub fn sort_ranked(kps: &mut [Keypoint]) {
    kps.sort_by(|a, b| {
        b.score
            .total_cmp(&a.score)
            .then(a.y.total_cmp(&b.y))
            .then(a.x.total_cmp(&b.x))
    });
}

/// The naive reference detector over f32 logits.
pub fn reference_detect(
    data: &[f32],
    cells: GridSize,
    valid: GridSize,
    cfg: &DetectConfig,
) -> Vec<Keypoint> {
    let map = heatmap(&|c, cy, cx| data[idx(cells, c, cy, cx)], cells);
    let image = GridSize::new(cells.height * CELL, cells.width * CELL);
    reference_from_heatmap(&map, image, valid, cfg)
}

/// Runs the library detector with exactly sized buffers (`out_len` outputs).
pub fn run_detect(
    logits: &Logits<'_>,
    valid: GridSize,
    cfg: &DetectConfig,
    out_len: usize,
) -> Result<Vec<Keypoint>, Error> {
    let mut scratch = vec![f32::NAN; scratch_len(logits.cells(), cfg)];
    let mut out = vec![Keypoint::default(); out_len];
    let n = detect(logits, valid, cfg, &mut scratch, &mut out)?;
    out.truncate(n);
    Ok(out)
}

/// Runs the library detector on f32 logits with room for every pixel.
pub fn run_f32(
    data: &[f32],
    cells: GridSize,
    valid: GridSize,
    cfg: &DetectConfig,
) -> Vec<Keypoint> {
    let view = LogitsView::new(data, cells).expect("test logits have the right shape");
    let out_len = cells.height * cells.width * PIXELS;
    run_detect(&Logits::F32(view), valid, cfg, out_len).expect("detect succeeds")
}

/// Score of one ASCII level: `'1'..='9'` is `level * ASCII_UNIT`.
pub const ASCII_UNIT: f32 = 1e-10;
/// Logit of a `'.'` pixel: its score is about 1e-26, far below any level.
const ASCII_EMPTY_LOGIT: f32 = -60.0;

/// Logits whose scores draw `picture` (one string per pixel row, width and
/// height multiples of 8): `'.'` is (almost) nothing, a digit `d` is
/// `d * ASCII_UNIT`. The "no keypoint" logit is 0 and all pixel mass stays
/// below half an ulp of 1, so every softmax sum is exactly 1 and equal digits
/// give bit-equal scores, also across cells.
pub fn logits_from_ascii(picture: &[&str]) -> (Vec<f32>, GridSize) {
    let h = picture.len();
    let w = picture[0].len();
    assert!(
        h.is_multiple_of(CELL) && w.is_multiple_of(CELL),
        "picture must be a multiple of 8"
    );
    let cells = GridSize::new(h / CELL, w / CELL);
    let mut data = vec![0.0f32; KEYPOINT_CHANNELS * h * w / PIXELS];
    for (y, row) in picture.iter().enumerate() {
        assert_eq!(row.len(), w, "ragged picture");
        for (x, ch) in row.chars().enumerate() {
            let logit = match ch.to_digit(10) {
                Some(d) if d > 0 => ((f64::from(d) * f64::from(ASCII_UNIT)).ln()) as f32,
                _ => ASCII_EMPTY_LOGIT,
            };
            let c = (y % CELL) * CELL + x % CELL;
            data[idx(cells, c, y / CELL, x / CELL)] = logit;
        }
    }
    (data, cells)
}

/// The `(x, y)` of every `'X'` in `picture`, row-major.
pub fn points_from_ascii(picture: &[&str]) -> Vec<(usize, usize)> {
    let mut pts = Vec::new();
    for (y, row) in picture.iter().enumerate() {
        for (x, ch) in row.chars().enumerate() {
            if ch == 'X' {
                pts.push((x, y));
            }
        }
    }
    pts
}

/// `(x, y)` of keypoints, for comparing with [`points_from_ascii`].
pub fn positions(kps: &[Keypoint]) -> Vec<(usize, usize)> {
    kps.iter().map(|k| (k.x as usize, k.y as usize)).collect()
}

/// xorshift64*: deterministic, good enough for test data.
pub struct Rng(pub u64);

impl Rng {
    /// Next raw 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
}

/// Fraction of cells with texture in [`realistic_logits`].
pub const TEXTURED_FRACTION: f32 = 0.5;
/// Most boosted pixels in one textured cell.
const MAX_PEAKS_PER_CELL: u64 = 4;

/// Logits like a trained network's: a strong "no keypoint" channel and noisy
/// pixel channels; in half of the cells, 1 to 4 pixels are boosted. At
/// threshold 0.1 about 1% of the pixels pass (printed by `detect_math_effect`).
pub fn realistic_logits(cells: GridSize, rng: &mut Rng) -> Vec<f32> {
    let mut data = vec![0.0f32; KEYPOINT_CHANNELS * cells.height * cells.width];
    for cy in 0..cells.height {
        for cx in 0..cells.width {
            for c in 0..PIXELS {
                data[idx(cells, c, cy, cx)] = rng.range(-3.0, 3.0);
            }
            data[idx(cells, PIXELS, cy, cx)] = rng.range(3.0, 8.0);
            if rng.unit() < TEXTURED_FRACTION {
                for _ in 0..=rng.next_u64() % MAX_PEAKS_PER_CELL {
                    let c = (rng.next_u64() % PIXELS as u64) as usize;
                    data[idx(cells, c, cy, cx)] = rng.range(2.0, 10.0);
                }
            }
        }
    }
    data
}

/// Fraction of scores strictly above `threshold`.
pub fn pass_fraction(map: &[f32], threshold: f32) -> f64 {
    map.iter().filter(|&&s| s > threshold).count() as f64 / map.len() as f64
}
