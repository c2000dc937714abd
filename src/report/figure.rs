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
    /// Palette index; grey when `None`.
    pub colour: Option<usize>,
}

impl Marker {
    pub fn new(x: f64, label: impl Into<String>) -> Marker {
        Marker {
            x,
            label: label.into(),
            colour: None,
        }
    }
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

/// Colour-blind-safe palette (Okabe–Ito, then Tol's muted), black for index 99. Twelve, so that
/// the largest sweep (12 runs) needs no colour twice; beyond it lines change their dash pattern.
const PALETTE: [RGBColor; 12] = [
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
    RGBColor(51, 34, 136),
    RGBColor(110, 110, 110),
];

pub const BLACK_INDEX: usize = 99;

pub fn colour(index: usize) -> RGBColor {
    if index == BLACK_INDEX {
        RGBColor(30, 30, 30)
    } else {
        PALETTE[index % PALETTE.len()]
    }
}

/// Marker shapes, cycled with a period (7) prime to the palette's (12), so that two series never share
/// both colour and shape: coinciding samples still show as different symbols.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    Circle,
    Square,
    TriangleUp,
    Diamond,
    TriangleDown,
    Cross,
    Plus,
}

const SHAPES: [Shape; 7] = [
    Shape::Circle,
    Shape::Square,
    Shape::TriangleUp,
    Shape::Diamond,
    Shape::TriangleDown,
    Shape::Cross,
    Shape::Plus,
];

pub fn shape(index: usize) -> Shape {
    if index == BLACK_INDEX {
        Shape::Circle
    } else {
        SHAPES[index % SHAPES.len()]
    }
}

/// Dash pattern (on, off in px) of a series' line: solid for the palette's first round, then
/// dotted, then dash-dot; `Style::Dashed` keeps its long dashes (a bound, a second theory).
pub fn dash(index: usize, style: Style) -> Option<(u32, u32)> {
    match style {
        Style::Markers => None,
        Style::Dashed => Some((8, 5)),
        Style::Line if index == BLACK_INDEX => None,
        Style::Line => [None, Some((2, 3)), Some((12, 3))][(index / PALETTE.len()) % 3],
    }
}

const WIDTH: u32 = 760;
const PLOT_HEIGHT: u32 = 430;
const LEGEND_ROW: u32 = 22;
/// Centre of the legend's first row below the plot: clear of a subscript in the axis title.
const LEGEND_TOP: i32 = 16;
const LEGEND_COLUMNS: usize = 3;
/// Width of one character of the legend's 14 px sans-serif, generously: a label wider than its
/// column would run into the next one.
const LEGEND_CHAR_PX: f64 = 7.5;

/// A legend swatch: the series' index and style, and whether its samples are drawn as markers
/// beside its line (a run drawn as analytic line and simulated markers shows both).
#[derive(Clone, Copy, Debug)]
struct Swatch {
    index: usize,
    style: Style,
    markers: bool,
}

type Entry = (Option<Swatch>, String);

