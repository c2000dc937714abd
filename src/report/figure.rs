//! Figures as plain data, drawn to SVG by one routine: a case says what to plot, never how.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use serde::Serialize;

/// One axis: label, unit and scale.
#[derive(Clone, Debug, Serialize)]
pub struct Axis {
    pub label: String,
    pub unit: String,
    pub log: bool,
}

impl Axis {
    pub fn linear(label: &str, unit: &str) -> Axis {
        Axis {
            label: label.into(),
            unit: unit.into(),
            log: false,
        }
    }

    pub fn log(label: &str, unit: &str) -> Axis {
        Axis {
            log: true,
            ..Axis::linear(label, unit)
        }
    }

    fn title(&self) -> String {
        if self.unit.is_empty() || self.unit == "1" {
            self.label.clone()
        } else {
            format!("{} ({})", self.label, self.unit)
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Style {
    /// Analytic curves.
    Line,
    /// A second analytic curve, or a bound.
    Dashed,
    /// Simulated samples.
    Markers,
}

/// One curve. `colour` indexes the palette, so a case keeps one colour per run across figures.
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub label: String,
    pub colour: usize,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
    /// Whether the curve gets its own legend entry (runs drawn twice get one).
    pub legend: bool,
}

/// A vertical marker line (a limiting angle, a threshold).
#[derive(Clone, Debug, Serialize)]
pub struct Marker {
    pub x: f64,
    pub label: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Figure {
    /// File stem, unique within its case.
    pub id: String,
    pub title: String,
    pub caption: String,
    pub x: Axis,
    pub y: Axis,
    pub curves: Vec<Curve>,
    pub markers: Vec<Marker>,
    /// Legend lines under the plot that are not curves (e.g. "markers: simulation").
    pub key: Vec<String>,
}

/// Colour-blind-safe palette (Okabe–Ito, then Tol's muted), black for index 99.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 94, 240),
    RGBColor(136, 34, 85),
    RGBColor(68, 170, 153),
    RGBColor(153, 153, 51),
];

pub const BLACK_INDEX: usize = 99;

pub fn colour(index: usize) -> RGBColor {
    if index == BLACK_INDEX {
        RGBColor(30, 30, 30)
    } else {
        PALETTE[index % PALETTE.len()]
    }
}

const WIDTH: u32 = 760;
const PLOT_HEIGHT: u32 = 430;
const LEGEND_ROW: u32 = 22;
const LEGEND_COLUMNS: usize = 3;
/// Width of one character of the legend's 14 px sans-serif, generously: a label wider than its
/// column would run into the next one.
const LEGEND_CHAR_PX: f64 = 7.5;

/// Legend columns: three, fewer where a label would not fit its column.
fn legend_columns(entries: &[(Option<(usize, Style)>, String)]) -> usize {
    let widest = entries
        .iter()
        .filter(|e| e.0.is_some())
        .map(|e| e.1.chars().count())
        .max()
        .unwrap_or(0) as f64
        * LEGEND_CHAR_PX;
    (1..=LEGEND_COLUMNS)
        .rev()
        .find(|&n| widest <= ((WIDTH - 100) / n as u32 - 32) as f64)
        .unwrap_or(1)
}
const FONT: &str = "sans-serif";

/// Axis bounds from the data, padded; positive-only for log axes.
fn bounds(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1e-16, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10().floor(), hi.log10().ceil());
        let b = if b <= a { a + 1.0 } else { b };
        (10f64.powf(a), 10f64.powf(b))
    } else {
        let span = if hi > lo {
            hi - lo
        } else {
            lo.abs().max(1e-300) * 0.1
        };
        let (lo, hi) = (lo - 0.05 * span, hi + 0.05 * span);
        // Keep zero on the axis when the data start at it.
        (
            if lo < 0.0 && lo > -0.06 * span && hi > 0.0 {
                0.0f64.min(lo)
            } else {
                lo
            },
            hi,
        )
    }
}

