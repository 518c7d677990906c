//! Line charts of study results, written as SVG or PNG with `plotters`.
//!
//! A [`Chart`] holds [`Series`] (lines with optional translucent bands, or
//! markers with error bars) and [`Reference`] curves from theory (dashed,
//! black or grey). [`write_svg`] and [`write_png`] draw it at 900x560 px
//! with axes, tick labels, axis labels, a title and a legend.
//!
//! All text is set in DejaVu Sans, embedded in the binary and registered
//! with `plotters` once, so charts render the same on a machine without
//! system fonts. Non-finite values (and values <= 0 on a logarithmic y
//! axis) are skipped: a line breaks there. Nothing here panics on odd
//! data; failures to write come back as errors naming the path.

use std::fs;
use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use ab_glyph::FontRef;
use anyhow::{Context, anyhow, bail};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::register_font;

use self::canvas::PngCanvas;

/// One plotted quantity: a line (with an optional band lo..hi around it, drawn translucent in the same colour) or markers with error bars.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, one per abscissa.
    pub y: Vec<f64>,
    /// Lower and upper edge of the spread (same length as x), or None.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
    /// How the series is drawn.
    pub style: Style,
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line; the band, if any, is a translucent area around it.
    Line,
    /// Points joined by a thin line, with vertical error bars from `band`.
    Markers,
}

/// A reference curve from theory, drawn dashed in a neutral colour (black/grey), with its label in the legend.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Legend text; an empty label leaves the curve out of the legend.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates, one per abscissa.
    pub y: Vec<f64>,
}

/// A line chart: series, reference curves, title and axis labels.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Axis labels including units, e.g. "time (s)".
    pub x_label: String,
    /// Label of the y axis, including units.
    pub y_label: String,
    /// Measured or simulated quantities, coloured from a 10-colour palette.
    pub series: Vec<Series>,
    /// Theory curves, dashed black/grey.
    pub references: Vec<Reference>,
    /// Logarithmic y axis (values <= 0 are skipped).
    pub log_y: bool,
}

/// Write the chart as SVG, 900x560 px.
///
/// Text is emitted as `<text>` in the "DejaVu Sans" family (the layout is
/// computed with the embedded copy of that font).
pub fn write_svg(chart: &Chart, path: &Path) -> anyhow::Result<()> {
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        render(&root, chart)
            .and_then(|()| root.present())
            .map_err(|e| {
                anyhow!(
                    "drawing chart {:?} for {}: {e}",
                    chart.title,
                    path.display()
                )
            })?;
    }
    fs::write(path, svg).with_context(|| format!("writing chart SVG {}", path.display()))
}

/// Write the chart as PNG (8-bit RGB), 900x560 px, whatever the file
/// extension.
pub fn write_png(chart: &Chart, path: &Path) -> anyhow::Result<()> {
    ensure_font()?;
    let font = FontRef::try_from_slice(FONT_BYTES)
        .map_err(|e| anyhow!("the embedded DejaVu Sans font could not be loaded: {e}"))?;
    let mut pixels = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let canvas = PngCanvas {
            inner: BitMapBackend::with_buffer(&mut pixels, (WIDTH, HEIGHT)),
            font,
        };
        let root = canvas.into_drawing_area();
        render(&root, chart)
            .and_then(|()| root.present())
            .map_err(|e| {
                anyhow!(
                    "drawing chart {:?} for {}: {e}",
                    chart.title,
                    path.display()
                )
            })?;
    }
    let file =
        fs::File::create(path).with_context(|| format!("creating chart PNG {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("writing chart PNG {}", path.display()))?;
    writer
        .write_image_data(&pixels)
        .and_then(|()| writer.finish())
        .with_context(|| format!("writing chart PNG {}", path.display()))
}

const WIDTH: u32 = 900;
const HEIGHT: u32 = 560;

/// Family name under which the embedded font is registered.
const FONT: &str = "DejaVu Sans";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

const TITLE_SIZE: u32 = 22;
const AXIS_LABEL_SIZE: u32 = 17;
const TICK_LABEL_SIZE: u32 = 14;
const LEGEND_SIZE: u32 = 15;
/// Width of the legend glyph column and the legend's inner margin (the
/// `plotters` defaults), needed to predict the legend box.
const LEGEND_GLYPH: i32 = 30;
const LEGEND_MARGIN: i32 = 10;

/// Matplotlib's tab10, with its grey swapped for a dark indigo so that no
/// series looks like a reference curve.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x39, 0x3b, 0x79),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];
const REFERENCE_COLOURS: [RGBColor; 2] = [RGBColor(0, 0, 0), RGBColor(0x70, 0x70, 0x70)];
/// (dash, gap) in pixels; combined with the two colours, six references
/// look different.
const REFERENCE_DASHES: [(u32, u32); 3] = [(9, 5), (3, 3), (14, 4)];

/// Register the embedded font, once per process. It is also registered as
/// "sans-serif", the family `plotters` falls back to for unstyled text.
fn ensure_font() -> anyhow::Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
            && register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("the embedded DejaVu Sans font could not be loaded")
    }
}