/// Legend columns: three, fewer where a label would not fit its column.
fn legend_columns(entries: &[Entry]) -> usize {
    let widest = entries
        .iter()
        .filter(|e| e.0.is_some())
        .map(|e| visible_chars(&e.1))
        .max()
        .unwrap_or(0) as f64
        * LEGEND_CHAR_PX;
    (1..=LEGEND_COLUMNS)
        .rev()
        .find(|&n| widest <= ((WIDTH - 100) / n as u32 - 40) as f64)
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

/// Ticks of a log axis: every decade labelled (every second one beyond 18, more than the axis'
/// height holds), 2 and 5 within a decade or two; light lines at the other integers of each decade.
fn log_ticks((lo, hi): (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (Vec::new(), Vec::new());
    }
    let (a, b) = (lo.log10().round() as i32, hi.log10().round() as i32);
    let decades = b - a;
    let stride = if decades > 18 { 2 } else { 1 };
    let mut bold: Vec<f64> = (a..=b)
        .filter(|e| (e - a) % stride == 0)
        .map(|e| 10f64.powi(e))
        .collect();
    if decades <= 2 {
        bold.extend((a..b).flat_map(|e| [2.0, 5.0].map(|m| m * 10f64.powi(e))));
        bold.sort_by(f64::total_cmp);
    }
    let light = (a..b)
        .flat_map(|e| (1..10).map(move |m| m as f64 * 10f64.powi(e)))
        .collect();
    (bold, light)
}

/// Legend entries: curves that ask for one, then the key lines.
fn legend_entries(fig: &Figure) -> Vec<Entry> {
    let mut out: Vec<Entry> = fig
        .curves
        .iter()
        .filter(|c| c.legend)
        .map(|c| {
            let markers = c.style != Style::Markers
                && fig
                    .curves
                    .iter()
                    .any(|o| o.colour == c.colour && o.style == Style::Markers && !o.legend);
            (
                Some(Swatch {
                    index: c.colour,
                    style: c.style,
                    markers,
                }),
                c.label.clone(),
            )
        })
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
    let height = PLOT_HEIGHT + rows * LEGEND_ROW + if rows > 0 { LEGEND_TOP as u32 + 2 } else { 0 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, legend) = root.split_vertically(PLOT_HEIGHT);
        let xs = fig.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0));
        let ys = fig.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1));
        let xb = bounds(xs.chain(fig.markers.iter().map(|m| m.x)), fig.x.log);
        let yb = bounds(ys, fig.y.log);
        let lin = |b: (f64, f64)| b.0..b.1;
        let log = |b: (f64, f64)| {
            let (bold, light) = log_ticks(b);
            (b.0..b.1)
                .log_scale()
                .with_key_points(bold)
                .with_light_points(light)
        };
        match (fig.x.log, fig.y.log) {
            (false, false) => chart(&plot, fig, lin(xb), lin(yb), xb, yb),
            (false, true) => chart(&plot, fig, lin(xb), log(yb), xb, yb),
            (true, false) => chart(&plot, fig, log(xb), lin(yb), xb, yb),
            (true, true) => chart(&plot, fig, log(xb), log(yb), xb, yb),
        }?;
        draw_legend(&legend, &entries)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(typeset_scripts(&svg))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// One sample's symbol, centred on a pixel.
fn draw_symbol(area: &Area, (x, y): (i32, i32), shape: Shape, c: RGBColor) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let style = c.stroke_width(2);
    let path =
        |p: &[(i32, i32)]| PathElement::new(p.iter().map(|(a, b)| (x + a, y + b)).collect::<Vec<_>>(), style);
    match shape {
        // Larger than the square it may lie on, so that both show.
        Shape::Circle => area.draw(&Circle::new((x, y), 4, style)).map_err(err),
        Shape::Square => area
            .draw(&path(&[(-3, -3), (3, -3), (3, 3), (-3, 3), (-3, -3)]))
            .map_err(err),
        Shape::TriangleUp => area
            .draw(&path(&[(0, -4), (4, 3), (-4, 3), (0, -4)]))
            .map_err(err),
        Shape::Diamond => area
            .draw(&path(&[(0, -4), (4, 0), (0, 4), (-4, 0), (0, -4)]))
            .map_err(err),
        Shape::TriangleDown => area
            .draw(&path(&[(0, 4), (4, -3), (-4, -3), (0, 4)]))
            .map_err(err),
        Shape::Cross => {
            area.draw(&path(&[(-4, -4), (4, 4)])).map_err(err)?;
            area.draw(&path(&[(-4, 4), (4, -4)])).map_err(err)
        }
        Shape::Plus => {
            area.draw(&path(&[(-5, 0), (5, 0)])).map_err(err)?;
            area.draw(&path(&[(0, -5), (0, 5)])).map_err(err)
        }
    }
}

/// A polyline in pixels, solid or with a dash pattern that runs on across its vertices.
fn draw_polyline(
    area: &Area,
    points: &[(i32, i32)],
    dash: Option<(u32, u32)>,
    c: RGBColor,
    width: u32,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<_>| e.to_string();
    let style = c.stroke_width(width);
    let Some((on, off)) = dash else {
        return area.draw(&PathElement::new(points.to_vec(), style)).map_err(err);
    };
    let (on, period) = (on as f64, (on + off) as f64);
    // Position within the pattern carried from segment to segment.
    let mut phase = 0.0f64;
    let mut current: Vec<(i32, i32)> = Vec::new();
    for w in points.windows(2) {
        let (a, b) = ((w[0].0 as f64, w[0].1 as f64), (w[1].0 as f64, w[1].1 as f64));
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let at = |s: f64| {
            let f = if len > 0.0 { s / len } else { 0.0 };
            (
                (a.0 + f * (b.0 - a.0)).round() as i32,
                (a.1 + f * (b.1 - a.1)).round() as i32,
            )
        };
        let mut s = 0.0;
        while s < len {
            let in_dash = phase < on;
            let step = (if in_dash { on - phase } else { period - phase }).min(len - s);
            if in_dash {
                if current.is_empty() {
                    current.push(at(s));
                }
                current.push(at(s + step));
            } else if !current.is_empty() {
                area.draw(&PathElement::new(std::mem::take(&mut current), style))
                    .map_err(err)?;
            }
            s += step;
            phase = (phase + step) % period;
        }
    }
    if current.len() > 1 {
        area.draw(&PathElement::new(current, style)).map_err(err)?;
    }
    Ok(())
}

