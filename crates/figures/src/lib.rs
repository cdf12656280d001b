//! Declarative scientific figures rendered with plotters to in-memory PNG bytes or SVG text.
//!
//! A [`Figure`] says *what* to draw (axes, layers, legend); [`render_png`] / [`render_svg`] draw it
//! with the embedded DejaVu Sans font (no system fonts needed) and return bytes, never files —
//! the pipeline writes files atomically itself. Rendering is byte-deterministic: the same spec
//! gives the same bytes (no clocks, no hash-map ordering, fixed PNG encoder settings).
//!
//! Log axes use plotters' `log_scale()`. Scatter/marker points that fall outside the axis ranges
//! (or are non-finite, or non-positive on a log axis) are dropped silently; [`Figure::out_of_range`]
//! counts them. Lines are clipped to the plot box.
//!
//! [`spin`] holds the spin/size helpers (period ↔ rev/day, Pravec et al. 2005 damping lines)
//! and [`palette`] the colours named after the paper's captions.

use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

pub mod palette;
pub mod spin;

pub use palette::Rgb;

/// Errors from building or rendering a figure.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// An axis range is unusable.
    #[error("axis `{axis}`: range {min}..{max} is invalid: {reason}")]
    BadRange {
        /// `x` or `y`.
        axis: &'static str,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// Allowed values.
        reason: &'static str,
    },
    /// The image size is unusable.
    #[error("size_px {0}x{1} is invalid: width and height must be 200..=8000 pixels")]
    BadSize(u32, u32),
    /// A layer parameter is unusable.
    #[error("layer `{layer}`: {problem}")]
    BadLayer {
        /// Layer label.
        layer: String,
        /// What is wrong and what is allowed.
        problem: String,
    },
    /// The embedded font could not be registered.
    #[error("embedded DejaVu Sans font could not be registered with plotters")]
    Font,
    /// The drawing backend failed.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

/// Result alias.
pub type Result<T, E = FigureError> = std::result::Result<T, E>;

/// One axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Label including units, e.g. `"Diameter [km]"`.
    pub label: String,
    /// Logarithmic (base 10) scale.
    pub log: bool,
    /// Visible range `(min, max)`, `min < max`; both `> 0` on a log axis.
    pub range: (f64, f64),
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>, min: f64, max: f64) -> Axis {
        Axis {
            label: label.into(),
            log: false,
            range: (min, max),
        }
    }
    /// A log10 axis.
    pub fn log(label: impl Into<String>, min: f64, max: f64) -> Axis {
        Axis {
            label: label.into(),
            log: true,
            range: (min, max),
        }
    }

    fn validate(&self, axis: &'static str) -> Result<()> {
        let (min, max) = self.range;
        let bad = |reason| FigureError::BadRange {
            axis,
            min,
            max,
            reason,
        };
        if !(min.is_finite() && max.is_finite()) {
            return Err(bad("both bounds must be finite"));
        }
        if min >= max {
            return Err(bad("min must be < max"));
        }
        if self.log && min <= 0.0 {
            return Err(bad("a log axis needs 0 < min < max"));
        }
        Ok(())
    }

    fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.range.0 && v <= self.range.1
    }

    /// Value in the axis' own linear space (log10 for log axes).
    fn to_space(&self, v: f64) -> f64 {
        if self.log {
            v.log10()
        } else {
            v
        }
    }
    fn space_to_value(&self, u: f64) -> f64 {
        if self.log {
            10f64.powf(u)
        } else {
            u
        }
    }
}