/// Values beyond this magnitude are skipped like non-finite ones: the
/// span of the axis must stay finite for `plotters` to place ticks.
const MAX_ABS: f64 = 1e300;

/// Whether a coordinate can be drawn (`log_y` for ordinates on a log axis).
fn usable(v: f64, log_y: bool) -> bool {
    v.is_finite() && v.abs() <= MAX_ABS && (!log_y || v > 0.0)
}

/// The drawable (x, y) points of a curve in runs of consecutive usable
/// points; a line is broken wherever a point is unusable.
fn runs(x: &[f64], y: &[f64], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut run = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if usable(a, false) && usable(b, log_y) {
            run.push((a, b));
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out
}

/// Runs of (x, lo, hi) where the whole band is drawable.
fn band_runs(x: &[f64], lo: &[f64], hi: &[f64], log_y: bool) -> Vec<Vec<(f64, f64, f64)>> {
    let mut out = Vec::new();
    let mut run = Vec::new();
    for ((&a, &l), &h) in x.iter().zip(lo).zip(hi) {
        if usable(a, false) && usable(l, log_y) && usable(h, log_y) {
            run.push((a, l, h));
        } else if !run.is_empty() {
            out.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        out.push(run);
    }
    out
}

/// Everything the chart draws, already filtered.
struct Prepared {
    series: Vec<PreparedSeries>,
    references: Vec<Vec<Vec<(f64, f64)>>>,
}

struct PreparedSeries {
    runs: Vec<Vec<(f64, f64)>>,
    bands: Vec<Vec<(f64, f64, f64)>>,
    /// (x, y, lo, hi) for error bars of a Markers series.
    bars: Vec<(f64, f64, f64, f64)>,
}

fn prepare(chart: &Chart) -> Prepared {
    let log_y = chart.log_y;
    let series = chart
        .series
        .iter()
        .map(|s| {
            let runs = runs(&s.x, &s.y, log_y);
            let (bands, bars) = match (&s.band, s.style) {
                (None, _) => (Vec::new(), Vec::new()),
                (Some((lo, hi)), Style::Line) => (band_runs(&s.x, lo, hi, log_y), Vec::new()),
                (Some((lo, hi)), Style::Markers) => {
                    let bars =
                        s.x.iter()
                            .zip(&s.y)
                            .zip(lo.iter().zip(hi))
                            .filter(|&((&x, &y), (&l, &h))| {
                                usable(x, false)
                                    && usable(y, log_y)
                                    && usable(l, log_y)
                                    && usable(h, log_y)
                            })
                            .map(|((&x, &y), (&l, &h))| (x, y, l, h))
                            .collect();
                    (Vec::new(), bars)
                }
            };
            PreparedSeries { runs, bands, bars }
        })
        .collect();
    let references = chart
        .references
        .iter()
        .map(|r| runs(&r.x, &r.y, log_y))
        .collect();
    Prepared { series, references }
}

/// Smallest and largest of the values seen.
#[derive(Default)]
struct Extent(Option<(f64, f64)>);

impl Extent {
    fn add(&mut self, v: f64) {
        self.0 = Some(match self.0 {
            None => (v, v),
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
        });
    }
}

/// Pad `lo..hi` by 5% each side. A degenerate extent (one value, or a
/// span below 1e-12 of the magnitude, which `plotters` cannot label) gets
/// `±degenerate`, or ±10% of the value when that is not given and the
/// value is not 0, or ±1.
fn pad(lo: f64, hi: f64, degenerate: Option<f64>) -> (f64, f64) {
    let span = hi - lo;
    if span > 1e-12 * lo.abs().max(hi.abs()) {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        let d = degenerate.unwrap_or(if lo != 0.0 { 0.1 * lo.abs() } else { 1.0 });
        (lo - d, hi + d)
    }
}

/// Axis ranges from all drawable data, padded.
fn ranges(p: &Prepared, log_y: bool) -> (Range<f64>, Range<f64>) {
    let mut x = Extent::default();
    let mut y = Extent::default();
    for s in &p.series {
        for &(a, b) in s.runs.iter().flatten() {
            x.add(a);
            y.add(b);
        }
        for &(a, l, h) in s.bands.iter().flatten() {
            x.add(a);
            y.add(l);
            y.add(h);
        }
        for &(a, _, l, h) in &s.bars {
            x.add(a);
            y.add(l);
            y.add(h);
        }
    }
    for &(a, b) in p.references.iter().flatten().flatten() {
        x.add(a);
        y.add(b);
    }
    let (x0, x1) = x.0.unwrap_or((0.0, 1.0));
    let (x0, x1) = pad(x0, x1, None);
    let y_range = if log_y {
        let (lo, hi) = y.0.map_or((0.0, 1.0), |(lo, hi)| (lo.log10(), hi.log10()));
        let (lo, hi) = pad(lo, hi, Some(0.5));
        // A range inside one decade would get no tick at all: reach down to
        // the power of ten below.
        let lo = if hi.floor() < lo.ceil() {
            lo.floor()
        } else {
            lo
        };
        let lo = 10f64.powf(lo).max(f64::MIN_POSITIVE);
        let hi = 10f64.powf(hi).min(f64::MAX);
        lo..hi.max(lo * 10.0)
    } else {
        let (lo, hi) = y.0.unwrap_or((0.0, 1.0));
        let (lo, hi) = pad(lo, hi, None);
        lo..hi
    };
    (x0..x1, y_range)
}

/// Tick labels on a logarithmic axis: plain decimals near 1, otherwise
/// short scientific notation ("2e-5", "1.5e7").
fn format_log_tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() {
        return format!("{v}");
    }
    if (1e-3..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        return s.to_string();
    }
    let s = format!("{v:.2e}");
    match s.split_once('e') {
        Some((mantissa, exp)) => {
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            format!("{mantissa}e{exp}")
        }
        None => s,
    }
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, chart: &Chart) -> DrawResult<(), DB> {
    root.fill(&WHITE)?;
    let prepared = prepare(chart);
    let (x, y) = ranges(&prepared, chart.log_y);
    if chart.log_y {
        draw_chart(
            root,
            chart,
            &prepared,
            x,
            y.log_scale(),
            Some(&format_log_tick),
        )
    } else {
        draw_chart(root, chart, &prepared, x, y, None)
    }
}

fn draw_chart<DB, Y>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart,
    p: &Prepared,
    x: Range<f64>,
    y: Y,
    y_format: Option<&dyn Fn(&f64) -> String>,
) -> DrawResult<(), DB>
where
    DB: DrawingBackend,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, (FONT, TITLE_SIZE))
        .margin(18)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d(x, y)?;

    {
        let mut mesh = ctx.configure_mesh();
        mesh.x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .label_style((FONT, TICK_LABEL_SIZE))
            .axis_desc_style((FONT, AXIS_LABEL_SIZE))
            .x_labels(10)
            .y_labels(8)
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(BLACK.mix(0.04))
            .axis_style(BLACK.mix(0.8));
        if let Some(f) = y_format {
            mesh.y_label_formatter(f);
        }
        mesh.draw()?;
    }

    // Bands first, so that no line is drawn under another series' band.
    for (i, s) in p.series.iter().enumerate() {
        let fill = PALETTE[i % PALETTE.len()].mix(0.2).filled();
        for band in s.bands.iter().filter(|b| b.len() >= 2) {
            let outline: Vec<(f64, f64)> = band
                .iter()
                .map(|&(x, _, hi)| (x, hi))
                .chain(band.iter().rev().map(|&(x, lo, _)| (x, lo)))
                .collect();
            ctx.draw_series(std::iter::once(Polygon::new(outline, fill)))?;
        }
    }

    for (i, (s, spec)) in p.series.iter().zip(&chart.series).enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        match spec.style {
            Style::Line => {
                for run in &s.runs {
                    if run.len() == 1 {
                        ctx.draw_series(run.iter().map(|&q| Circle::new(q, 2, colour.filled())))?;
                    } else {
                        ctx.draw_series(LineSeries::new(
                            run.iter().copied(),
                            colour.stroke_width(2),
                        ))?;
                    }
                }
            }
            Style::Markers => {
                for run in s.runs.iter().filter(|r| r.len() >= 2) {
                    ctx.draw_series(LineSeries::new(run.iter().copied(), colour.stroke_width(1)))?;
                }
                ctx.draw_series(s.bars.iter().map(|&(x, y, lo, hi)| {
                    ErrorBar::new_vertical(x, lo, y, hi, colour.stroke_width(1), 8)
                }))?;
                ctx.draw_series(
                    s.runs
                        .iter()
                        .flatten()
                        .map(|&q| Circle::new(q, 3, colour.filled())),
                )?;
            }
        }
    }

    // References on top: a theory curve stays visible where data follow it.
    for (j, r) in p.references.iter().enumerate() {
        let (dash, gap) = REFERENCE_DASHES[j % REFERENCE_DASHES.len()];
        let style = REFERENCE_COLOURS[j % REFERENCE_COLOURS.len()].stroke_width(2);
        for run in r {
            ctx.draw_series(DashedLineSeries::new(run.iter().copied(), dash, gap, style))?;
        }
    }

    // Legend entries, in chart order: series, then references.
    let mut labels: Vec<&str> = Vec::new();
    for (i, spec) in chart.series.iter().enumerate() {
        if spec.label.is_empty() {
            continue;
        }
        labels.push(&spec.label);
        let colour = PALETTE[i % PALETTE.len()];
        let banded = spec.band.is_some();
        let anno = ctx.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?;
        anno.label(spec.label.as_str());
        match spec.style {
            Style::Line => {
                anno.legend(move |(x, y)| {
                    let band_alpha = if banded { 0.2 } else { 0.0 };
                    EmptyElement::at((x, y))
                        + Rectangle::new([(0, -6), (22, 6)], colour.mix(band_alpha).filled())
                        + PathElement::new(vec![(0, 0), (22, 0)], colour.stroke_width(2))
                });
            }
            Style::Markers => {
                anno.legend(move |(x, y)| {
                    let bar_alpha = if banded { 1.0 } else { 0.0 };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (22, 0)], colour.stroke_width(1))
                        + PathElement::new(vec![(11, -6), (11, 6)], colour.mix(bar_alpha))
                        + Circle::new((11, 0), 3, colour.filled())
                });
            }
        }
    }
    for (j, spec) in chart.references.iter().enumerate() {
        if spec.label.is_empty() {
            continue;
        }
        labels.push(&spec.label);
        let (dash, gap) = REFERENCE_DASHES[j % REFERENCE_DASHES.len()];
        let style = REFERENCE_COLOURS[j % REFERENCE_COLOURS.len()].stroke_width(2);
        ctx.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(spec.label.as_str())
            .legend(move |(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + 24, y)], dash, gap, style)
            });
    }

    if !labels.is_empty() {
        let position = legend_position(&ctx, p, &labels);
        ctx.configure_series_labels()
            .position(position)
            .label_font((FONT, LEGEND_SIZE))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.35))
            .draw()?;
    }
    Ok(())
}

