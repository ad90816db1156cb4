//! Small line/scatter charts as SVG, and as PNG through resvg (figures of `reproduce` and the
//! accuracy map of `bench accuracy`). Self-contained: no plotting library, no CDN, no fonts
//! beyond the system's (PNG text needs one; the Docker image installs DejaVu).
use std::fmt::Write as _;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Markers joined by a line.
    LineMarkers,
    /// A line only (time series).
    Line,
    /// Markers only.
    Markers,
}

/// One series of (x, y) points with optional symmetric error bars.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub name: String,
    /// Points (non-finite ones are skipped).
    pub points: Vec<(f64, f64)>,
    /// Error bar half-widths, one per point (empty: none).
    pub y_err: Vec<f64>,
    /// Drawing style.
    pub style: Style,
    /// Colour (default: the palette by position).
    pub colour: Option<&'static str>,
}

impl Series {
    /// A series without error bars.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Series { name: name.into(), points, y_err: Vec::new(), style, colour: None }
    }
}

/// A vertical marker line with a label (e.g. the Λ of a minimum).
#[derive(Debug, Clone)]
pub struct VLine {
    /// Position on the x axis.
    pub x: f64,
    /// Label.
    pub label: String,
    /// Index of the series whose colour it takes.
    pub series: usize,
}

/// A chart.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title (top).
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic axes.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
    /// Vertical marker lines.
    pub vlines: Vec<VLine>,
}

const W: f64 = 720.0;
const H: f64 = 450.0;
const LEFT: f64 = 78.0;
const RIGHT: f64 = 190.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 58.0;
/// Colour-blind-safe palette (Okabe & Ito 2008).
const COLOURS: [&str; 8] = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442"];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// "Nice" tick positions covering [lo, hi] (linear axes).
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-300);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 7.0).unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    a: f64,
    b: f64,
}