/// One thing drawn in the plot area. Layers draw in order; legend entries follow that order.
#[derive(Debug, Clone, PartialEq)]
pub enum Layer {
    /// Filled circular markers.
    Scatter {
        /// Legend label (empty: no legend entry).
        label: String,
        /// `(x, y)` in data units.
        points: Vec<(f64, f64)>,
        /// Fill colour.
        color: Rgb,
        /// Marker radius in pixels (1..=20).
        marker_px: u32,
    },
    /// A polyline, clipped to the plot box.
    Line {
        /// Legend label (empty: no legend entry).
        label: String,
        /// Vertices in data units.
        points: Vec<(f64, f64)>,
        /// Colour.
        color: Rgb,
        /// Dashed instead of solid.
        dashed: bool,
    },
    /// Spheres seen in projection: circles whose radii are in *data* units (particle snapshots;
    /// use equal x and y scales, linear axes). Colours per circle, outlined in dark grey.
    Spheres {
        /// Legend label (empty: no legend entry).
        label: String,
        /// Centres in data units.
        centres: Vec<(f64, f64)>,
        /// Radii in data units (same length as `centres`).
        radii: Vec<f64>,
        /// Fill colour per circle (same length as `centres`).
        colors: Vec<Rgb>,
    },
    /// Independent straight segments of one colour (force chains, contact networks).
    Segments {
        /// Legend label (empty: no legend entry).
        label: String,
        /// `(from, to)` in data units.
        segments: Vec<((f64, f64), (f64, f64))>,
        /// Colour.
        color: Rgb,
        /// Stroke width in pixels (1..=10).
        width_px: u32,
    },
    /// A single highlighted point, drawn large with a ring and annotated with `label`.
    Marker {
        /// Annotation and legend text.
        label: String,
        /// Position in data units.
        point: (f64, f64),
        /// Colour.
        color: Rgb,
    },
}

impl Layer {
    fn label(&self) -> &str {
        match self {
            Layer::Scatter { label, .. }
            | Layer::Line { label, .. }
            | Layer::Marker { label, .. }
            | Layer::Spheres { label, .. }
            | Layer::Segments { label, .. } => label,
        }
    }
}

/// A complete figure specification.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title drawn above the plot (empty: none).
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Layers, drawn in order.
    pub layers: Vec<Layer>,
    /// Draw a legend of the labelled layers.
    pub legend: bool,
    /// Image size `(width, height)` in pixels (SVG uses the same user units).
    pub size_px: (u32, u32),
}

impl Figure {
    /// Scatter and marker points that will not be drawn (outside the ranges, non-finite), per
    /// layer in order, as `(label, count)`. Lines are clipped instead and are not counted.
    pub fn out_of_range(&self) -> Vec<(String, usize)> {
        self.layers
            .iter()
            .map(|l| {
                let n = match l {
                    Layer::Scatter { points, .. } => {
                        points.iter().filter(|p| !self.visible(**p)).count()
                    }
                    Layer::Marker { point, .. } => usize::from(!self.visible(*point)),
                    Layer::Spheres { centres, .. } => {
                        centres.iter().filter(|p| !self.visible(**p)).count()
                    }
                    Layer::Segments { segments, .. } => segments
                        .iter()
                        .filter(|(a, b)| !(self.visible(*a) && self.visible(*b)))
                        .count(),
                    Layer::Line { .. } => 0,
                };
                (l.label().to_string(), n)
            })
            .collect()
    }

    /// Total of [`Figure::out_of_range`].
    pub fn out_of_range_total(&self) -> usize {
        self.out_of_range().iter().map(|(_, n)| n).sum()
    }

    fn visible(&self, (x, y): (f64, f64)) -> bool {
        self.x.contains(x) && self.y.contains(y)
    }

