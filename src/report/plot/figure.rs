//! Line figures: curves on two numeric axes.
//!
//! Each non-reference curve gets its own colour, dash pattern and marker shape (the `i`-th
//! of [`colour::curve_colour`], [`Dash::for_curve`], [`Marker::for_curve`]), so methods that
//! overlap stay apart in print and for colour-blind readers. A line with more than
//! [`SPARSE`] points is drawn without markers (a 2 000-sample history stays a line); sparse
//! lines and point sets are marked. References are grey, each with its own dash
//! ([`Dash::for_reference`]); a one-point reference and scattered reference data are grey
//! rings, and highlighted points (the Pareto front) are rings around the data they select. A
//! curve with nothing to draw on the figure's axes keeps its legend entry, which says so, and
//! so does a curve whose drawn points are exactly those of an earlier one (it hides that one
//! completely).
//!
//! Entry points: [`Figure`], [`Figure::chart`], [`Figure::render_svg`], [`Figure::render_png`].

use super::canvas::Canvas;
use super::chart::{
    AxisModel, Chart, Layout, LegendEntry, Plot, Sample, Shape, layout, render_png, render_svg,
};
use super::colour::{self, Dash, Marker, REFERENCE_GREY};
use super::ticks::data_range;
use super::{Axis, Curve, SPARSE, Style};
use crate::study::Series;
use plotters::prelude::*;
use std::path::Path;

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

/// How one curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Look {
    colour: RGBColor,
    width: f64,
    dash: Dash,
    line: bool,
    marker: Option<Marker>,
    radius: f64,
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

    /// The points of `c` that the axes can show.
    fn usable(&self, c: &Curve, chart: &Chart) -> Vec<(f64, f64)> {
        c.points
            .iter()
            .copied()
            .filter(|p| chart.x.usable(p.0) && chart.y.usable(p.1))
            .collect()
    }

    /// The label of the first earlier data curve with exactly the same drawn points as `c`
    /// (a later curve hides it completely, so the legend says so).
    fn identical_to(&self, c: &Curve, chart: &Chart) -> Option<&str> {
        let data = |d: &Curve| {
            !matches!(
                d.style,
                Style::Reference | Style::Highlight | Style::ReferencePoints | Style::NotPlotted
            )
        };
        if !data(c) {
            return None;
        }
        let mine = self.usable(c, chart);
        self.curves
            .iter()
            .take_while(|d| !std::ptr::eq(*d, c))
            .find(|d| data(d) && !d.label.is_empty() && self.usable(d, chart) == mine)
            .map(|d| d.label.as_str())
    }

    /// The look of every curve, in order.
    fn looks(&self, chart: &Chart) -> Vec<Look> {
        let (mut k, mut j) = (0, 0);
        self.curves
            .iter()
            .map(|c| {
                let n = self.usable(c, chart).len();
                match c.style {
                    Style::Reference => Look {
                        colour: REFERENCE_GREY,
                        width: 1.5,
                        dash: {
                            j += 1;
                            Dash::for_reference(j - 1)
                        },
                        line: n >= 2,
                        marker: (n == 1).then_some(Marker::Ring),
                        radius: 3.5,
                    },
                    Style::ReferencePoints => Look {
                        colour: REFERENCE_GREY,
                        width: 1.5,
                        dash: Dash::Solid,
                        line: false,
                        marker: Some(Marker::Ring),
                        radius: 3.0,
                    },
                    Style::Highlight => Look {
                        colour: REFERENCE_GREY,
                        width: 1.5,
                        dash: Dash::Solid,
                        line: false,
                        marker: Some(Marker::Ring),
                        // Wider than a data marker, so the ring surrounds it.
                        radius: 6.0,
                    },
                    style => {
                        // Curves with nothing to draw take no style, so the drawn ones differ.
                        let i = k;
                        k += usize::from(n > 0);
                        let line = style == Style::LinePoints && n >= 2;
                        let marked = style == Style::Points || n <= SPARSE;
                        Look {
                            colour: colour::curve_colour(i),
                            width: if n > SPARSE { 1.4 } else { 2.0 },
                            dash: Dash::for_curve(i),
                            line,
                            marker: marked.then_some(Marker::for_curve(i)),
                            radius: if n > 200 { 2.0 } else { 3.5 },
                        }
                    }
                }
            })
            .collect()
    }

    fn sample(look: &Look) -> Sample {
        match (look.line, look.marker) {
            (true, marker) => Sample::Line {
                colour: look.colour,
                width: look.width.max(1.5),
                dash: look.dash,
                marker,
            },
            (false, Some(marker)) => Sample::Marker {
                marker,
                colour: look.colour,
            },
            (false, None) => Sample::Patch(look.colour),
        }
    }

    /// The model of the figure as drawn: axes with their labelled ticks, legend entries.
    pub fn chart(&self) -> Chart {
        self.laid_out().0
    }

    /// Writes an SVG (800 × 560, taller when the legend goes below the plot).
    pub fn render_svg(&self, path: &Path) -> Result<(), String> {
        render_svg(self, path)
    }

    /// Writes a PNG (1200 × 840 and up: 1.5 pixels per SVG pixel).
    pub fn render_png(&self, path: &Path) -> Result<(), String> {
        render_png(self, path)
    }
}

