//! A small declarative figure, rendered to SVG and PNG with plotters.
//!
//! A [`Figure`] has a title, two [`Axis`] (label, unit, linear or log scale), and [`Curve`]s
//! (lines, points, or dashed reference lines such as slope guides). Text is laid out with the
//! bundled DejaVu Sans (registered once through `plotters::style::register_font`), so no
//! system font is needed. On a log axis, points that are not positive are left out of the
//! plot (they remain in the figure's series CSV, [`Figure::series`]).
//!
//! Entry points: [`Figure`], [`Figure::render_svg`], [`Figure::render_png`],
//! [`Curve::slope_guide`].

use crate::study::Series;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

const FONT: &str = "sans-serif";
/// Okabe & Ito's colour-blind-safe palette (black last, for the eighth curve).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            // The bundled font is valid TTF; a failure here is a build defect.
            plotters::style::register_font(FONT, style, FONT_BYTES)
                .unwrap_or_else(|_| panic!("bundled DejaVuSans.ttf is not a valid font"));
        }
    });
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic.
    Log,
}

/// One axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Quantity, e.g. `Δx`.
    pub label: String,
    /// Unit, e.g. `m`, or `1` for dimensionless.
    pub unit: String,
    /// Scale.
    pub scale: Scale,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: &str, unit: &str) -> Self {
        Self {
            label: label.into(),
            unit: unit.into(),
            scale: Scale::Linear,
        }
    }

    /// A log axis.
    pub fn log(label: &str, unit: &str) -> Self {
        Self {
            label: label.into(),
            unit: unit.into(),
            scale: Scale::Log,
        }
    }

    /// `label [unit]`: the axis title and the series column name.
    pub fn title(&self) -> String {
        format!("{} [{}]", self.label, self.unit)
    }
}

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Solid line with point markers.
    LinePoints,
    /// Markers only.
    Points,
    /// Dashed grey line: a reference or guide.
    Reference,
}

/// One labelled curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend label (also the `case` column of the series CSV).
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Style.
    pub style: Style,
}

impl Curve {
    /// A line with markers.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::LinePoints,
        }
    }

    /// Markers only.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Points,
        }
    }

    /// A dashed reference line through the given points.
    pub fn reference(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Reference,
        }
    }

    /// A log-log slope guide `y = y0·(x/x0)^slope` from `x0` to `x1`.
    pub fn slope_guide(slope: f64, x0: f64, x1: f64, y0: f64) -> Self {
        Self::reference(
            format!("slope {slope}"),
            vec![(x0, y0), (x1, y0 * (x1 / x0).powf(slope))],
        )
    }
}

/// A figure: `fig_<name>.svg` / `.png`, data in `series_<name>.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File stem after `fig_`.
    pub name: String,
    /// Title.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Curves, drawn in order.
    pub curves: Vec<Curve>,
}

/// Choices made from the data before drawing.
struct Layout {
    x_decades: bool,
    y_decades: bool,
    /// Axis spans, so that a linear tick that is zero up to round-off prints as 0.
    x_span: f64,
    y_span: f64,
    legend: SeriesLabelPosition,
}

fn usable(v: f64, s: Scale) -> bool {
    v.is_finite() && (s == Scale::Linear || v > 0.0)
}

fn range(values: impl Iterator<Item = f64>, s: Scale) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| usable(*v, s))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if !lo.is_finite() {
        return match s {
            Scale::Linear => (0.0, 1.0),
            Scale::Log => (0.1, 10.0),
        };
    }
    match s {
        Scale::Linear => {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5 * lo.abs().max(1.0)
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            let (l, h) = (lo.log10(), hi.log10());
            let pad = if h > l { 0.05 * (h - l) } else { 0.5 };
            (10f64.powf(l - pad), 10f64.powf(h + pad))
        }
    }
}

/// Whether a log axis over `[lo, hi]` holds at least two powers of ten (then only those are
/// labelled, so minor ticks do not crowd the axis).
fn decades(lo: f64, hi: f64, s: Scale) -> bool {
    s == Scale::Log && hi.log10().floor() - lo.log10().ceil() >= 1.0
}