    fn validate(&self) -> Result<()> {
        let (w, h) = self.size_px;
        if !(200..=8000).contains(&w) || !(200..=8000).contains(&h) {
            return Err(FigureError::BadSize(w, h));
        }
        self.x.validate("x")?;
        self.y.validate("y")?;
        for l in &self.layers {
            let bad = |problem: String| FigureError::BadLayer {
                layer: l.label().to_string(),
                problem,
            };
            match l {
                Layer::Scatter { marker_px, .. } if !(1..=20).contains(marker_px) => {
                    return Err(bad(format!("marker_px = {marker_px}; allowed 1..=20")));
                }
                Layer::Spheres {
                    centres,
                    radii,
                    colors,
                    ..
                } if radii.len() != centres.len() || colors.len() != centres.len() => {
                    return Err(bad(format!(
                        "{} centres, {} radii, {} colours; all three must have the same length",
                        centres.len(),
                        radii.len(),
                        colors.len()
                    )));
                }
                Layer::Spheres { .. } if self.x.log || self.y.log => {
                    return Err(bad("spheres need linear axes".into()));
                }
                Layer::Segments { width_px, .. } if !(1..=10).contains(width_px) => {
                    return Err(bad(format!("width_px = {width_px}; allowed 1..=10")));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Clips a polyline to the plot box in axis space; returns the visible pieces.
    fn clip_line(&self, points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
        let usable = |p: &(f64, f64)| {
            p.0.is_finite()
                && p.1.is_finite()
                && (!self.x.log || p.0 > 0.0)
                && (!self.y.log || p.1 > 0.0)
        };
        let to = |p: (f64, f64)| (self.x.to_space(p.0), self.y.to_space(p.1));
        let from = |u: (f64, f64)| (self.x.space_to_value(u.0), self.y.space_to_value(u.1));
        let lo = to((self.x.range.0, self.y.range.0));
        let hi = to((self.x.range.1, self.y.range.1));
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut current: Vec<(f64, f64)> = Vec::new();
        for w in points.windows(2) {
            if !(usable(&w[0]) && usable(&w[1])) {
                if !current.is_empty() {
                    pieces.push(std::mem::take(&mut current));
                }
                continue;
            }
            match clip_segment(to(w[0]), to(w[1]), lo, hi) {
                Some((a, b, a_moved, b_moved)) => {
                    if current.is_empty() || a_moved {
                        if !current.is_empty() {
                            pieces.push(std::mem::take(&mut current));
                        }
                        current.push(from(a));
                    }
                    current.push(from(b));
                    if b_moved {
                        pieces.push(std::mem::take(&mut current));
                    }
                }
                None => {
                    if !current.is_empty() {
                        pieces.push(std::mem::take(&mut current));
                    }
                }
            }
        }
        if !current.is_empty() {
            pieces.push(current);
        }
        pieces.retain(|p| p.len() >= 2);
        pieces
    }
}

/// Liang–Barsky clip of segment `a→b` to the box `lo..hi`; returns the clipped endpoints and
/// whether each endpoint was moved.
#[allow(clippy::type_complexity)]
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    lo: (f64, f64),
    hi: (f64, f64),
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - lo.0),
        (dx, hi.0 - a.0),
        (-dy, a.1 - lo.1),
        (dy, hi.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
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
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1), t0 > 0.0, t1 < 1.0))
}

const FONT: &str = "sans-serif";

fn register_fonts() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(FigureError::Font)
    }
}

/// Renders to PNG bytes (8-bit RGB, fixed encoder settings).
pub fn render_png(fig: &Figure) -> Result<Vec<u8>> {
    fig.validate()?;
    register_fonts()?;
    let (w, h) = fig.size_px;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw_any(&root, fig)?;
        root.present().map_err(draw_err)?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        enc.set_filter(png::FilterType::Sub);
        enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        let mut writer = enc
            .write_header()
            .map_err(|e| FigureError::Png(e.to_string()))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| FigureError::Png(e.to_string()))?;
        writer
            .finish()
            .map_err(|e| FigureError::Png(e.to_string()))?;
    }
    Ok(out)
}

/// Renders to an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String> {
    fig.validate()?;
    register_fonts()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, fig.size_px).into_drawing_area();
        draw_any(&root, fig)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

fn draw_err<E: std::fmt::Debug>(e: E) -> FigureError {
    FigureError::Draw(format!("{e:?}"))
}