impl Plot for Figure {
    fn plot_name(&self) -> &str {
        &self.name
    }

    fn laid_out(&self) -> (Chart, Layout) {
        let all = |f: fn(&(f64, f64)) -> f64| {
            self.curves
                .iter()
                .flat_map(move |c| c.points.iter().map(f))
                .collect::<Vec<f64>>()
        };
        let xr = data_range(all(|p| p.0).into_iter(), self.x.scale);
        let yr = data_range(all(|p| p.1).into_iter(), self.y.scale);
        let mut chart = Chart {
            title: self.title.clone(),
            x: AxisModel::numeric(&self.x, xr),
            y: AxisModel::numeric(&self.y, yr),
            legend: Vec::new(),
            colour_bar: None,
        };
        let looks = self.looks(&chart);
        for (c, look) in self.curves.iter().zip(&looks) {
            if c.label.is_empty() {
                continue;
            }
            let n = self.usable(c, &chart).len();
            chart.legend.push(if c.style == Style::NotPlotted {
                // [`Curve::not_plotted`]: the label already says why.
                LegendEntry {
                    label: c.label.clone(),
                    sample: None,
                }
            } else if n == 0 {
                LegendEntry {
                    label: format!(
                        "{} (not plotted: no {} values)",
                        c.label,
                        if self.x.scale == super::Scale::Log || self.y.scale == super::Scale::Log {
                            "positive finite"
                        } else {
                            "finite"
                        }
                    ),
                    sample: None,
                }
            } else {
                LegendEntry {
                    label: match self.identical_to(c, &chart) {
                        Some(first) => {
                            format!("{} (identical to {first}, drawn over it)", c.label)
                        }
                        None => c.label.clone(),
                    },
                    sample: Some(Self::sample(look)),
                }
            });
        }
        let mut occupied = Vec::new();
        for c in &self.curves {
            let pts = self.usable(c, &chart);
            let unit = |p: (f64, f64)| (chart.x.unit(p.0), chart.y.unit(p.1));
            for w in pts.windows(2) {
                let (a, b) = (unit(w[0]), unit(w[1]));
                for k in 0..8 {
                    let f = k as f64 / 8.0;
                    occupied.push((a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f));
                }
            }
            occupied.extend(pts.iter().map(|&p| unit(p)));
        }
        let l = layout(
            &mut chart,
            Shape::Fixed {
                width: 800.0,
                height: 560.0,
            },
            &occupied,
        );
        (chart, l)
    }