fn tick(v: &f64, s: Scale, decades_only: bool, span: f64) -> String {
    let a = v.abs();
    if s == Scale::Linear && a <= 1e-9 * span {
        return "0".into();
    }
    if decades_only {
        let l = a.log10();
        if (l - l.round()).abs() > 1e-9 {
            return String::new();
        }
    }
    if s == Scale::Log || (a != 0.0 && !(1e-3..1e4).contains(&a)) {
        let e = format!("{v:.0e}");
        e.strip_suffix("e0").map(str::to_string).unwrap_or(e)
    } else {
        let t = format!("{v:.3}");
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl Figure {
    /// A figure with no curves.
    pub fn new(name: impl Into<String>, title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            x,
            y,
            curves: Vec::new(),
        }
    }

    /// Adds a curve.
    pub fn push(&mut self, c: Curve) {
        self.curves.push(c);
    }

    /// The plotted data: header `case,<x title>,<y title>`, case = curve label (reference
    /// guides included, so a re-plot shows what the figure shows).
    pub fn series(&self) -> Series {
        let mut s = Series::new(self.name.clone(), &[&self.x.title(), &self.y.title()]);
        for c in &self.curves {
            for &(x, y) in &c.points {
                s.push(&c.label, vec![x, y]);
            }
        }
        s
    }

    /// Writes an SVG (800×560).
    pub fn render_svg(&self, path: &Path) -> Result<(), String> {
        register_font();
        let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
        self.draw(root)
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Writes a PNG (1200×840, for dense plots and quick viewing).
    pub fn render_png(&self, path: &Path) -> Result<(), String> {
        register_font();
        let root = BitMapBackend::new(path, (1200, 840)).into_drawing_area();
        self.draw(root)
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let (x0, x1) = range(
            self.curves
                .iter()
                .flat_map(|c| c.points.iter().map(|p| p.0)),
            self.x.scale,
        );
        let (y0, y1) = range(
            self.curves
                .iter()
                .flat_map(|c| c.points.iter().map(|p| p.1)),
            self.y.scale,
        );
        let layout = Layout {
            x_decades: decades(x0, x1, self.x.scale),
            y_decades: decades(y0, y1, self.y.scale),
            x_span: x1 - x0,
            y_span: y1 - y0,
            legend: self.emptiest_corner((x0, x1), (y0, y1)),
        };
        match (self.x.scale, self.y.scale) {
            (Scale::Linear, Scale::Linear) => self.draw_in(root, x0..x1, y0..y1, layout),
            (Scale::Log, Scale::Linear) => self.draw_in(root, (x0..x1).log_scale(), y0..y1, layout),
            (Scale::Linear, Scale::Log) => self.draw_in(root, x0..x1, (y0..y1).log_scale(), layout),
            (Scale::Log, Scale::Log) => {
                self.draw_in(root, (x0..x1).log_scale(), (y0..y1).log_scale(), layout)
            }
        }
    }

    /// The plot corner with the fewest points (in axis-scaled coordinates): the legend goes
    /// there, so it hides as little data as possible.
    fn emptiest_corner(&self, xr: (f64, f64), yr: (f64, f64)) -> SeriesLabelPosition {
        let unit = |v: f64, (lo, hi): (f64, f64), s: Scale| match s {
            Scale::Linear => (v - lo) / (hi - lo),
            Scale::Log => (v.log10() - lo.log10()) / (hi.log10() - lo.log10()),
        };
        let mut counts = [0usize; 4];
        for c in &self.curves {
            for &(x, y) in &c.points {
                if !(usable(x, self.x.scale) && usable(y, self.y.scale)) {
                    continue;
                }
                let (u, w) = (unit(x, xr, self.x.scale), unit(y, yr, self.y.scale));
                if u < 0.45 && w > 0.55 {
                    counts[0] += 1;
                }
                if u > 0.55 && w > 0.55 {
                    counts[1] += 1;
                }
                if u < 0.45 && w < 0.45 {
                    counts[2] += 1;
                }
                if u > 0.55 && w < 0.45 {
                    counts[3] += 1;
                }
            }
        }
        let best = (0..4).min_by_key(|&i| counts[i]).unwrap_or(0);
        [
            SeriesLabelPosition::UpperLeft,
            SeriesLabelPosition::UpperRight,
            SeriesLabelPosition::LowerLeft,
            SeriesLabelPosition::LowerRight,
        ][best]
            .clone()
    }

    fn draw_in<DB, X, Y>(
        &self,
        root: DrawingArea<DB, Shift>,
        xr: X,
        yr: Y,
        layout: Layout,
    ) -> Result<(), String>
    where
        DB: DrawingBackend,
        DB::ErrorType: 'static,
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let px = root.dim_in_pixel().0 as f64 / 800.0;
        let font = |s: f64| (FONT, (s * px) as u32).into_font();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, font(22.0))
            .margin((14.0 * px) as u32)
            .x_label_area_size((52.0 * px) as u32)
            .y_label_area_size((78.0 * px) as u32)
            .build_cartesian_2d(xr, yr)
            .map_err(err)?;
        let (xs, ys) = (self.x.scale, self.y.scale);
        chart
            .configure_mesh()
            .x_desc(self.x.title())
            .y_desc(self.y.title())
            .axis_desc_style(font(17.0))
            .label_style(font(14.0))
            .x_label_formatter(&|v| tick(v, xs, layout.x_decades, layout.x_span))
            .y_label_formatter(&|v| tick(v, ys, layout.y_decades, layout.y_span))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let mut colour_index = 0;
        for c in &self.curves {
            let pts: Vec<(f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|p| usable(p.0, xs) && usable(p.1, ys))
                .collect();
            let colour = match c.style {
                Style::Reference => RGBColor(110, 110, 110),
                _ => {
                    colour_index += 1;
                    PALETTE[(colour_index - 1) % PALETTE.len()]
                }
            };
            let stroke = ShapeStyle::from(colour).stroke_width((2.0 * px).max(1.0) as u32);
            let r = (3.5 * px) as i32;
            match c.style {
                Style::LinePoints => {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), stroke))
                        .map_err(err)?;
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, r, colour.filled())))
                        .map_err(err)?
                        .label(&c.label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], stroke));
                }
                Style::Points => {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, r, colour.filled())))
                        .map_err(err)?
                        .label(&c.label)
                        .legend(move |(x, y)| Circle::new((x + 10, y), r, colour.filled()));
                }
                Style::Reference => {
                    chart
                        .draw_series(DashedLineSeries::new(
                            pts,
                            (8.0 * px) as u32,
                            (5.0 * px) as u32,
                            stroke,
                        ))
                        .map_err(err)?
                        .label(&c.label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], stroke));
                }
            }
        }
        if self.curves.iter().any(|c| !c.label.is_empty()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .label_font(font(14.0))
                .position(layout.legend)
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_ticks() {
        let (lo, hi) = range([1e-3, 1e-1, -1.0, f64::NAN].into_iter(), Scale::Log);
        assert!(lo < 1e-3 && lo > 1e-4 && hi > 1e-1 && hi < 1.0);
        assert_eq!(tick(&0.25, Scale::Linear, false, 1.0), "0.25");
        assert_eq!(tick(&-6e-17, Scale::Linear, false, 1.4), "0");
        assert_eq!(tick(&2e-12, Scale::Linear, false, 1e-11), "2e-12");
        assert_eq!(tick(&1e-6, Scale::Log, true, 1.0), "1e-6");
        assert_eq!(tick(&3e-6, Scale::Log, true, 1.0), "");
        assert_eq!(tick(&3e-6, Scale::Log, false, 1.0), "3e-6");
        assert!(decades(0.5e-3, 2e-2, Scale::Log) && !decades(2e-3, 9e-3, Scale::Log));
    }
}