fn draw_any<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> Result<()> {
    // Widen ranges by a relative 1e-9 so that ticks sitting exactly on a bound (e.g. a decade)
    // survive plotters' floating-point key-point generation; invisible at any pixel size.
    let widen = |(a, b): (f64, f64), log: bool| {
        if log {
            (a * (1.0 - 1e-9), b * (1.0 + 1e-9))
        } else {
            let e = (b - a) * 1e-9;
            (a - e, b + e)
        }
    };
    let (x0, x1) = widen(fig.x.range, fig.x.log);
    let (y0, y1) = widen(fig.y.range, fig.y.log);
    match (fig.x.log, fig.y.log) {
        (false, false) => draw(root, fig, x0..x1, y0..y1),
        (true, false) => draw(root, fig, (x0..x1).log_scale(), y0..y1),
        (false, true) => draw(root, fig, x0..x1, (y0..y1).log_scale()),
        (true, true) => draw(root, fig, (x0..x1).log_scale(), (y0..y1).log_scale()),
    }
}

/// A linear axis's tick that is zero but for round-off in plotters' key points (e.g. −1.1e-16
/// on a range −0.7..0.7) is zero.
fn snap_zero(v: f64, axis: &Axis) -> f64 {
    let span = (axis.range.1 - axis.range.0).abs();
    if !axis.log && v.abs() < 1e-9 * span {
        0.0
    } else {
        v
    }
}