    fn draw_data<DB: DrawingBackend>(
        &self,
        c: &Canvas<DB>,
        chart: &Chart,
        l: &Layout,
    ) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        for (curve, look) in self.curves.iter().zip(self.looks(chart)) {
            let pts: Vec<(f64, f64)> = self
                .usable(curve, chart)
                .into_iter()
                .map(|p| l.at(chart, p))
                .collect();
            if look.line {
                c.polyline(&pts, look.colour, look.width, look.dash.pattern())?;
            }
            if let Some(m) = look.marker {
                for &p in &pts {
                    c.marker(m, p, look.radius, look.colour)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::plot::ticks::Tick;

    fn labelled(a: &AxisModel) -> Vec<String> {
        a.ticks
            .major
            .iter()
            .map(|t: &Tick| t.label.clone())
            .collect()
    }

    #[test]
    fn narrow_log_axes_have_labels_and_the_pareto_front_is_rings() {
        // The summary's accuracy-versus-cost figure: error within half a decade, two points on
        // the Pareto front, and a one-point reference.
        let mut f = Figure::new(
            "cost",
            "error against particle-steps",
            Axis::log("particle-steps", "1"),
            Axis::log("RMS relative error", "1"),
        );
        f.push(Curve::line("SPH", vec![(2.6e5, 0.0249), (1.7e6, 0.0634)]));
        f.push(Curve::line("eSPH", vec![(5.1e5, 0.0253), (2.9e6, 0.0633)]));
        f.push(Curve::highlight(
            "Pareto front",
            vec![(2.6e5, 0.0249), (5.1e5, 0.0253)],
        ));
        f.push(Curve::reference("target", vec![(1e6, 0.03)]));
        let chart = f.chart();
        assert!(chart.defects().is_empty(), "{:?}", chart.defects());
        assert!(labelled(&chart.y).len() >= 3, "{:?}", labelled(&chart.y));
        assert_eq!(chart.legend.len(), 4);
        for k in [2, 3] {
            assert_eq!(
                chart.legend[k].sample,
                Some(Sample::Marker {
                    marker: Marker::Ring,
                    colour: REFERENCE_GREY
                })
            );
        }
        // The two methods differ in colour, dash and marker.
        let (
            Some(Sample::Line {
                colour: c0,
                dash: d0,
                marker: m0,
                ..
            }),
            Some(Sample::Line {
                colour: c1,
                dash: d1,
                marker: m1,
                ..
            }),
        ) = (&chart.legend[0].sample, &chart.legend[1].sample)
        else {
            panic!("line samples expected: {:?}", chart.legend);
        };
        assert!(c0 != c1 && d0 != d1 && m0 != m1);
    }

    /// Cases without a value are a legend entry that names them, draw nothing, take no
    /// style from the data curves and leave the figure without defects.
    #[test]
    fn cases_without_a_value_are_named_in_the_legend_only() {
        let mut f = Figure::new("e", "error", Axis::log("dx", "1"), Axis::log("error", "1"));
        f.push(Curve::line("sph", vec![(0.1, 0.02), (0.05, 0.01)]));
        let cases: Vec<String> = (1..=5).map(|k| format!("run {k}")).collect();
        f.push(Curve::not_plotted("unstable", &cases));
        f.push(Curve::line("esph", vec![(0.1, 0.03), (0.05, 0.02)]));
        let chart = f.chart();
        assert!(chart.defects().is_empty(), "{:?}", chart.defects());
        assert_eq!(
            chart.legend[1].label,
            "unstable, not plotted: run 1, run 2, run 3 (+ 2 more)"
        );
        assert_eq!(chart.legend[1].sample, None);
        assert_ne!(chart.legend[0].sample, chart.legend[2].sample);
    }

    /// A curve that exactly covers an earlier one says so in the legend; a near-copy does not.
    #[test]
    fn an_identical_curve_names_the_one_it_hides() {
        let mut f = Figure::new(
            "p",
            "profile",
            Axis::linear("y", "m"),
            Axis::linear("p", "Pa"),
        );
        let pts = vec![(0.0, 1.0), (1.0, 2.0), (2.0, 2.5)];
        f.push(Curve::points("sph", pts.clone()));
        f.push(Curve::points("esph gain 1", pts.clone()));
        f.push(Curve::points(
            "esph gain 100",
            vec![(0.0, 1.0), (1.0, 2.0), (2.0, 2.6)],
        ));
        f.push(Curve::reference("exact", pts));
        let labels: Vec<String> = f.chart().legend.into_iter().map(|e| e.label).collect();
        assert_eq!(
            labels,
            [
                "sph",
                "esph gain 1 (identical to sph, drawn over it)",
                "esph gain 100",
                "exact"
            ]
        );
    }

    #[test]
    fn dense_lines_have_no_markers_and_empty_curves_say_so() {
        let mut f = Figure::new("lift", "lift", Axis::linear("t", "s"), Axis::log("C", "1"));
        f.push(Curve::line(
            "dense",
            (0..2000)
                .map(|i| (i as f64, 1.0 + (i as f64).sin().abs()))
                .collect(),
        ));
        f.push(Curve::line("negative", vec![(0.0, -1.0), (1.0, -2.0)]));
        let chart = f.chart();
        assert!(matches!(
            chart.legend[0].sample,
            Some(Sample::Line { marker: None, .. })
        ));
        assert!(chart.legend[1].label.contains("not plotted"));
        assert!(chart.defects().is_empty(), "{:?}", chart.defects());
        let dir = std::env::temp_dir().join(format!("esph_figure_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        f.render_svg(&dir.join("f.svg")).unwrap();
        f.render_png(&dir.join("f.png")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_figure_with_defects_is_refused() {
        let f = Figure::new("x", "", Axis::linear("t", "s"), Axis::linear("y", "1"));
        let err = f
            .render_svg(&std::env::temp_dir().join("esph_never_written.svg"))
            .unwrap_err();
        assert!(err.contains("no title"), "{err}");
        let mut chart =
            Figure::new("x", "t", Axis::linear("t", "s"), Axis::linear("y", "1")).chart();
        chart.y.ticks.major.truncate(1);
        chart.legend.push(LegendEntry {
            label: "ghost".into(),
            sample: None,
        });
        let d = chart.defects();
        assert!(d.iter().any(|s| s.contains("y axis")) && d.iter().any(|s| s.contains("ghost")));
    }
}