/// Whether the segment a–b passes through the rectangle (x0, y0, x1, y1).
fn crosses((a, b): Segment, (x0, y0, x1, y1): Rect) -> bool {
    let inside = |p: (f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
    if inside(a) || inside(b) {
        return true;
    }
    // Liang–Barsky: clip the segment's parameter range against each side.
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - x0), (dx, x1 - a.0), (-dy, a.1 - y0), (dy, y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    t0 <= t1
}

fn chart<X, Y>(
    area: &Area,
    fig: &Figure,
    x: X,
    y: Y,
    x_bounds: (f64, f64),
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
    let x_span = x_bounds.1 - x_bounds.0;
    let y_span = y_bounds.1 - y_bounds.0;
    chart
        .configure_mesh()
        .x_desc(fig.x.title())
        .y_desc(fig.y.title())
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&|v| tick_in(*v, log_x, x_span))
        .y_label_formatter(&|v| tick_in(*v, log_y, y_span))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(236, 236, 236))
        .bold_line_style(RGBColor(214, 214, 214))
        .draw()
        .map_err(err)?;
    // Every curve in pixels, for drawing and for keeping labels off it.
    let pixel_curves: Vec<(&Curve, Vec<(i32, i32)>)> = fig
        .curves
        .iter()
        .map(|curve| {
            let px = curve
                .points
                .iter()
                .copied()
                .filter(|(x, y)| {
                    x.is_finite() && y.is_finite() && (!log_x || *x > 0.0) && (!log_y || *y > 0.0)
                })
                .map(|p| chart.backend_coord(&p))
                .collect();
            (curve, px)
        })
        .collect();
    let grey = RGBColor(110, 110, 110);
    let (plot_x, plot_y) = chart.plotting_area().get_pixel_range();
    let feet: Vec<((i32, i32), (i32, i32))> = fig
        .markers
        .iter()
        .map(|m| {
            (
                chart.backend_coord(&(m.x, y_bounds.0)),
                chart.backend_coord(&(m.x, y_bounds.1)),
            )
        })
        .collect();
    let mut taken: Vec<Rect> = Vec::new();
    for (k, (marker, &(bottom, top))) in fig.markers.iter().zip(&feet).enumerate() {
        let c = marker.colour.map_or(grey, colour);
        draw_polyline(area, &[bottom, top], Some((6, 4)), c, 1)?;
        let others: Vec<Segment> = feet
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != k)
            .map(|(_, &(a, b))| ((a.0 as f64, a.1 as f64), (b.0 as f64, b.1 as f64)))
            .collect();
        let obstacles = Obstacles {
            curves: &pixel_curves,
            lines: &others,
            taken: &taken,
            plot: (&plot_x, &plot_y),
        };
        let mut style = TextStyle::from((FONT, 13).into_font()).color(&c);
        let (at, rect) = match clear_spot(&marker.label, bottom, &obstacles) {
            Some(spot) => spot,
            None => {
                let at = (bottom.0 + 5, bottom.1 - 22 - 17 * k as i32);
                let w = label_width(&marker.label);
                (
                    Spot::Level(at),
                    (at.0 as f64, at.1 as f64, at.0 as f64 + w, at.1 as f64 + 14.0),
                )
            }
        };
        taken.push(rect);
        let at = match at {
            Spot::Level(p) => p,
            Spot::Upright(p) => {
                style = style.transform(FontTransform::Rotate270);
                p
            }
        };
        area.draw(&Text::new(marker.label.clone(), at, style))
            .map_err(err)?;
    }
    for (curve, px) in &pixel_curves {
        let c = colour(curve.colour);
        match curve.style {
            Style::Line | Style::Dashed => draw_polyline(area, px, dash(curve.colour, curve.style), c, 2)?,
            Style::Markers => {
                for &p in px {
                    draw_symbol(area, p, shape(curve.colour), c)?;
                }
            }
        }
    }
    Ok(())
}