/// Legend entries: curves that ask for one, then the key lines.
fn legend_entries(fig: &Figure) -> Vec<(Option<(usize, Style)>, String)> {
    let mut out: Vec<(Option<(usize, Style)>, String)> = fig
        .curves
        .iter()
        .filter(|c| c.legend)
        .map(|c| (Some((c.colour, c.style)), c.label.clone()))
        .collect();
    out.extend(fig.key.iter().map(|k| (None, k.clone())));
    out
}

/// Draws a figure to a standalone SVG document.
pub fn draw(fig: &Figure) -> Result<String, String> {
    // A submitted series may have millions of samples: no page needs more points per curve than
    // a figure has pixels many times over.
    let thinned;
    let fig = if fig.curves.iter().any(|c| c.points.len() > MAX_POINTS) {
        let mut f = fig.clone();
        for c in f.curves.iter_mut() {
            c.points = subsample(std::mem::take(&mut c.points), MAX_POINTS);
        }
        thinned = f;
        &thinned
    } else {
        fig
    };
    let entries = legend_entries(fig);
    let swatches = entries.iter().filter(|e| e.0.is_some()).count();
    let rows = (swatches.div_ceil(legend_columns(&entries)) + (entries.len() - swatches)) as u32;
    let height = PLOT_HEIGHT + rows * LEGEND_ROW + if rows > 0 { 12 } else { 0 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, legend) = root.split_vertically(PLOT_HEIGHT);
        let xs = fig.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0));
        let ys = fig.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1));
        let xb = bounds(xs.chain(fig.markers.iter().map(|m| m.x)), fig.x.log);
        let yb = bounds(ys, fig.y.log);
        match (fig.x.log, fig.y.log) {
            (false, false) => chart(&plot, fig, xb.0..xb.1, yb.0..yb.1, yb),
            (false, true) => chart(&plot, fig, xb.0..xb.1, (yb.0..yb.1).log_scale(), yb),
            (true, false) => chart(&plot, fig, (xb.0..xb.1).log_scale(), yb.0..yb.1, yb),
            (true, true) => chart(&plot, fig, (xb.0..xb.1).log_scale(), (yb.0..yb.1).log_scale(), yb),
        }?;
        draw_legend(&legend, &entries)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn chart<X, Y>(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    fig: &Figure,
    x: X,
    y: Y,
    y_bounds: (f64, f64),
) -> Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .margin_top(14)
        .margin_right(22)
        .margin_left(8)
        .x_label_area_size(52)
        .y_label_area_size(86)
        .build_cartesian_2d(x, y)
        .map_err(err)?;
    let log_x = fig.x.log;
    let log_y = fig.y.log;
    chart
        .configure_mesh()
        .x_desc(fig.x.title())
        .y_desc(fig.y.title())
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| tick(*v, log_x))
        .y_label_formatter(&|v| tick(*v, log_y))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(236, 236, 236))
        .bold_line_style(RGBColor(214, 214, 214))
        .draw()
        .map_err(err)?;
    let grey = RGBColor(90, 90, 90);
    for (k, marker) in fig.markers.iter().enumerate() {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(marker.x, y_bounds.0), (marker.x, y_bounds.1)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(err)?;
        // Label beside the line's foot, one row per marker so neighbours never overlap.
        let (px, py) = chart.backend_coord(&(marker.x, y_bounds.0));
        let style = TextStyle::from((FONT, 13).into_font()).color(&grey);
        area.draw(&Text::new(
            marker.label.clone(),
            (px + 5, py - 22 - 17 * k as i32),
            style,
        ))
        .map_err(err)?;
    }
    for curve in &fig.curves {
        let c = colour(curve.colour);
        let points =
            curve.points.iter().copied().filter(|(x, y)| {
                x.is_finite() && y.is_finite() && (!log_x || *x > 0.0) && (!log_y || *y > 0.0)
            });
        match curve.style {
            Style::Line => {
                chart
                    .draw_series(LineSeries::new(points, c.stroke_width(2)))
                    .map_err(err)?;
            }
            Style::Dashed => {
                chart
                    .draw_series(DashedLineSeries::new(
                        points.collect::<Vec<_>>(),
                        8,
                        5,
                        c.stroke_width(2),
                    ))
                    .map_err(err)?;
            }
            Style::Markers => {
                chart
                    .draw_series(points.map(|p| Circle::new(p, 3, c.stroke_width(2))))
                    .map_err(err)?;
            }
        }
    }
    Ok(())
}

