//! Figures fit to publish, rendered to SVG and PNG with plotters: line figures ([`Figure`]),
//! field pictures in physical coordinates ([`FieldPicture`]: particles or a grid coloured by a
//! value) and heat maps over two parameter axes ([`HeatMap`]).
//!
//! Every kind builds a [`Chart`] — the model of what is drawn: title, axes with the ticks the
//! module chose and their labels ([`ticks`]), legend entries with the sample each one draws,
//! the colour bar — and lays it out; [`Chart::defects`] lists what would make it unfit to
//! publish (an axis without labelled ticks, a legend entry that draws nothing), and rendering
//! refuses such a figure, so a report cannot carry one. Curves are told apart by colour *and*
//! dash *and* marker ([`colour`]); dense series are drawn as lines, markers mark sparse data.
//! Text is laid out with the bundled DejaVu Sans (registered once through
//! `plotters::style::register_font`), so no system font is needed. On a log axis, points that
//! are not positive are left out of the plot (they remain in the figure's series CSV,
//! [`Figure::series`]).
//!
//! Entry points: [`Figure`], [`Curve`], [`Curve::slope_guide`], [`FieldPicture`], [`HeatMap`],
//! [`Chart`]; each kind has `render_svg` and `render_png`.

mod canvas;
pub mod chart;
pub mod colour;
mod field;
mod figure;
mod heatmap;
pub mod ticks;

pub use chart::{Chart, LegendEntry, Sample};
pub use colour::ColourMap;
pub use field::{FieldPicture, Layer};
pub use figure::Figure;
pub use heatmap::{HeatCell, HeatMap};

use plotters::prelude::FontStyle;
use std::sync::Once;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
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
            plotters::style::register_font(canvas::FONT, style, FONT_BYTES)
                .unwrap_or_else(|_| panic!("bundled DejaVuSans.ttf is not a valid font"));
        }
    });
}

/// Axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic.
    Log,
}

/// One axis.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// What a curve is; how it is drawn follows from that and from its number of points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A line through the samples, in the curve's colour and dash; markers on the samples
    /// only when the curve is sparse (at most [`SPARSE`] points), so dense series stay lines.
    LinePoints,
    /// Markers only (data without an order, digitised references), in the curve's marker
    /// shape; smaller when there are many.
    Points,
    /// A grey dashed line: a reference or guide; a single point is drawn as a ring.
    Reference,
    /// Grey rings around points that other curves draw (e.g. the Pareto front), no line.
    Highlight,
    /// Grey small rings, no line: scattered reference data (digitised measurements), styled
    /// as a reference so that it takes no method's colour.
    ReferencePoints,
    /// A legend entry only, for cases with no value to draw ([`Curve::not_plotted`]).
    NotPlotted,
}

/// The largest number of points a line curve has and still gets markers on its samples.
pub const SPARSE: usize = 24;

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

    /// Scattered reference data (digitised points without an order): grey rings.
    pub fn reference_points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::ReferencePoints,
        }
    }

    /// Rings around points of other curves (a selection such as the Pareto front).
    pub fn highlight(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: Style::Highlight,
        }
    }

    /// A legend entry only, for cases with nothing to draw (runs that went unstable have no
    /// error to plot): "`why`, not plotted: a, b, c (+ n more)". Drawing such cases at a
    /// made-up value would show numbers that were never measured.
    pub fn not_plotted(why: &str, cases: &[String]) -> Self {
        const SHOWN: usize = 3;
        let mut list = cases[..cases.len().min(SHOWN)].join(", ");
        if cases.len() > SHOWN {
            list.push_str(&format!(" (+ {} more)", cases.len() - SHOWN));
        }
        Self {
            label: format!("{why}, not plotted: {list}"),
            points: Vec::new(),
            style: Style::NotPlotted,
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
