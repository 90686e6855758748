//! Field pictures: a flow seen in physical coordinates, at equal scale on both axes — particles
//! or grid cells coloured by a value with its colour bar, plus bodies, zones and lines in
//! grey or colour with a legend entry each. Used for the particle snapshots, the cylinder's
//! vorticity and the reconstructed surfaces.
//!
//! Written as `<name>.svg` and `<name>.png` (pictures are per-case files, not figures with a
//! series CSV: the particle data of a run is what its VTK series carries).
//!
//! Entry points: [`FieldPicture`], [`Layer`], [`FieldPicture::render_svg`],
//! [`FieldPicture::render_png`], [`FieldPicture::chart`].

use super::canvas::Canvas;
use super::chart::{
    AxisModel, Chart, ColourBar, Layout, LegendEntry, Plot, Sample, Shape, layout, render_png,
    render_svg,
};
use super::colour::{ColourMap, Dash};
use super::{Axis, Scale};
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

const BODY_GREY: RGBColor = RGBColor(130, 130, 130);
/// Grid cells without a value.
const NO_VALUE: RGBColor = RGBColor(215, 215, 215);

/// plotters' colour, serialised as its three channels (a picture is part of a case's output,
/// which the case cache stores).
#[derive(Serialize, Deserialize)]
#[serde(remote = "RGBColor")]
struct Rgb(u8, u8, u8);

/// One layer of a picture, drawn in order. Numbers serialise exactly ([`crate::exact`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Layer {
    /// Cells of a regular grid coloured by value; cell `(i, j)` covers
    /// `[x₀ + i·Δx, x₀ + (i+1)·Δx] × [y₀ + j·Δy, y₀ + (j+1)·Δy]` and has value
    /// `values[j·nx + i]`; cells with a non-finite value are light grey (legend: no value).
    Grid {
        /// `(x₀, y₀)`.
        #[serde(with = "crate::exact")]
        origin: (f64, f64),
        /// `(Δx, Δy)`.
        #[serde(with = "crate::exact")]
        spacing: (f64, f64),
        /// `(nx, ny)`.
        n: (usize, usize),
        /// Row-major values.
        #[serde(with = "crate::exact")]
        values: Vec<f64>,
    },
    /// Particles of diameter `diameter` coloured by value.
    Particles {
        /// Positions.
        #[serde(with = "crate::exact")]
        points: Vec<(f64, f64)>,
        /// One value per particle.
        #[serde(with = "crate::exact")]
        values: Vec<f64>,
        /// Drawn diameter, in axis units.
        #[serde(with = "crate::exact")]
        diameter: f64,
    },
    /// Particles of one colour (walls, the particles under a contour).
    Solid {
        /// Legend label.
        label: String,
        /// Positions.
        #[serde(with = "crate::exact")]
        points: Vec<(f64, f64)>,
        /// Drawn diameter, in axis units.
        #[serde(with = "crate::exact")]
        diameter: f64,
        /// Colour.
        #[serde(with = "Rgb")]
        colour: RGBColor,
    },
    /// A filled grey disc (a body).
    Disc {
        /// Legend label.
        label: String,
        /// Centre.
        #[serde(with = "crate::exact")]
        centre: (f64, f64),
        /// Radius, axis units.
        #[serde(with = "crate::exact")]
        radius: f64,
    },
    /// The dashed outline of an axis-aligned rectangle (a zone such as a sponge).
    Zone {
        /// Legend label.
        label: String,
        /// Two opposite corners.
        #[serde(with = "crate::exact")]
        corners: ((f64, f64), (f64, f64)),
    },
    /// Polylines (contours), solid or dashed.
    Lines {
        /// Legend label.
        label: String,
        /// The polylines.
        #[serde(with = "crate::exact")]
        lines: Vec<Vec<(f64, f64)>>,
        /// Colour.
        #[serde(with = "Rgb")]
        colour: RGBColor,
        /// Dashed (references) or solid.
        dashed: bool,
    },
}

/// The value particles and grid cells are coloured by.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ColourScale {
    /// Quantity, e.g. `ω D/U`.
    pub label: String,
    /// Unit (`1` for dimensionless).
    pub unit: String,
    /// Values mapped to the ends of the colour map (outside: clamped, marked on the bar).
    #[serde(with = "crate::exact")]
    pub range: (f64, f64),
    /// The map.
    pub map: ColourMap,
}

/// A picture in physical coordinates: `<name>.svg` / `<name>.png`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FieldPicture {
    /// File stem (`[A-Za-z0-9_.-]+`).
    pub name: String,
    /// Title.
    pub title: String,
    /// Horizontal axis (linear; the unit is the length unit of the scene).
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// The colour-mapped value, when a layer has values.
    pub colour: Option<ColourScale>,
    /// Layers, drawn in order.
    pub layers: Vec<Layer>,
}