fn draw_legend(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    entries: &[(Option<(usize, Style)>, String)],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let columns = legend_columns(entries);
    let column = (WIDTH as i32 - 100) / columns as i32;
    // Curves fill the columns row by row; key lines (no swatch) follow, one full-width row each.
    let swatches = entries.iter().filter(|e| e.0.is_some()).count();
    let first_key_row = swatches.div_ceil(columns);
    let mut keys = 0;
    for (k, (swatch, label)) in entries.iter().enumerate() {
        let (col, row) = if swatch.is_some() {
            (k % columns, k / columns)
        } else {
            keys += 1;
            (0, first_key_row + keys - 1)
        };
        let x0 = 94 + column * col as i32;
        let y0 = 10 + LEGEND_ROW as i32 * row as i32;
        let mut text_x = x0;
        if let Some((c, style)) = swatch {
            let c = colour(*c);
            match style {
                Style::Markers => area
                    .draw(&Circle::new((x0 + 12, y0), 4, c.stroke_width(2)))
                    .map_err(err)?,
                Style::Line => area
                    .draw(&PathElement::new(
                        vec![(x0, y0), (x0 + 24, y0)],
                        c.stroke_width(2),
                    ))
                    .map_err(err)?,
                Style::Dashed => {
                    for seg in 0..3 {
                        let a = x0 + seg * 9;
                        area.draw(&PathElement::new(vec![(a, y0), (a + 5, y0)], c.stroke_width(2)))
                            .map_err(err)?;
                    }
                }
            }
            text_x += 32;
        }
        area.draw(&Text::new(
            label.clone(),
            (text_x, y0 - 7),
            (FONT, 14).into_font(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Points per curve beyond which a curve is thinned for drawing.
const MAX_POINTS: usize = 4000;

/// At most `count` points, evenly spread, first and last kept: enough markers to read a curve
/// by, few enough to see the line under them.
pub fn subsample(points: Vec<(f64, f64)>, count: usize) -> Vec<(f64, f64)> {
    if points.len() <= count || count < 2 {
        return points;
    }
    let step = (points.len() - 1) as f64 / (count - 1) as f64;
    (0..count)
        .map(|k| points[(k as f64 * step).round() as usize])
        .collect()
}

/// Tick labels: plain for moderate magnitudes, 1e-6 style for small or large ones and log axes.
pub fn tick(v: f64, log: bool) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if log {
        let e = a.log10().round();
        if (a.log10() - e).abs() < 1e-9 {
            return format!("1e{}", e as i32);
        }
        return format!("{v:.0e}");
    }
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_axis_text_and_legend() {
        let fig = Figure {
            id: "f".into(),
            title: "t".into(),
            caption: "c".into(),
            x: Axis::linear("time", "s"),
            y: Axis::log("relative error", "1"),
            curves: vec![Curve {
                label: "φ = 5°".into(),
                colour: 0,
                style: Style::Line,
                points: vec![(0.0, 0.0), (0.1, 1e-6), (0.2, 2e-6)],
                legend: true,
            }],
            markers: vec![],
            key: vec!["markers: simulation".into()],
        };
        let svg = draw(&fig).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("time (s)") && svg.contains("relative error"));
        assert!(svg.contains("φ = 5°") && svg.contains("markers: simulation"));
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.25, false), "0.25");
        assert_eq!(tick(1.5e-9, false), "1.5e-9");
        assert_eq!(tick(1e-6, true), "1e-6");
    }
}