/// Characters of a label as drawn, without its script marks.
fn visible_chars(label: &str) -> usize {
    label
        .chars()
        .filter(|c| !matches!(c, '_' | '^' | '{' | '}'))
        .count()
}

/// Pixel width of a 13 px label, generously.
fn label_width(label: &str) -> f64 {
    visible_chars(label) as f64 * 6.5
}

/// (x0, y0, x1, y1) in pixels.
type Rect = (f64, f64, f64, f64);

/// A segment between two pixels.
type Segment = ((f64, f64), (f64, f64));

/// What a marker's label must keep clear of.
struct Obstacles<'a> {
    curves: &'a [(&'a Curve, Vec<(i32, i32)>)],
    /// The other markers' lines.
    lines: &'a [Segment],
    /// Labels already placed.
    taken: &'a [Rect],
    plot: (&'a std::ops::Range<i32>, &'a std::ops::Range<i32>),
}

impl Obstacles<'_> {
    fn clear(&self, rect: Rect) -> bool {
        let (px, py) = self.plot;
        if rect.0 < px.start as f64
            || rect.2 > px.end as f64
            || rect.1 < py.start as f64
            || rect.3 > py.end as f64
        {
            return false;
        }
        let overlaps = |r: &Rect| rect.0 < r.2 && r.0 < rect.2 && rect.1 < r.3 && r.1 < rect.3;
        if self.taken.iter().any(overlaps) || self.lines.iter().any(|&s| crosses(s, rect)) {
            return false;
        }
        !self.curves.iter().any(|(curve, pts)| {
            let f = |p: &(i32, i32)| (p.0 as f64, p.1 as f64);
            match curve.style {
                Style::Markers => pts.iter().any(|p| {
                    let (a, b) = f(p);
                    a > rect.0 - 5.0 && a < rect.2 + 5.0 && b > rect.1 - 5.0 && b < rect.3 + 5.0
                }),
                _ => pts.windows(2).any(|s| crosses((f(&s[0]), f(&s[1])), rect)),
            }
        })
    }
}

/// Where a label goes: its text's top-left corner, level, or its foot, reading upwards.
#[derive(Clone, Copy, Debug)]
enum Spot {
    Level((i32, i32)),
    Upright((i32, i32)),
}

/// A place for a marker's label beside its line's foot `(x, y)` that crosses no curve, no other
/// marker line or label: level in the lowest row that has one (right of the line, else left),
/// else upright along the line. `None` when the plot has no such place.
fn clear_spot(label: &str, (x, y): (i32, i32), obstacles: &Obstacles) -> Option<(Spot, Rect)> {
    let (w, h) = (label_width(label), 14.0);
    let (x, y) = (x as f64, y as f64);
    let top = obstacles.plot.1.start as f64;
    let mut row = y - 22.0;
    while row > top {
        for left in [x + 5.0, x - 5.0 - w] {
            let rect = (left - 2.0, row - 2.0, left + w + 2.0, row + h + 2.0);
            if obstacles.clear(rect) {
                return Some((Spot::Level((left as i32, row as i32)), rect));
            }
        }
        row -= 17.0;
    }
    let mut foot = y - 4.0;
    while foot - w > top {
        for left in [x + 3.0, x - 3.0 - h] {
            let rect = (left - 1.0, foot - w - 2.0, left + h + 1.0, foot + 2.0);
            if obstacles.clear(rect) {
                return Some((Spot::Upright((left as i32, foot as i32)), rect));
            }
        }
        foot -= 10.0;
    }
    None
}