impl FieldPicture {
    /// A picture without layers; axes are linear with the given labels and length unit.
    pub fn new(name: impl Into<String>, title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            x: Axis {
                scale: Scale::Linear,
                ..x
            },
            y: Axis {
                scale: Scale::Linear,
                ..y
            },
            colour: None,
            layers: Vec::new(),
        }
    }

    /// Colours `Grid` and `Particles` layers by `label [unit]` over `range` with `map`.
    pub fn colour_by(mut self, label: &str, unit: &str, range: (f64, f64), map: ColourMap) -> Self {
        self.colour = Some(ColourScale {
            label: label.into(),
            unit: unit.into(),
            range,
            map,
        });
        self
    }

    /// Adds a layer.
    pub fn with(mut self, layer: Layer) -> Self {
        self.layers.push(layer);
        self
    }

    /// `<name>.svg`.
    pub fn svg_file(&self) -> String {
        format!("{}.svg", self.name)
    }

    /// `<name>.png`.
    pub fn png_file(&self) -> String {
        format!("{}.png", self.name)
    }

    /// The model of the picture as drawn.
    pub fn chart(&self) -> Chart {
        self.laid_out().0
    }

    /// Writes an SVG (800 pixels wide, height from the domain's aspect ratio).
    pub fn render_svg(&self, path: &Path) -> Result<(), String> {
        render_svg(self, path)
    }

    /// Writes a PNG (1.5 pixels per SVG pixel).
    pub fn render_png(&self, path: &Path) -> Result<(), String> {
        render_png(self, path)
    }

    /// The bounding box of every layer with a 2 % margin, `((x_lo, x_hi), (y_lo, y_hi))`.
    fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let mut b = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        let mut add = |(x, y): (f64, f64), r: f64| {
            if x.is_finite() && y.is_finite() {
                b.0 = (b.0.0.min(x - r), b.0.1.max(x + r));
                b.1 = (b.1.0.min(y - r), b.1.1.max(y + r));
            }
        };
        for l in &self.layers {
            match l {
                Layer::Grid {
                    origin, spacing, n, ..
                } => {
                    add(*origin, 0.0);
                    add(
                        (
                            origin.0 + n.0 as f64 * spacing.0,
                            origin.1 + n.1 as f64 * spacing.1,
                        ),
                        0.0,
                    );
                }
                Layer::Particles {
                    points, diameter, ..
                }
                | Layer::Solid {
                    points, diameter, ..
                } => points.iter().for_each(|&p| add(p, 0.5 * diameter)),
                Layer::Disc { centre, radius, .. } => add(*centre, *radius),
                Layer::Zone { corners, .. } => {
                    add(corners.0, 0.0);
                    add(corners.1, 0.0);
                }
                Layer::Lines { lines, .. } => lines.iter().flatten().for_each(|&p| add(p, 0.0)),
            }
        }
        let fix = |(lo, hi): (f64, f64)| {
            if !(lo.is_finite() && hi > lo) {
                (0.0, 1.0)
            } else {
                (lo, hi)
            }
        };
        let (x, y) = (fix(b.0), fix(b.1));
        // A margin of 2 % of the larger span keeps lines on the edge off the frame.
        let m = 0.02 * (x.1 - x.0).max(y.1 - y.0);
        ((x.0 - m, x.1 + m), (y.0 - m, y.1 + m))
    }

    fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.layers
            .iter()
            .flat_map(|l| match l {
                Layer::Grid { values, .. } | Layer::Particles { values, .. } => values.as_slice(),
                _ => &[],
            })
            .copied()
    }
}

impl Plot for FieldPicture {
    fn plot_name(&self) -> &str {
        &self.name
    }