/// The corner of the plotting area where the legend covers the fewest
/// drawn points (upper right on a tie).
fn legend_position<DB, Y>(
    ctx: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, Y>>,
    p: &Prepared,
    labels: &[&str],
) -> SeriesLabelPosition
where
    DB: DrawingBackend,
    Y: Ranged<ValueType = f64>,
{
    // Predict the legend box as plotters lays it out.
    let font: TextStyle = (FONT, LEGEND_SIZE).into_font().into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &font);
    for &l in labels {
        text.push_line(l);
    }
    let (tw, th) = text
        .estimate_dimension()
        .unwrap_or((200, 20 * labels.len() as i32));
    let (w, h) = (
        tw + LEGEND_GLYPH + 2 * LEGEND_MARGIN,
        th + 2 * LEGEND_MARGIN,
    );

    let area = ctx.plotting_area();
    let (ox, oy) = area.get_base_pixel();
    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as i32, ah as i32);
    let candidates = [
        (SeriesLabelPosition::UpperRight, aw - w - 5, 5),
        (SeriesLabelPosition::UpperLeft, 5, 5),
        (SeriesLabelPosition::LowerRight, aw - w - 5, ah - h - 5),
        (SeriesLabelPosition::LowerLeft, 5, ah - h - 5),
    ];
    let mut hits = [0usize; 4];
    let mut count = |curve: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut prev: Option<(i32, i32)> = None;
        for q in curve {
            let (px, py) = ctx.backend_coord(&q);
            let (px, py) = (px - ox, py - oy);
            // Sample the segment from the previous point every ~4 px.
            let (sx, sy) = prev.unwrap_or((px, py));
            let steps = ((px - sx).abs().max((py - sy).abs()) / 4).clamp(1, 256);
            for k in 1..=steps {
                let cx = sx + (px - sx) * k / steps;
                let cy = sy + (py - sy) * k / steps;
                for (hit, &(_, lx, ly)) in hits.iter_mut().zip(&candidates) {
                    if cx >= lx && cx <= lx + w && cy >= ly && cy <= ly + h {
                        *hit += 1;
                    }
                }
            }
            prev = Some((px, py));
        }
    };
    for s in &p.series {
        for run in &s.runs {
            count(&mut run.iter().copied());
        }
        for band in &s.bands {
            count(&mut band.iter().map(|&(x, lo, _)| (x, lo)));
            count(&mut band.iter().map(|&(x, _, hi)| (x, hi)));
        }
        for &(x, _, lo, hi) in &s.bars {
            count(&mut [(x, lo), (x, hi)].into_iter());
        }
    }
    for run in p.references.iter().flatten() {
        count(&mut run.iter().copied());
    }
    let best = (0..candidates.len()).min_by_key(|&k| hits[k]).unwrap_or(0);
    candidates[best].0.clone()
}