impl Axis {
    fn new(vals: impl Iterator<Item = f64>, log: bool, a: f64, b: f64) -> Axis {
        let vals: Vec<f64> = vals.filter(|v| v.is_finite() && (!log || *v > 0.0)).collect();
        let (mut lo, mut hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
        if !lo.is_finite() {
            (lo, hi) = if log { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if log {
            let (l, h) = (lo.log10().floor(), hi.log10().ceil());
            let h = if h <= l { l + 1.0 } else { h };
            Axis { lo: 10f64.powf(l), hi: 10f64.powf(h), log, a, b }
        } else {
            let pad = if hi > lo { 0.05 * (hi - lo) } else { lo.abs().max(1.0) * 0.1 };
            Axis { lo: lo - pad, hi: hi + pad, log, a, b }
        }
    }
    fn map(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        self.a + t * (self.b - self.a)
    }
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (l, h) = (self.lo.log10().round() as i32, self.hi.log10().round() as i32);
            (l..=h).map(|e| 10f64.powi(e)).collect()
        } else {
            ticks(self.lo, self.hi)
        }
    }
}

impl Chart {
    /// The chart as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let pts = || self.series.iter().flat_map(|s| s.points.iter());
        let errs = self.series.iter().flat_map(|s| {
            s.points.iter().zip(s.y_err.iter().chain(std::iter::repeat(&0.0))).flat_map(|(p, e)| [p.1 - e, p.1 + e])
        });
        let xa = Axis::new(pts().map(|p| p.0).chain(self.vlines.iter().map(|v| v.x)), self.log_x, LEFT, W - RIGHT);
        let ya = Axis::new(pts().map(|p| p.1).chain(errs), self.log_y, H - BOTTOM, TOP);
        let mut s = String::new();
        let _ = write!(
            s,
            r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" font-family="DejaVu Sans, Liberation Sans, Arial, sans-serif" font-size="13">
<rect width="100%" height="100%" fill="white"/>
<text x="{}" y="24" text-anchor="middle" font-size="15">{}</text>
"##,
            (LEFT + W - RIGHT) / 2.0,
            esc(&self.title)
        );
        // Grid and ticks.
        for t in xa.ticks() {
            let x = xa.map(t);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{}" stroke="#e5e5e5"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
                H - BOTTOM,
                H - BOTTOM + 18.0,
                fmt_tick(t)
            );
        }
        for t in ya.ticks() {
            let y = ya.map(t);
            let _ = writeln!(
                s,
                r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#e5e5e5"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                W - RIGHT,
                LEFT - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            s,
            r##"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="#333"/>
<text x="{}" y="{}" text-anchor="middle">{}</text>
<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>"##,
            W - RIGHT - LEFT,
            H - BOTTOM - TOP,
            (LEFT + W - RIGHT) / 2.0,
            H - 16.0,
            esc(&self.x_label),
            (TOP + H - BOTTOM) / 2.0,
            esc(&self.y_label)
        );
        for v in &self.vlines {
            let x = xa.map(v.x);
            let c = COLOURS[v.series % COLOURS.len()];
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{TOP}" x2="{x:.1}" y2="{}" stroke="{c}" stroke-dasharray="4 3"/>"##,
                H - BOTTOM
            );
        }
        for (i, se) in self.series.iter().enumerate() {
            let c = se.colour.unwrap_or(COLOURS[i % COLOURS.len()]);
            let ok: Vec<(usize, (f64, f64))> = se
                .points
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, p)| {
                    p.0.is_finite() && p.1.is_finite() && (!self.log_x || p.0 > 0.0) && (!self.log_y || p.1 > 0.0)
                })
                .collect();
            if se.style != Style::Markers && ok.len() > 1 {
                let d: Vec<String> = ok.iter().map(|(_, p)| format!("{:.1},{:.1}", xa.map(p.0), ya.map(p.1))).collect();
                let _ = writeln!(
                    s,
                    r##"<polyline fill="none" stroke="{c}" stroke-width="1.6" points="{}"/>"##,
                    d.join(" ")
                );
            }
            for (k, p) in &ok {
                let (x, y) = (xa.map(p.0), ya.map(p.1));
                if let Some(e) = se.y_err.get(*k).filter(|e| e.is_finite() && **e > 0.0) {
                    let lo = if self.log_y { (p.1 - e).max(ya.lo) } else { p.1 - e };
                    let _ = writeln!(
                        s,
                        r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="{c}"/>"##,
                        ya.map(lo),
                        ya.map(p.1 + e)
                    );
                }
                if se.style != Style::Line {
                    let _ = writeln!(s, r##"<circle cx="{x:.1}" cy="{y:.1}" r="3.2" fill="{c}"/>"##);
                }
            }
            let ly = TOP + 8.0 + 20.0 * i as f64;
            let lx = W - RIGHT + 12.0;
            let _ = writeln!(
                s,
                r##"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"/><text x="{}" y="{}">{}</text>"##,
                lx + 20.0,
                lx + 26.0,
                ly + 4.0,
                esc(&se.name)
            );
        }
        for (k, v) in self.vlines.iter().enumerate() {
            let ly = TOP + 8.0 + 20.0 * (self.series.len() + k) as f64;
            let lx = W - RIGHT + 12.0;
            let c = COLOURS[v.series % COLOURS.len()];
            let _ = writeln!(
                s,
                r##"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-dasharray="4 3"/><text x="{}" y="{}">{}</text>"##,
                lx + 20.0,
                lx + 26.0,
                ly + 4.0,
                esc(&v.label)
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// Renders an SVG document to PNG bytes (at 2× for sharp text).
pub fn svg_to_png(svg: &str) -> anyhow::Result<Vec<u8>> {
    let mut opt = resvg::usvg::Options::default();
    opt.fontdb_mut().load_system_fonts();
    let tree = resvg::usvg::Tree::from_str(svg, &opt)?;
    let size = tree.size().to_int_size();
    let scale = 2.0;
    let mut pix =
        resvg::tiny_skia::Pixmap::new((size.width() as f32 * scale) as u32, (size.height() as f32 * scale) as u32)
            .ok_or_else(|| anyhow::anyhow!("empty image"))?;
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(scale, scale), &mut pix.as_mut());
    Ok(pix.encode_png()?)
}

/// Writes `<stem>.svg` and `<stem>.png`.
pub fn write_chart(chart: &Chart, stem: &std::path::Path) -> anyhow::Result<()> {
    let svg = chart.to_svg();
    std::fs::write(stem.with_extension("svg"), &svg)?;
    std::fs::write(stem.with_extension("png"), svg_to_png(&svg)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(1.93, 1.97);
        assert!(t.len() >= 3 && t[0] >= 1.93 && *t.last().unwrap() <= 1.97);
    }

    #[test]
    fn a_chart_renders_to_svg_and_png_with_its_points() {
        let c = Chart {
            title: "η(Λ)".into(),
            x_label: "Λ".into(),
            y_label: "η".into(),
            series: vec![Series {
                name: "a<b".into(),
                points: vec![(1.0, 2.0), (2.0, f64::NAN), (3.0, 2.5)],
                y_err: vec![0.1, 0.1, 0.0],
                style: Style::LineMarkers,
                colour: None,
            }],
            vlines: vec![VLine { x: 2.0, label: "min".into(), series: 0 }],
            ..Default::default()
        };
        let svg = c.to_svg();
        assert_eq!(svg.matches("<circle").count(), 2, "the NaN point is skipped");
        assert!(svg.contains("a&lt;b"));
        let png = svg_to_png(&svg).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
