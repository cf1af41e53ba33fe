//! Line charts as PNG, drawn with embedded-graphics on the CLI's
//! [`Framebuffer`]: the accuracy curves of `liftfeat eval` and the
//! trajectory of `liftfeat vo`. No plotting crate: the framebuffer, lines
//! and a monospace font already cover axes, curves and a legend.

use std::path::Path;

use embedded_graphics::mono_font::ascii::FONT_6X10;
use embedded_graphics::mono_font::MonoTextStyle;
use embedded_graphics::pixelcolor::{Rgb888, RgbColor};
use embedded_graphics::prelude::{Point, Primitive, Size};
use embedded_graphics::primitives::{Line, PrimitiveStyle, Rectangle};
use embedded_graphics::text::{Alignment, Text};
use embedded_graphics::Drawable;

use super::framebuffer::Framebuffer;
use super::CliError;

/// Picture size in pixels.
const WIDTH: usize = 640;
/// Picture height in pixels.
const HEIGHT: usize = 480;
/// Space left of the plot area (tick labels, y label).
const MARGIN_LEFT: i32 = 64;
/// Space right of the plot area.
const MARGIN_RIGHT: i32 = 20;
/// Space above the plot area (title).
const MARGIN_TOP: i32 = 30;
/// Space below the plot area (tick labels, x label).
const MARGIN_BOTTOM: i32 = 50;
/// Tick intervals per axis.
const TICKS: i32 = 5;
/// Length of a tick mark in pixels.
const TICK_LEN: i32 = 4;
/// Height of one legend line in pixels.
const LEGEND_LINE: i32 = 14;
/// Length of the legend's colour sample in pixels.
const LEGEND_SAMPLE: i32 = 16;
/// Curve width in pixels.
const CURVE_WIDTH: u32 = 2;
/// Fraction of the data range added on each side when ranges come from data.
const DATA_PADDING: f64 = 0.05;
/// Background, axes and text colours.
const BACKGROUND: Rgb888 = Rgb888::WHITE;
const INK: Rgb888 = Rgb888::BLACK;
const GRID: Rgb888 = Rgb888::new(225, 225, 225);
/// Curve colours, in series order (repeated when there are more series).
pub const PALETTE: [Rgb888; 4] = [
    Rgb888::new(0, 114, 178),
    Rgb888::new(213, 94, 0),
    Rgb888::new(0, 158, 115),
    Rgb888::new(204, 121, 167),
];

/// One curve: points in data units, drawn as a polyline in order; a
/// non-finite point breaks the line.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` in data units.
    pub points: Vec<(f64, f64)>,
}

/// A chart: axes with ranges, labels and curves.
pub struct Chart {
    /// Above the plot.
    pub title: String,
    /// Under the x axis.
    pub x_label: String,
    /// Left of the y axis (written horizontally above it).
    pub y_label: String,
    /// `(min, max)` of the x axis.
    pub x_range: (f64, f64),
    /// `(min, max)` of the y axis.
    pub y_range: (f64, f64),
    /// The curves.
    pub series: Vec<Series>,
}

impl Chart {
    /// Ranges that hold every finite point with a margin, the same scale on
    /// both axes (a top view of a trajectory keeps its shape).
    pub fn fit_equal_aspect(&mut self) {
        let pts = self
            .series
            .iter()
            .flat_map(|s| &s.points)
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        let (pw, ph) = plot_size();
        // Data units per pixel, the larger of both axes, never zero.
        let unit = ((x1 - x0) / f64::from(pw))
            .max((y1 - y0) / f64::from(ph))
            .max(f64::MIN_POSITIVE)
            * (1.0 + 2.0 * DATA_PADDING);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (hw, hh) = (unit * f64::from(pw) / 2.0, unit * f64::from(ph) / 2.0);
        self.x_range = (cx - hw, cx + hw);
        self.y_range = (cy - hh, cy + hh);
    }
}

/// Width and height of the plot area in pixels.
fn plot_size() -> (i32, i32) {
    (
        WIDTH as i32 - MARGIN_LEFT - MARGIN_RIGHT,
        HEIGHT as i32 - MARGIN_TOP - MARGIN_BOTTOM,
    )
}

/// Maps data to pixels; `None` for non-finite or far-away points.
struct Mapping {
    x_range: (f64, f64),
    y_range: (f64, f64),
}

impl Mapping {
    fn pixel(&self, x: f64, y: f64) -> Option<Point> {
        let (pw, ph) = plot_size();
        let fx = (x - self.x_range.0) / (self.x_range.1 - self.x_range.0);
        let fy = (y - self.y_range.0) / (self.y_range.1 - self.y_range.0);
        // Points far outside would overflow i32; a few plot sizes out is enough.
        let limit = 4.0;
        if !(fx.abs() < limit && fy.abs() < limit) {
            return None;
        }
        Some(Point::new(
            MARGIN_LEFT + (fx * f64::from(pw)).round() as i32,
            MARGIN_TOP + ph - (fy * f64::from(ph)).round() as i32,
        ))
    }
}

/// A short tick label: integers without decimals, others with up to 2.
fn tick_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

/// Draws `chart` and saves it as a PNG.
pub fn save_chart(chart: &Chart, path: &Path) -> Result<(), CliError> {
    let mut fb = Framebuffer::new(WIDTH, HEIGHT);
    let Ok(()) = draw_chart(chart, &mut fb);
    fb.save(path)
}