/// A bitmap backend with its own text setting.
mod canvas {
    use ab_glyph::{Font, FontRef, ScaleFont, point};
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    use plotters_backend::text_anchor::{HPos, VPos};
    use plotters_backend::{
        BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
    };

    /// The bitmap backend with text set here: the `plotters` ab_glyph renderer
    /// drops each glyph's left side bearing, which spaces letters unevenly.
    /// Layout (sizes, anchors, rotation) is unchanged, so PNG and SVG agree.
    pub(super) struct PngCanvas<'a> {
        pub(super) inner: BitMapBackend<'a>,
        pub(super) font: FontRef<'static>,
    }

    type CanvasResult<'a> =
        Result<(), DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

    impl<'a> DrawingBackend for PngCanvas<'a> {
        type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

        fn get_size(&self) -> (u32, u32) {
            self.inner.get_size()
        }

        fn ensure_prepared(&mut self) -> CanvasResult<'a> {
            self.inner.ensure_prepared()
        }

        fn present(&mut self) -> CanvasResult<'a> {
            self.inner.present()
        }

        fn draw_pixel(&mut self, at: BackendCoord, color: BackendColor) -> CanvasResult<'a> {
            self.inner.draw_pixel(at, color)
        }

        fn draw_line<S: BackendStyle>(
            &mut self,
            from: BackendCoord,
            to: BackendCoord,
            style: &S,
        ) -> CanvasResult<'a> {
            self.inner.draw_line(from, to, style)
        }

        fn draw_rect<S: BackendStyle>(
            &mut self,
            upper_left: BackendCoord,
            bottom_right: BackendCoord,
            style: &S,
            fill: bool,
        ) -> CanvasResult<'a> {
            self.inner.draw_rect(upper_left, bottom_right, style, fill)
        }

        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            path: I,
            style: &S,
        ) -> CanvasResult<'a> {
            self.inner.draw_path(path, style)
        }

        fn draw_circle<S: BackendStyle>(
            &mut self,
            center: BackendCoord,
            radius: u32,
            style: &S,
            fill: bool,
        ) -> CanvasResult<'a> {
            self.inner.draw_circle(center, radius, style, fill)
        }

        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            vert: I,
            style: &S,
        ) -> CanvasResult<'a> {
            self.inner.fill_polygon(vert, style)
        }

        fn blit_bitmap(
            &mut self,
            pos: BackendCoord,
            size: (u32, u32),
            src: &[u8],
        ) -> CanvasResult<'a> {
            self.inner.blit_bitmap(pos, size, src)
        }

        /// As the default `draw_text`, with glyphs placed at their pixel bounds.
        fn draw_text<TStyle: BackendTextStyle>(
            &mut self,
            text: &str,
            style: &TStyle,
            pos: BackendCoord,
        ) -> CanvasResult<'a> {
            let color = style.color();
            if color.alpha == 0.0 {
                return Ok(());
            }
            let ((min_x, min_y), (max_x, max_y)) = style
                .layout_box(text)
                .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
            let (width, height) = (max_x - min_x, max_y - min_y);
            let dx = match style.anchor().h_pos {
                HPos::Left => 0,
                HPos::Right => -width,
                HPos::Center => -width / 2,
            };
            let dy = match style.anchor().v_pos {
                VPos::Top => 0,
                VPos::Center => -height / 2,
                VPos::Bottom => -height,
            };
            let transform = style.transform();
            let (w, h) = self.inner.get_size();
            let size = style.size() as f32;
            let font = self.font.as_scaled(size);
            let inner = &mut self.inner;
            let mut result = Ok(());
            let mut pen = 0f32;
            let mut prev = None;
            for c in text.chars() {
                let id = font.glyph_id(c);
                if let Some(p) = prev {
                    pen += font.kern(p, id);
                }
                prev = Some(id);
                if let Some(outline) =
                    font.outline_glyph(id.with_scale_and_position(size, point(pen, 0.0)))
                {
                    let bounds = outline.px_bounds();
                    // Same baseline as plotters: half the size below the top.
                    let (gx, gy) = (bounds.min.x as i32, (size / 2.0 + bounds.min.y) as i32);
                    outline.draw(|x, y, coverage| {
                        if result.is_err() || coverage <= 0.0 {
                            return;
                        }
                        let (x, y) = transform
                            .transform(gx + x as i32 + dx - min_x, gy + y as i32 + dy - min_y);
                        let (x, y) = (pos.0 + x, pos.1 + y);
                        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                            let alpha = color.alpha * f64::from(coverage.min(1.0));
                            result = inner.draw_pixel(
                                (x, y),
                                BackendColor {
                                    alpha,
                                    rgb: color.rgb,
                                },
                            );
                        }
                    });
                }
                pen += font.h_advance(id);
            }
            result
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1).max(1) as f64)
            .collect()
    }

    fn band_chart() -> Chart {
        let x = linspace(0.0, 10.0, 200);
        let decay =
            |k: f64| -> Vec<f64> { x.iter().map(|t| (-k * t).exp() * (3.0 * t).cos()).collect() };
        let spread = |y: &[f64], s: f64| -> (Vec<f64>, Vec<f64>) {
            (
                y.iter().map(|v| v - s).collect(),
                y.iter().map(|v| v + s).collect(),
            )
        };
        let y1 = decay(0.3);
        let y2 = decay(0.6);
        Chart {
            title: "Damped oscillation & friends".into(),
            x_label: "time (s)".into(),
            y_label: "displacement (m)".into(),
            series: vec![
                Series {
                    label: "stiff cloth".into(),
                    x: x.clone(),
                    band: Some(spread(&y1, 0.08)),
                    y: y1,
                    style: Style::Line,
                },
                Series {
                    label: "soft cloth".into(),
                    x: x.clone(),
                    band: Some(spread(&y2, 0.05)),
                    y: y2,
                    style: Style::Line,
                },
            ],
            references: vec![Reference {
                label: "envelope exp(-0.3 t)".into(),
                x: x.clone(),
                y: x.iter().map(|t| (-0.3 * t).exp()).collect(),
            }],
            log_y: false,
        }
    }

    fn markers_chart() -> Chart {
        let x: Vec<f64> = (1..=8).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|n| 2.0 / n).collect();
        let lo = y.iter().map(|v| v * 0.85).collect();
        let hi = y.iter().map(|v| v * 1.15).collect();
        Chart {
            title: "Error vs resolution".into(),
            x_label: "grid size n".into(),
            y_label: "error (m)".into(),
            series: vec![Series {
                label: "measured".into(),
                x: x.clone(),
                y,
                band: Some((lo, hi)),
                style: Style::Markers,
            }],
            references: vec![Reference {
                label: "2/n".into(),
                x: linspace(1.0, 8.0, 50),
                y: linspace(1.0, 8.0, 50).iter().map(|n| 2.0 / n).collect(),
            }],
            log_y: false,
        }
    }

    fn log_chart() -> Chart {
        let x = linspace(0.0, 5.0, 100);
        Chart {
            title: "Energy decay".into(),
            x_label: "time (s)".into(),
            y_label: "kinetic energy (J)".into(),
            series: vec![Series {
                label: "energy".into(),
                x: x.clone(),
                // includes a zero and a negative value, which are skipped
                y: x.iter()
                    .map(|t| {
                        if *t > 2.5 && *t < 2.6 {
                            0.0
                        } else {
                            10.0 * (-2.0 * t).exp()
                        }
                    })
                    .collect(),
                band: None,
                style: Style::Line,
            }],
            references: vec![Reference {
                label: "10 exp(-2t)".into(),
                x: x.clone(),
                y: x.iter()
                    .map(|t| 10.0 * (-2.0 * t).exp() - if *t > 4.9 { 1.0 } else { 0.0 })
                    .collect(),
            }],
            log_y: true,
        }
    }

    /// Parse the SVG and check the expected strings are text in it.
    fn check_svg(path: &Path, expected: &[&str]) {
        let text = fs::read_to_string(path).expect("svg readable");
        let doc = roxmltree::Document::parse(&text).expect("svg is XML");
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        let texts: Vec<String> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .map(|n| {
                let t: String = n
                    .descendants()
                    .filter(|d| d.is_text())
                    .filter_map(|d| d.text())
                    .collect();
                t.trim().to_string()
            })
            .collect();
        for e in expected {
            assert!(
                texts.iter().any(|t| t == e),
                "missing text {e:?} in {texts:?}"
            );
        }
        assert!(text.contains("DejaVu Sans"));
    }

    fn check_png(path: &Path) {
        let bytes = fs::read(path).expect("png readable");
        assert!(bytes.starts_with(&[0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n']));
        assert!(
            bytes.len() > 10_000,
            "suspiciously small PNG: {} bytes",
            bytes.len()
        );
    }

    #[test]
    fn line_series_with_bands_and_reference() {
        let dir = tempfile::tempdir().expect("tempdir");
        let chart = band_chart();
        let svg = dir.path().join("bands.svg");
        write_svg(&chart, &svg).expect("svg written");
        check_svg(
            &svg,
            &[
                "Damped oscillation & friends",
                "time (s)",
                "displacement (m)",
                "stiff cloth",
                "soft cloth",
                "envelope exp(-0.3 t)",
            ],
        );
        let png = dir.path().join("bands.png");
        write_png(&chart, &png).expect("png written");
        check_png(&png);
    }

    #[test]
    fn markers_with_error_bars() {
        let dir = tempfile::tempdir().expect("tempdir");
        let chart = markers_chart();
        let svg = dir.path().join("markers.svg");
        write_svg(&chart, &svg).expect("svg written");
        check_svg(&svg, &["Error vs resolution", "measured", "2/n"]);
        // The extension does not decide the format.
        let png = dir.path().join("markers.image");
        write_png(&chart, &png).expect("png written");
        check_png(&png);
    }

    #[test]
    fn log_axis() {
        let dir = tempfile::tempdir().expect("tempdir");
        let chart = log_chart();
        let svg = dir.path().join("log.svg");
        write_svg(&chart, &svg).expect("svg written");
        check_svg(&svg, &["Energy decay", "energy", "10 exp(-2t)", "1"]);
        let png = dir.path().join("log.png");
        write_png(&chart, &png).expect("png written");
        check_png(&png);
    }

    #[test]
    fn log_axis_within_one_decade_still_has_ticks() {
        let mut chart = log_chart();
        chart.series[0].y = vec![2.0, 3.0, 4.0];
        chart.series[0].x = vec![0.0, 1.0, 2.0];
        chart.references.clear();
        let (_, y) = ranges(&prepare(&chart), true);
        assert!(y.start <= 1.0 && y.end >= 4.0, "{y:?}");
    }

    #[test]
    fn odd_data_does_not_panic() {
        let dir = tempfile::tempdir().expect("tempdir");
        let nan = f64::NAN;
        let inf = f64::INFINITY;
        let odd = vec![
            Series {
                label: "empty".into(),
                x: vec![],
                y: vec![],
                band: None,
                style: Style::Line,
            },
            Series {
                label: "holes".into(),
                x: vec![0.0, 1.0, nan, 3.0, 4.0, 5.0],
                y: vec![1.0, nan, 2.0, inf, 3.0, -inf],
                band: Some((vec![0.5, 0.5, nan], vec![1.5])),
                style: Style::Line,
            },
            Series {
                label: "lonely".into(),
                x: vec![2.0],
                y: vec![2.0],
                band: Some((vec![nan], vec![3.0])),
                style: Style::Markers,
            },
            Series {
                label: String::new(),
                x: vec![1.0, 2.0],
                y: vec![nan; 2],
                band: None,
                style: Style::Markers,
            },
        ];
        let charts = [
            Chart {
                title: "odd".into(),
                x_label: String::new(),
                y_label: String::new(),
                series: odd.clone(),
                references: vec![Reference {
                    label: "nothing".into(),
                    x: vec![nan],
                    y: vec![1.0],
                }],
                log_y: false,
            },
            Chart {
                title: "odd log".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: odd,
                references: vec![],
                log_y: true,
            },
            Chart {
                title: String::new(),
                x_label: String::new(),
                y_label: String::new(),
                series: vec![],
                references: vec![],
                log_y: false,
            },
            Chart {
                title: "flat".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: vec![Series {
                    label: "c".into(),
                    x: vec![5.0; 3],
                    y: vec![0.0; 3],
                    band: None,
                    style: Style::Line,
                }],
                references: vec![],
                log_y: false,
            },
            Chart {
                title: "huge".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                series: vec![Series {
                    label: "h".into(),
                    x: vec![-1e300, 1e300, f64::MAX, 1.0],
                    y: vec![1e300, -1e300, 1.0, f64::MIN],
                    band: None,
                    style: Style::Line,
                }],
                references: vec![],
                log_y: true,
            },
        ];
        for (k, chart) in charts.iter().enumerate() {
            write_svg(chart, &dir.path().join(format!("{k}.svg"))).expect("svg written");
            write_png(chart, &dir.path().join(format!("{k}.png"))).expect("png written");
        }
    }

    #[test]
    fn ten_thousand_points_are_fast() {
        let dir = tempfile::tempdir().expect("tempdir");
        let x = linspace(0.0, 100.0, 10_000);
        let y: Vec<f64> = x.iter().map(|t| t.sin() + 0.01 * t).collect();
        let band = (
            y.iter().map(|v| v - 0.2).collect(),
            y.iter().map(|v| v + 0.2).collect(),
        );
        let chart = Chart {
            title: "many points".into(),
            x_label: "t (s)".into(),
            y_label: "y (m)".into(),
            series: vec![
                Series {
                    label: "line".into(),
                    x: x.clone(),
                    y: y.clone(),
                    band: Some(band.clone()),
                    style: Style::Line,
                },
                Series {
                    label: "markers".into(),
                    x: x.clone(),
                    y,
                    band: Some(band),
                    style: Style::Markers,
                },
            ],
            references: vec![Reference {
                label: "trend".into(),
                x: x.clone(),
                y: x.iter().map(|t| 0.01 * t).collect(),
            }],
            log_y: false,
        };
        let start = std::time::Instant::now();
        write_svg(&chart, &dir.path().join("big.svg")).expect("svg written");
        write_png(&chart, &dir.path().join("big.png")).expect("png written");
        let took = start.elapsed();
        assert!(took.as_secs_f64() < 10.0, "took {took:?}");
    }

    #[test]
    fn unwritable_path_is_an_error_naming_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("no/such/dir/chart.svg");
        let err = write_svg(&band_chart(), &path).expect_err("must fail");
        assert!(
            format!("{err:#}").contains("no/such/dir/chart.svg"),
            "{err:#}"
        );
        let path = dir.path().join("no/such/dir/chart.png");
        let err = write_png(&band_chart(), &path).expect_err("must fail");
        assert!(
            format!("{err:#}").contains("no/such/dir/chart.png"),
            "{err:#}"
        );
    }

    #[test]
    fn log_ticks_are_short() {
        assert_eq!(format_log_tick(&1.0), "1");
        assert_eq!(format_log_tick(&0.02), "0.02");
        assert_eq!(format_log_tick(&2e-5), "2e-5");
        assert_eq!(format_log_tick(&3.0000000000000004e-5), "3e-5");
        assert_eq!(format_log_tick(&1.5e7), "1.5e7");
    }

    /// Writes demo charts to /tmp/plot-demo for a look by eye.
    #[test]
    #[ignore = "writes to /tmp/plot-demo"]
    fn demo() {
        let dir = Path::new("/tmp/plot-demo");
        fs::create_dir_all(dir).expect("demo dir");
        let x = linspace(0.0, 10.0, 100);
        let palette = Chart {
            title: "Ten rising series".into(),
            x_label: "load (N)".into(),
            y_label: "stretch (mm)".into(),
            series: (0..10)
                .map(|k| Series {
                    label: format!("series {k}"),
                    x: x.clone(),
                    y: x.iter()
                        .map(|t| t * t * (1.0 + 0.1 * f64::from(k)))
                        .collect(),
                    band: None,
                    style: Style::Line,
                })
                .collect(),
            references: vec![],
            log_y: false,
        };
        for (name, chart) in [
            ("bands", band_chart()),
            ("markers", markers_chart()),
            ("log", log_chart()),
            ("palette", palette),
        ] {
            write_svg(&chart, &dir.join(format!("{name}.svg"))).expect("svg written");
            write_png(&chart, &dir.join(format!("{name}.png"))).expect("png written");
        }
    }
}
