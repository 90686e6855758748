//! Colours: the line palette, dash patterns and marker shapes that tell curves apart, and the
//! colour maps of field pictures and heat maps.
//!
//! The palette is Okabe & Ito's colour-blind-safe set (Okabe & Ito 2008, "Color Universal
//! Design") without its yellow, which is unreadable as a line on white. The sequential map is
//! viridis (van der Walt & Smith 2015, matplotlib), sampled at nine stops and interpolated
//! linearly; the diverging map is ColorBrewer's RdBu (Brewer 2003) with white at zero.
//!
//! Entry points: [`ColourMap`], [`curve_colour`], [`Dash`], [`Marker`].

use plotters::style::RGBColor;

/// Line colours in the order curves receive them.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

/// The colour of references and guides.
pub const REFERENCE_GREY: RGBColor = RGBColor(90, 90, 90);

/// The colour of the `i`-th (0-based) non-reference curve.
pub fn curve_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// A dash pattern: lengths of drawn and skipped pieces, in design pixels (empty: solid).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dash {
    /// Solid.
    Solid,
    /// Long dashes.
    Dashed,
    /// Dash–dot.
    DashDot,
    /// Dots.
    Dotted,
    /// Short dashes of references and guides.
    Reference,
    /// Dots of a second reference.
    ReferenceDotted,
    /// Long dash–dot of a third reference.
    ReferenceDashDot,
}

impl Dash {
    /// The dash of the `i`-th non-reference curve: cycles with a period coprime to the
    /// palette's, so no two of the first 28 curves share colour and dash.
    pub fn for_curve(i: usize) -> Self {
        [Dash::Solid, Dash::Dashed, Dash::DashDot, Dash::Dotted][i % 4]
    }

    /// The dash of the `j`-th reference of a figure, so several guides stay apart.
    pub fn for_reference(j: usize) -> Self {
        [
            Dash::Reference,
            Dash::ReferenceDotted,
            Dash::ReferenceDashDot,
        ][j % 3]
    }

    /// The on/off lengths, in design pixels.
    pub fn pattern(self) -> &'static [f64] {
        match self {
            Dash::Solid => &[],
            Dash::Dashed => &[9.0, 4.0],
            Dash::DashDot => &[9.0, 3.0, 2.0, 3.0],
            Dash::Dotted => &[2.0, 3.0],
            Dash::Reference => &[6.0, 4.0],
            Dash::ReferenceDotted => &[1.5, 3.0],
            Dash::ReferenceDashDot => &[12.0, 3.0, 2.0, 3.0],
        }
    }
}

/// A point marker's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle, apex up.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Open circle (references, the Pareto front).
    Ring,
}

impl Marker {
    /// The marker of the `i`-th non-reference curve.
    pub fn for_curve(i: usize) -> Self {
        [
            Marker::Circle,
            Marker::Square,
            Marker::Triangle,
            Marker::Diamond,
        ][i % 4]
    }
}

/// A map from a value to a colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ColourMap {
    /// Viridis: dark blue (low) → green → yellow (high). For magnitudes.
    Sequential,
    /// RdBu: blue (negative) → white (0) → red (positive). For signed fields such as
    /// vorticity; the range should be symmetric.
    Diverging,
}

const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];

const RDBU: [(u8, u8, u8); 9] = [
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
];

impl ColourMap {
    /// The colour at `t ∈ [0, 1]` (clamped).
    pub fn at(self, t: f64) -> RGBColor {
        let stops = match self {
            ColourMap::Sequential => &VIRIDIS,
            ColourMap::Diverging => &RDBU,
        };
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let s = t * (stops.len() - 1) as f64;
        let k = (s.floor() as usize).min(stops.len() - 2);
        let f = s - k as f64;
        let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
        let (a, b) = (stops[k], stops[k + 1]);
        RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

/// Black or white, whichever reads better on `c` (relative luminance, ITU-R BT.709).
pub fn ink_on(c: RGBColor) -> RGBColor {
    let l = 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
    if l > 140.0 {
        RGBColor(0, 0, 0)
    } else {
        RGBColor(255, 255, 255)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_end_at_their_stops_and_curves_differ() {
        assert_eq!(ColourMap::Sequential.at(0.0), RGBColor(68, 1, 84));
        assert_eq!(ColourMap::Sequential.at(1.0), RGBColor(253, 231, 37));
        assert_eq!(ColourMap::Diverging.at(0.5), RGBColor(247, 247, 247));
        assert_eq!(ColourMap::Diverging.at(-3.0), RGBColor(33, 102, 172));
        let styles: std::collections::HashSet<_> = (0..28)
            .map(|i| (curve_colour(i), Dash::for_curve(i)))
            .collect();
        assert_eq!(styles.len(), 28);
    }
}