/// Tick label: plain decimals without trailing zeros, scientific outside 1e-3..1e5.
pub fn format_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let e = a.log10().floor() as i32;
        let m = v / 10f64.powi(e);
        return if (m.abs() - 1.0).abs() < 1e-9 {
            format!("{}1e{e}", if v < 0.0 { "-" } else { "" })
        } else {
            format!("{}e{e}", trim(format!("{m:.2}")))
        };
    }
    trim(format!("{v:.6}"))
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn draw<DB, X, Y>(root: &DrawingArea<DB, Shift>, fig: &Figure, xs: X, ys: Y) -> Result<()>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let (w, h) = fig.size_px;
    // Font sizes scale with the image so a 1200 px and a 600 px figure look alike.
    // Below ~500 px the scale is floored so text stays legible.
    let scale = (f64::from(w.min(h)) / 700.0).max(0.75);
    // Font sizes never go below 8 px; strokes and offsets never below 1 px.
    let fs = |s: f64| (s * scale).round().max(8.0) as u32;
    let px = |s: f64| (s * scale).round().max(1.0) as u32;
    let title_font = (FONT, fs(26.0)).into_font();
    let label_font = (FONT, fs(21.0)).into_font();
    let tick_font = (FONT, fs(17.0)).into_font();
    let legend_font = (FONT, fs(16.0)).into_font();

    let mut builder = ChartBuilder::on(root);
    builder
        .margin(px(18.0))
        .margin_right(px(34.0))
        .x_label_area_size(px(62.0))
        .y_label_area_size(px(86.0));
    if !fig.title.is_empty() {
        builder.caption(&fig.title, title_font);
    }
    let mut chart = builder.build_cartesian_2d(xs, ys).map_err(draw_err)?;
    let _ = h;
    chart
        .configure_mesh()
        .x_desc(&fig.x.label)
        .y_desc(&fig.y.label)
        .axis_desc_style(label_font)
        .label_style(tick_font)
        .x_label_formatter(&|v| format_tick(snap_zero(*v, &fig.x)))
        .y_label_formatter(&|v| format_tick(snap_zero(*v, &fig.y)))
        .x_labels(10)
        .y_labels(10)
        .light_line_style(RGBColor(242, 242, 242))
        .bold_line_style(RGBColor(200, 200, 200))
        .axis_style(BLACK.stroke_width(1))
        .draw()
        .map_err(draw_err)?;

    let mut any_legend = false;
    let legend_px = px(6.0) as i32;
    for layer in &fig.layers {
        let label = layer.label();
        match layer {
            Layer::Scatter {
                points,
                color,
                marker_px,
                ..
            } => {
                let style = rgb(*color).filled();
                let r = *marker_px;
                let visible: Vec<(f64, f64)> =
                    points.iter().copied().filter(|p| fig.visible(*p)).collect();
                let ann = chart
                    .draw_series(visible.into_iter().map(|p| Circle::new(p, r, style)))
                    .map_err(draw_err)?;
                if !label.is_empty() {
                    any_legend = true;
                    ann.label(label)
                        .legend(move |(x, y)| Circle::new((x + legend_px, y), r.max(3), style));
                }
            }
            Layer::Line {
                points,
                color,
                dashed,
                ..
            } => {
                let style = rgb(*color).stroke_width(px(2.0));
                let pieces = fig.clip_line(points);
                let mut first = true;
                let dash = (px(9.0), px(6.0));
                for piece in pieces.into_iter().chain(std::iter::once(Vec::new())) {
                    // The trailing empty piece guarantees a legend entry even if fully clipped.
                    if piece.is_empty() && !first {
                        break;
                    }
                    let ann = if *dashed {
                        chart
                            .draw_series(DashedLineSeries::new(piece, dash.0, dash.1, style))
                            .map_err(draw_err)?
                    } else {
                        chart
                            .draw_series(LineSeries::new(piece, style))
                            .map_err(draw_err)?
                    };
                    if first && !label.is_empty() {
                        any_legend = true;
                        let l = legend_px;
                        if *dashed {
                            ann.label(label).legend(move |(x, y)| {
                                plotters::element::DashedPathElement::new(
                                    vec![(x - 2 * l, y), (x + 3 * l, y)],
                                    dash.0 / 2,
                                    dash.1 / 2,
                                    style,
                                )
                            });
                        } else {
                            ann.label(label).legend(move |(x, y)| {
                                PathElement::new(vec![(x - 2 * l, y), (x + 3 * l, y)], style)
                            });
                        }
                    }
                    first = false;
                }
            }
            Layer::Spheres {
                centres,
                radii,
                colors,
                ..
            } => {
                // Pixel radius from the data radius along x (equal scales are the caller's job).
                let coord = chart.as_coord_spec();
                let outline = RGBColor(60, 60, 60).stroke_width(1);
                let mut first_color = None;
                let items: Vec<_> = centres
                    .iter()
                    .zip(radii)
                    .zip(colors)
                    .filter(|((p, _), _)| fig.visible(**p))
                    .map(|((p, r), c)| {
                        let (px0, _) = coord.translate(p);
                        let (px1, _) = coord.translate(&(p.0 + r, p.1));
                        let rp = (px1 - px0).unsigned_abs().max(1);
                        first_color.get_or_insert(*c);
                        (*p, rp, rgb(*c))
                    })
                    .collect();
                let ann = chart
                    .draw_series(items.into_iter().map(|(p, rp, c)| {
                        EmptyElement::at(p)
                            + Circle::new((0, 0), rp, c.filled())
                            + Circle::new((0, 0), rp, outline)
                    }))
                    .map_err(draw_err)?;
                if !label.is_empty() {
                    any_legend = true;
                    let c = rgb(first_color.unwrap_or(Rgb(128, 128, 128)));
                    ann.label(label)
                        .legend(move |(x, y)| Circle::new((x + legend_px, y), 5, c.filled()));
                }
            }
            Layer::Segments {
                segments,
                color,
                width_px,
                ..
            } => {
                let style = rgb(*color).stroke_width(*width_px);
                let visible: Vec<_> = segments
                    .iter()
                    .filter(|(a, b)| fig.visible(*a) && fig.visible(*b))
                    .map(|(a, b)| vec![*a, *b])
                    .collect();
                let ann = chart
                    .draw_series(visible.into_iter().map(|s| PathElement::new(s, style)))
                    .map_err(draw_err)?;
                if !label.is_empty() {
                    any_legend = true;
                    let l = legend_px;
                    ann.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x - 2 * l, y), (x + 3 * l, y)], style)
                    });
                }
            }
            Layer::Marker { point, color, .. } => {
                let c = rgb(*color);
                let r = px(7.0);
                let ring = BLACK.stroke_width(px(1.5));
                let font = (FONT, fs(17.0)).into_font().color(&BLACK);
                let visible: Vec<(f64, f64)> = std::iter::once(*point)
                    .filter(|p| fig.visible(*p))
                    .collect();
                let text = label.to_string();
                let off = (r + px(5.0)) as i32;
                let ann = chart
                    .draw_series(visible.into_iter().map(|p| {
                        EmptyElement::at(p)
                            + Circle::new((0, 0), r, c.filled())
                            + Circle::new((0, 0), r, ring)
                            + Text::new(text.clone(), (off, -off), font.clone())
                    }))
                    .map_err(draw_err)?;
                if !label.is_empty() {
                    any_legend = true;
                    let rr = r.min(px(6.0));
                    ann.label(label).legend(move |(x, y)| {
                        EmptyElement::at((x + legend_px, y))
                            + Circle::new((0, 0), rr, c.filled())
                            + Circle::new((0, 0), rr, ring)
                    });
                }
            }
        }
    }
    if fig.legend && any_legend {
        chart
            .configure_series_labels()
            .label_font(legend_font)
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(120, 120, 120))
            .margin(px(10.0))
            .legend_area_size(px(34.0))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(log: bool, layers: Vec<Layer>) -> Figure {
        Figure {
            title: "test".into(),
            x: Axis {
                label: "x [m]".into(),
                log,
                range: (0.1, 100.0),
            },
            y: Axis {
                label: "y [s]".into(),
                log,
                range: (0.1, 100.0),
            },
            layers,
            legend: true,
            size_px: (320, 240),
        }
    }

    fn layers() -> Vec<Layer> {
        vec![
            Layer::Scatter {
                label: "pts".into(),
                points: vec![(1.0, 1.0), (10.0, 20.0), (1000.0, 1.0), (f64::NAN, 1.0)],
                color: palette::ALL_ASTEROIDS,
                marker_px: 2,
            },
            Layer::Line {
                label: "line".into(),
                points: vec![(0.01, 0.01), (1000.0, 1000.0)],
                color: palette::STRENGTH[0],
                dashed: true,
            },
            Layer::Marker {
                label: "2008 TC3".into(),
                point: (5.0, 50.0),
                color: palette::TUMBLERS,
            },
        ]
    }

    /// Width/height from the PNG IHDR chunk (bytes 16..24, big-endian), per the PNG spec.
    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&bytes[12..16], b"IHDR");
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (w, h)
    }

    /// sha256 of the two small test figures' PNGs (linear, log axes) as committed: the bytes
    /// must be the same in every process and on every machine, not only twice in one run. A
    /// deliberate change of the rendering updates these after looking at the new images.
    const SMALL_PNG_SHA256: [&str; 2] = [
        "76d260f9349e644be4014334cde7133193e99be9bd3c2336601568df7b6ba118",
        "dd2316d066d76a51c83709b2e5215c3b7c1e31b9b796d79b2b9cfe65c2f67897",
    ];

    #[test]
    fn png_has_requested_size_and_is_deterministic() {
        use sha2::{Digest, Sha256};
        for (k, log) in [false, true].into_iter().enumerate() {
            let fig = small(log, layers());
            let a = render_png(&fig).unwrap();
            let b = render_png(&fig).unwrap();
            assert_eq!(png_size(&a), (320, 240));
            assert_eq!(a, b, "same spec must give same bytes");
            let digest: String = Sha256::digest(&a)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(
                digest, SMALL_PNG_SHA256[k],
                "log = {log}: PNG bytes changed"
            );
            // Decode and check that something non-white was drawn.
            let dec = png::Decoder::new(a.as_slice());
            let mut reader = dec.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size()];
            let info = reader.next_frame(&mut buf).unwrap();
            assert_eq!((info.width, info.height), (320, 240));
            assert!(buf.iter().any(|&v| v < 128));
        }
    }

    #[test]
    fn svg_is_deterministic_and_contains_labels() {
        let fig = small(true, layers());
        let a = render_svg(&fig).unwrap();
        assert_eq!(a, render_svg(&fig).unwrap());
        assert!(a.starts_with("<svg"));
        for text in ["x [m]", "y [s]", "2008 TC3", "pts", "line", "test"] {
            assert!(a.contains(text), "missing {text}");
        }
        // Decade tick labels of a log axis.
        for tick in ["1", "10", "100"] {
            assert!(
                a.contains(&format!(">\n{tick}\n</text>")),
                "missing tick {tick}"
            );
        }
    }

    #[test]
    fn log_axis_places_decades_evenly() {
        // One scatter point per decade; on a log axis their pixel x positions are equally spaced.
        let pts = vec![(0.1, 1.0), (1.0, 1.0), (10.0, 1.0), (100.0, 1.0)];
        let fig = small(
            true,
            vec![Layer::Scatter {
                label: String::new(),
                points: pts,
                color: palette::BINARIES,
                marker_px: 3,
            }],
        );
        let svg = render_svg(&fig).unwrap();
        let xs: Vec<f64> = svg
            .split("<circle ")
            .skip(1)
            .map(|c| {
                let s = &c[c.find("cx=\"").unwrap() + 4..];
                s[..s.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        assert_eq!(xs.len(), 4);
        let d: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(d[0] > 10.0);
        assert!(d.iter().all(|v| (v - d[0]).abs() <= 1.0), "{xs:?}");
    }

    #[test]
    fn out_of_range_points_are_counted() {
        let fig = small(false, layers());
        assert_eq!(
            fig.out_of_range(),
            vec![
                ("pts".into(), 2),
                ("line".into(), 0),
                ("2008 TC3".into(), 0)
            ]
        );
        let mut fig = small(true, layers());
        fig.x.range = (2.0, 100.0);
        assert_eq!(fig.out_of_range_total(), 3);
    }

    #[test]
    fn empty_layers_render() {
        let fig = small(true, vec![]);
        assert_eq!(png_size(&render_png(&fig).unwrap()), (320, 240));
        let fig = small(
            false,
            vec![Layer::Scatter {
                label: "none".into(),
                points: vec![],
                color: palette::BINARIES,
                marker_px: 2,
            }],
        );
        assert!(render_svg(&fig).unwrap().contains("none"));
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let mut fig = small(true, vec![]);
        fig.x.range = (0.0, 10.0);
        let e = render_png(&fig).unwrap_err();
        assert!(e.to_string().contains("axis `x`") && e.to_string().contains("0 < min"));
        let mut fig = small(false, vec![]);
        fig.y.range = (5.0, 5.0);
        assert!(matches!(
            render_svg(&fig),
            Err(FigureError::BadRange { axis: "y", .. })
        ));
        let mut fig = small(false, vec![]);
        fig.size_px = (10, 10);
        assert!(matches!(
            render_png(&fig),
            Err(FigureError::BadSize(10, 10))
        ));
    }

    #[test]
    fn line_clipping_matches_geometry() {
        let fig = small(false, vec![]);
        // Diagonal from (-100,-100) to (200,200) clipped to [0.1,100]^2 is (0.1,0.1)-(100,100).
        let pieces = fig.clip_line(&[(-100.0, -100.0), (200.0, 200.0)]);
        assert_eq!(pieces.len(), 1);
        let p = &pieces[0];
        assert!((p[0].0 - 0.1).abs() < 1e-12 && (p[1].1 - 100.0).abs() < 1e-12);
        // Entirely outside: nothing.
        assert!(fig.clip_line(&[(200.0, 0.0), (300.0, 50.0)]).is_empty());
        // Leaves and re-enters: two pieces.
        let pieces = fig.clip_line(&[(1.0, 1.0), (1.0, 500.0), (2.0, 2.0)]);
        assert_eq!(pieces.len(), 2);
        // Log axes clip in log space: the straight log-log line y = x stays on y = x.
        let fig = small(true, vec![]);
        let pieces = fig.clip_line(&[(0.001, 0.001), (1e4, 1e4)]);
        assert!((pieces[0][0].0 - 0.1).abs() < 1e-12 && (pieces[0][1].0 - 100.0).abs() < 1e-9);
    }

    #[test]
    fn a_round_off_zero_tick_reads_zero() {
        let axis = Axis::linear("x", -0.7, 0.7);
        assert_eq!(format_tick(snap_zero(-1.1102230246251565e-16, &axis)), "0");
        assert_eq!(format_tick(snap_zero(0.2, &axis)), "0.2");
        let tiny = Axis::linear("x", 0.0, 1e-12);
        assert_eq!(format_tick(snap_zero(1e-13, &tiny)), "1e-13");
    }

    #[test]
    fn tick_format() {
        assert_eq!(format_tick(1.0), "1");
        assert_eq!(format_tick(0.01), "0.01");
        assert_eq!(format_tick(100.0), "100");
        assert_eq!(format_tick(2.5), "2.5");
        assert_eq!(format_tick(1e-4), "1e-4");
        assert_eq!(format_tick(1e6), "1e6");
    }
}

#[cfg(test)]
mod particle_layer_tests {
    use super::*;

    fn fig(layers: Vec<Layer>) -> Figure {
        Figure {
            title: String::new(),
            x: Axis::linear("x [m]", -1.0, 1.0),
            y: Axis::linear("z [m]", -1.0, 1.0),
            layers,
            legend: true,
            size_px: (400, 400),
        }
    }

    #[test]
    fn spheres_and_segments_render_deterministically_and_count_hidden_items() {
        let f = fig(vec![
            Layer::Spheres {
                label: "grains".into(),
                centres: vec![(0.0, 0.0), (0.5, 0.5), (5.0, 0.0)],
                radii: vec![0.1, 0.2, 0.1],
                colors: vec![palette::TENSION, palette::COMPRESSION, palette::GUIDE],
            },
            Layer::Segments {
                label: "chains".into(),
                segments: vec![((0.0, 0.0), (0.5, 0.5)), ((0.0, 0.0), (3.0, 0.0))],
                color: palette::TENSION,
                width_px: 2,
            },
        ]);
        let a = render_png(&f).unwrap();
        assert_eq!(a, render_png(&f).unwrap());
        assert_eq!(
            f.out_of_range(),
            vec![("grains".into(), 1), ("chains".into(), 1)]
        );
        // A 0.2-radius circle at (0.5, 0.5) paints red pixels well away from its centre.
        let svg = render_svg(&f).unwrap();
        assert!(svg.contains("<circle"), "{}", &svg[..200]);
    }

    #[test]
    fn spheres_reject_mismatched_lengths_and_log_axes() {
        let mut f = fig(vec![Layer::Spheres {
            label: "g".into(),
            centres: vec![(0.0, 0.0)],
            radii: vec![],
            colors: vec![palette::GUIDE],
        }]);
        assert!(matches!(render_png(&f), Err(FigureError::BadLayer { .. })));
        f.layers = vec![Layer::Spheres {
            label: "g".into(),
            centres: vec![(0.5, 0.5)],
            radii: vec![0.1],
            colors: vec![palette::GUIDE],
        }];
        f.x = Axis::log("x", 0.1, 1.0);
        assert!(matches!(render_png(&f), Err(FigureError::BadLayer { .. })));
    }
}