    fn laid_out(&self) -> (Chart, Layout) {
        let (xr, yr) = self.extent();
        let colour_bar = self.colour.as_ref().map(|c| {
            ColourBar::new(
                format!("{} [{}]", c.label, c.unit),
                c.map,
                c.range,
                self.values(),
            )
        });
        let legend = self
            .layers
            .iter()
            .filter_map(|l| {
                let (label, sample) = match l {
                    Layer::Grid { .. } | Layer::Particles { .. } => return None,
                    Layer::Solid { label, colour, .. } => (label, Sample::Patch(*colour)),
                    Layer::Disc { label, .. } => (label, Sample::Patch(BODY_GREY)),
                    Layer::Zone { label, .. } => (label, Sample::Outline(RGBColor(60, 60, 60))),
                    Layer::Lines {
                        label,
                        colour,
                        dashed,
                        ..
                    } => (
                        label,
                        Sample::Line {
                            colour: *colour,
                            width: 1.6,
                            dash: if *dashed {
                                Dash::Reference
                            } else {
                                Dash::Solid
                            },
                            marker: None,
                        },
                    ),
                };
                (!label.is_empty()).then(|| LegendEntry {
                    label: label.clone(),
                    sample: Some(sample),
                })
            })
            .collect::<Vec<_>>();
        let mut legend = legend;
        let blank = self.layers.iter().any(|l| match l {
            Layer::Grid { values, n, .. } => {
                values.len() < n.0 * n.1 || values.iter().any(|v| !v.is_finite())
            }
            _ => false,
        });
        if blank {
            legend.push(LegendEntry {
                label: "no value".into(),
                sample: Some(Sample::Patch(NO_VALUE)),
            });
        }
        let mut chart = Chart {
            title: self.title.clone(),
            x: AxisModel::numeric(&self.x, xr),
            y: AxisModel::numeric(&self.y, yr),
            legend,
            colour_bar,
        };
        let l = layout(
            &mut chart,
            Shape::Aspect {
                width: 800.0,
                aspect: (yr.1 - yr.0) / (xr.1 - xr.0),
            },
            &[],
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
        let scale = l.plot.w() / (chart.x.hi - chart.x.lo);
        let colour = |v: f64| chart.colour_bar.as_ref().map(|b| b.colour(v));
        for layer in &self.layers {
            match layer {
                Layer::Grid {
                    origin,
                    spacing,
                    n,
                    values,
                } => {
                    for j in 0..n.1 {
                        for i in 0..n.0 {
                            let v = values.get(j * n.0 + i).copied().unwrap_or(f64::NAN);
                            let fill = if v.is_finite() {
                                colour(v).unwrap_or(NO_VALUE)
                            } else {
                                NO_VALUE
                            };
                            let a = l.at(
                                chart,
                                (
                                    origin.0 + i as f64 * spacing.0,
                                    origin.1 + (j + 1) as f64 * spacing.1,
                                ),
                            );
                            let b = l.at(
                                chart,
                                (
                                    origin.0 + (i + 1) as f64 * spacing.0,
                                    origin.1 + j as f64 * spacing.1,
                                ),
                            );
                            c.rect(a, (b.0 + 0.5, b.1 + 0.5), Some(fill), None)?;
                        }
                    }
                }
                Layer::Particles {
                    points,
                    values,
                    diameter,
                } => {
                    let r = (0.5 * diameter * scale).max(0.7);
                    for (p, v) in points.iter().zip(values) {
                        if let Some(fill) = colour(*v).filter(|_| v.is_finite()) {
                            c.circle(l.at(chart, *p), r, Some(fill), None)?;
                        }
                    }
                }
                Layer::Solid {
                    points,
                    diameter,
                    colour,
                    ..
                } => {
                    let r = (0.5 * diameter * scale).max(0.7);
                    for p in points {
                        c.circle(l.at(chart, *p), r, Some(*colour), None)?;
                    }
                }
                Layer::Disc { centre, radius, .. } => {
                    c.circle(l.at(chart, *centre), radius * scale, Some(BODY_GREY), None)?;
                }
                Layer::Zone { corners, .. } => {
                    let (a, b) = (l.at(chart, corners.0), l.at(chart, corners.1));
                    c.polyline(
                        &[a, (b.0, a.1), b, (a.0, b.1), a],
                        RGBColor(60, 60, 60),
                        1.2,
                        Dash::Reference.pattern(),
                    )?;
                }
                Layer::Lines {
                    lines,
                    colour,
                    dashed,
                    ..
                } => {
                    for line in lines {
                        let pts: Vec<(f64, f64)> = line.iter().map(|&p| l.at(chart, p)).collect();
                        let dash = if *dashed {
                            Dash::Reference.pattern()
                        } else {
                            &[]
                        };
                        c.polyline(&pts, *colour, 1.6, dash)?;
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vorticity_picture_has_axes_a_colour_bar_and_a_legend() {
        let n = (24, 20);
        let values = (0..n.1)
            .flat_map(|j| (0..n.0).map(move |i| ((i as f64) * 0.3).sin() * (j as f64 - 10.0) * 0.4))
            .collect();
        let pic = FieldPicture::new(
            "vorticity_test",
            "ω D/U at t = 40 D/U",
            Axis::linear("x", "D"),
            Axis::linear("y", "D"),
        )
        .colour_by("ω D/U", "1", (-3.0, 3.0), ColourMap::Diverging)
        .with(Layer::Grid {
            origin: (0.0, 0.0),
            spacing: (0.5, 0.5),
            n,
            values,
        })
        .with(Layer::Disc {
            label: "cylinder".into(),
            centre: (4.0, 5.0),
            radius: 0.5,
        })
        .with(Layer::Zone {
            label: "sponge".into(),
            corners: ((0.0, 0.0), (1.5, 10.0)),
        });
        let chart = pic.chart();
        assert!(chart.defects().is_empty(), "{:?}", chart.defects());
        assert_eq!((chart.x.lo, chart.x.hi, chart.y.hi), (-0.24, 12.24, 10.24));
        let bar = chart.colour_bar.as_ref().expect("colour bar");
        assert!(bar.extends.1, "values beyond +3 are marked on the bar");
        assert_eq!(chart.legend.len(), 2);
        let dir = std::env::temp_dir().join(format!("esph_field_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        pic.render_svg(&dir.join(pic.svg_file())).unwrap();
        pic.render_png(&dir.join(pic.png_file())).unwrap();
        let svg = std::fs::read_to_string(dir.join("vorticity_test.svg")).unwrap();
        assert!(svg.contains("sponge") && svg.contains("ω D/U [1]"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