fn draw_legend(area: &Area, entries: &[Entry]) -> Result<(), String> {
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
        let y0 = LEGEND_TOP + LEGEND_ROW as i32 * row as i32;
        let mut text_x = x0;
        if let Some(s) = swatch {
            let c = colour(s.index);
            if s.style != Style::Markers {
                draw_polyline(area, &[(x0, y0), (x0 + 30, y0)], dash(s.index, s.style), c, 2)?;
            }
            if s.style == Style::Markers || s.markers {
                draw_symbol(area, (x0 + 15, y0), shape(s.index), c)?;
            }
            text_x += 38;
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

/// About `count` points, evenly spread and shifted by `k/n` of their spacing: series `k` of `n`
/// drawn on each other then show their markers side by side instead of on top of each other.
pub fn stagger(points: &[(f64, f64)], count: usize, k: usize, n: usize) -> Vec<(f64, f64)> {
    if points.len() <= 1 || count < 2 {
        return points.to_vec();
    }
    let step = (points.len() - 1) as f64 / (count - 1) as f64;
    let shift = if n > 1 { (k % n) as f64 / n as f64 } else { 0.0 };
    let mut picks: Vec<usize> = (0..count)
        .map(|j| ((j as f64 + shift) * step).round() as usize)
        .filter(|&i| i < points.len())
        .collect();
    picks.dedup();
    picks.into_iter().map(|i| points[i]).collect()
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

/// A tick label on an axis spanning `span`: a tick within round-off of zero (the axis' key points
/// are sums of steps) is 0.
pub fn tick_in(v: f64, log: bool, span: f64) -> String {
    if !log && v.abs() <= 1e-9 * span.abs() {
        return "0".into();
    }
    tick(v, log)
}

/// Sub- and superscripts of a label, `ε_zz`, `b_{max}`, `p_0^(2/3)`, `s^-1`, split into (text,
/// script) pieces: the script is -1 below the line, +1 above it, 0 on it.
pub fn scripts(text: &str) -> Vec<(String, i8)> {
    split_scripts(text, usize::MAX)
}

/// `scripts`, taking a mark only after a base of at most `base` letters or digits (a symbol such
/// as `Δt_crit` in running text, not a name such as `peak_stress_ratio`).
fn split_scripts(text: &str, base: usize) -> Vec<(String, i8)> {
    let chars: Vec<char> = text.chars().collect();
    let mut out: Vec<(String, i8)> = vec![(String::new(), 0)];
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let level = match c {
            '_' => -1,
            '^' => 1,
            _ => 0,
        };
        // A script mark needs a base before it and a script after it.
        let run = chars[..i]
            .iter()
            .rev()
            .take_while(|d| d.is_alphanumeric())
            .count();
        let based = i > 0 && !chars[i - 1].is_whitespace() && run <= base;
        if level != 0 && based && i + 1 < chars.len() {
            let (body, next) = match chars[i + 1] {
                '{' | '(' => {
                    let close = if chars[i + 1] == '{' { '}' } else { ')' };
                    match chars[i + 2..].iter().position(|&d| d == close) {
                        Some(n) => (chars[i + 2..i + 2 + n].iter().collect::<String>(), i + 3 + n),
                        None => (String::new(), i),
                    }
                }
                _ => {
                    let sign = usize::from(matches!(chars[i + 1], '-' | '−'));
                    let n = chars[i + 1 + sign..]
                        .iter()
                        .take_while(|d| d.is_alphanumeric())
                        .count();
                    if n == 0 {
                        (String::new(), i)
                    } else {
                        (chars[i + 1..i + 1 + sign + n].iter().collect(), i + 1 + sign + n)
                    }
                }
            };
            if !body.is_empty() {
                out.push((body, level));
                out.push((String::new(), 0));
                i = next;
                continue;
            }
        }
        out.last_mut().expect("a piece").0.push(c);
        i += 1;
    }
    out.retain(|p| !p.0.is_empty());
    out
}

/// A caption as HTML: escaped, with the symbols' sub- and superscripts as `<sub>` and `<sup>`.
pub fn caption_html(caption: &str) -> String {
    split_scripts(&tera::escape_html(caption), 2)
        .into_iter()
        .map(|(piece, level)| match level {
            -1 => format!("<sub>{piece}</sub>"),
            1 => format!("<sup>{piece}</sup>"),
            _ => piece,
        })
        .collect()
}

/// The SVG's text with `_x`, `_{xy}`, `^x`, `^(..)` typeset as lowered or raised, smaller
/// `<tspan>`s (plotters writes labels verbatim). Shifts are `dy` in pixels, which every renderer
/// honours, and each piece undoes the previous one's.
fn typeset_scripts(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(open) = rest.find("<text") {
        let Some(gt) = rest[open..].find('>').map(|g| open + g + 1) else {
            break;
        };
        let Some(close) = rest[gt..].find("</text>").map(|c| gt + c) else {
            break;
        };
        out.push_str(&rest[..gt]);
        let tag = &rest[open..gt];
        let size = tag
            .split("font-size=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .and_then(|s| s.parse::<f64>().ok())
            .unwrap_or(11.0);
        let content = &rest[gt..close];
        let pieces = scripts(content.trim_end_matches('\n'));
        if pieces.iter().all(|p| p.1 == 0) {
            out.push_str(content);
        } else {
            let mut shift = 0.0;
            for (piece, level) in pieces {
                let target = match level {
                    -1 => 0.3 * size,
                    1 => -0.4 * size,
                    _ => 0.0,
                };
                let small = if level == 0 {
                    String::new()
                } else {
                    format!(" font-size=\"{:.2}\"", 0.72 * size)
                };
                // No dy where nothing moves: a tspan's dy would override the text's own.
                let dy = if target == shift {
                    String::new()
                } else {
                    format!(" dy=\"{:.2}\"", target - shift)
                };
                out.push_str(&format!("<tspan{dy}{small}>{piece}</tspan>"));
                shift = target;
            }
        }
        rest = &rest[close..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure(curves: Vec<Curve>) -> Figure {
        Figure {
            id: "f".into(),
            title: "t".into(),
            caption: "c".into(),
            x: Axis::linear("time", "s"),
            y: Axis::log("relative error", "1"),
            curves,
            markers: vec![],
            key: vec!["markers: simulation".into()],
        }
    }

    #[test]
    fn draws_axis_text_and_legend() {
        let fig = figure(vec![Curve {
            label: "φ = 5°".into(),
            colour: 0,
            style: Style::Line,
            points: vec![(0.0, 0.0), (0.1, 1e-6), (0.2, 2e-6)],
            legend: true,
        }]);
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

    #[test]
    fn staggered_markers_do_not_share_samples() {
        let points: Vec<(f64, f64)> = (0..201).map(|i| (i as f64, 0.0)).collect();
        let a = stagger(&points, 21, 0, 3);
        let b = stagger(&points, 21, 1, 3);
        assert!(a.len() >= 20 && b.len() >= 20);
        assert!(a.iter().all(|p| !b.contains(p)));
    }

    #[test]
    fn a_round_off_zero_tick_is_zero() {
        assert_eq!(tick_in(-2.585e-26, false, 1e-8), "0");
        assert_eq!(tick_in(2e-9, false, 1e-8), "2e-9");
        assert_eq!(tick_in(1e-20, true, 1.0), "1e-20");
    }

    #[test]
    fn log_axes_label_every_decade() {
        let (bold, _) = log_ticks((1e-16, 1e-2));
        for e in -16..=-2 {
            assert!(bold.iter().any(|b| (b.log10() - e as f64).abs() < 1e-9), "1e{e}");
        }
        // One decade gets its 2 and 5 too.
        assert_eq!(log_ticks((1e-16, 1e-15)).0.len(), 4);
    }

    #[test]
    fn scripts_are_split_off() {
        assert_eq!(
            scripts("ε_zz (1)"),
            vec![("ε".into(), 0), ("zz".into(), -1), (" (1)".into(), 0)]
        );
        assert_eq!(
            scripts("∝ p_0^(2/3)"),
            vec![("∝ p".into(), 0), ("0".into(), -1), ("2/3".into(), 1)]
        );
        assert_eq!(scripts("b_{max}(0.3)")[1], ("max".into(), -1));
        assert_eq!(scripts("s^-1")[1], ("-1".into(), 1));
        // No base, or nothing to script: left as written.
        assert_eq!(scripts("a _ b"), vec![("a _ b".into(), 0)]);
    }

    #[test]
    fn captions_typeset_symbols_not_names() {
        assert_eq!(
            caption_html("Δt_crit and p_0^(2/3), not peak_stress_ratio"),
            "Δt<sub>crit</sub> and p<sub>0</sub><sup>2&#x2F;3</sup>, not peak_stress_ratio"
        );
    }

    #[test]
    fn svg_text_has_typeset_scripts() {
        let mut fig = figure(vec![]);
        fig.x = Axis::linear("axial strain ε_zz", "1");
        let svg = draw(&fig).unwrap();
        assert!(!svg.contains("ε_zz"), "raw subscript left");
        assert!(svg.contains(">zz</tspan>"));
        roxmltree::Document::parse(&svg).unwrap();
    }

    #[test]
    fn series_differ_in_colour_or_shape_or_dash() {
        let styles: Vec<_> = (0..24)
            .map(|k| (colour(k), shape(k), dash(k, Style::Line)))
            .collect();
        for a in 0..styles.len() {
            for b in a + 1..styles.len() {
                let (x, y) = (&styles[a], &styles[b]);
                assert!(x.0 != y.0 || (x.1 != y.1 && x.2 != y.2), "{a} and {b}");
            }
        }
    }
}