fn draw_chart(chart: &Chart, fb: &mut Framebuffer) -> Result<(), std::convert::Infallible> {
    let (pw, ph) = plot_size();
    let text = MonoTextStyle::new(&FONT_6X10, INK);
    Rectangle::new(Point::zero(), Size::new(WIDTH as u32, HEIGHT as u32))
        .into_styled(PrimitiveStyle::with_fill(BACKGROUND))
        .draw(fb)?;
    let map = Mapping {
        x_range: chart.x_range,
        y_range: chart.y_range,
    };
    let (left, top, right, bottom) = (MARGIN_LEFT, MARGIN_TOP, MARGIN_LEFT + pw, MARGIN_TOP + ph);
    for i in 0..=TICKS {
        let f = f64::from(i) / f64::from(TICKS);
        let gx = left + (f * f64::from(pw)).round() as i32;
        let gy = bottom - (f * f64::from(ph)).round() as i32;
        let grid = PrimitiveStyle::with_stroke(GRID, 1);
        Line::new(Point::new(gx, top), Point::new(gx, bottom))
            .into_styled(grid)
            .draw(fb)?;
        Line::new(Point::new(left, gy), Point::new(right, gy))
            .into_styled(grid)
            .draw(fb)?;
        let ink = PrimitiveStyle::with_stroke(INK, 1);
        Line::new(Point::new(gx, bottom), Point::new(gx, bottom + TICK_LEN))
            .into_styled(ink)
            .draw(fb)?;
        Line::new(Point::new(left - TICK_LEN, gy), Point::new(left, gy))
            .into_styled(ink)
            .draw(fb)?;
        let xv = chart.x_range.0 + f * (chart.x_range.1 - chart.x_range.0);
        let yv = chart.y_range.0 + f * (chart.y_range.1 - chart.y_range.0);
        Text::with_alignment(
            &tick_label(xv),
            Point::new(gx, bottom + TICK_LEN + 10),
            text,
            Alignment::Center,
        )
        .draw(fb)?;
        Text::with_alignment(
            &tick_label(yv),
            Point::new(left - TICK_LEN - 2, gy + 3),
            text,
            Alignment::Right,
        )
        .draw(fb)?;
    }
    Rectangle::new(
        Point::new(left, top),
        Size::new(pw as u32 + 1, ph as u32 + 1),
    )
    .into_styled(PrimitiveStyle::with_stroke(INK, 1))
    .draw(fb)?;
    Text::with_alignment(
        &chart.title,
        Point::new(WIDTH as i32 / 2, MARGIN_TOP / 2 + 3),
        text,
        Alignment::Center,
    )
    .draw(fb)?;
    Text::with_alignment(
        &chart.x_label,
        Point::new(left + pw / 2, HEIGHT as i32 - 12),
        text,
        Alignment::Center,
    )
    .draw(fb)?;
    Text::new(&chart.y_label, Point::new(4, top - 6), text).draw(fb)?;
    for (n, s) in chart.series.iter().enumerate() {
        let color = PALETTE[n % PALETTE.len()];
        let style = PrimitiveStyle::with_stroke(color, CURVE_WIDTH);
        let mut prev: Option<Point> = None;
        for &(x, y) in &s.points {
            let p = map.pixel(x, y);
            if let (Some(a), Some(b)) = (prev, p) {
                Line::new(a, b).into_styled(style).draw(fb)?;
            }
            prev = p;
        }
        let ly = top + 12 + n as i32 * LEGEND_LINE;
        let lx = right - 150;
        Line::new(
            Point::new(lx, ly - 3),
            Point::new(lx + LEGEND_SAMPLE, ly - 3),
        )
        .into_styled(style)
        .draw(fb)?;
        Text::new(&s.label, Point::new(lx + LEGEND_SAMPLE + 4, ly), text).draw(fb)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_puts_range_corners_on_the_plot_corners() {
        let map = Mapping {
            x_range: (0.0, 10.0),
            y_range: (0.0, 1.0),
        };
        let (pw, ph) = plot_size();
        assert_eq!(
            map.pixel(0.0, 0.0),
            Some(Point::new(MARGIN_LEFT, MARGIN_TOP + ph))
        );
        assert_eq!(
            map.pixel(10.0, 1.0),
            Some(Point::new(MARGIN_LEFT + pw, MARGIN_TOP))
        );
        assert_eq!(map.pixel(f64::NAN, 0.5), None);
        assert_eq!(map.pixel(1e300, 0.5), None);
    }

    #[test]
    fn equal_aspect_ranges_hold_the_points_at_one_scale() {
        let mut chart = Chart {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            series: vec![Series {
                label: "a".into(),
                points: vec![(0.0, 0.0), (10.0, 1.0), (f64::NAN, 3.0)],
            }],
        };
        chart.fit_equal_aspect();
        let (pw, ph) = plot_size();
        let (xs, ys) = (
            chart.x_range.1 - chart.x_range.0,
            chart.y_range.1 - chart.y_range.0,
        );
        assert!((xs / f64::from(pw) - ys / f64::from(ph)).abs() < 1e-9);
        assert!(chart.x_range.0 < 0.0 && chart.x_range.1 > 10.0);
        assert!(chart.y_range.0 < 0.0 && chart.y_range.1 > 1.0);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(5.0), "5");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(12.34), "12.3");
    }
}
