//! Small hand-written plots: one figure model, drawn as SVG (with text) and as PNG (with an
//! embedded 5×7 bitmap font), so that both say the same thing.
//!
//! A figure is a grid of panels; each panel has a linear, log or categorical x axis, a linear or
//! log y axis, series of labelled points (optionally joined), dashed reference lines, and the
//! figure has one legend. No plotting crate: the PNG is rasterised with the `image` crate.

use std::fmt::Write as _;

/// How an axis maps values to positions.
#[derive(Debug, Clone, PartialEq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (non-positive values are clamped to the axis minimum).
    Log,
    /// Categories at 0, 1, 2, … with these labels.
    Category(Vec<String>),
}

/// A point with an optional label drawn beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// x value (category index for categorical axes).
    pub x: f64,
    /// y value.
    pub y: f64,
    /// Short label drawn beside the marker.
    pub label: Option<String>,
}

/// A series of points in one style.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend key (index into [`Figure::legend`]) giving colour and marker.
    pub style: usize,
    /// Points.
    pub points: Vec<Point>,
    /// Join the points with a line (in the order given).
    pub line: bool,
    /// Draw markers.
    pub markers: bool,
}

/// One panel of the figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label above the y axis.
    pub y_label: String,
    /// x scale.
    pub x_scale: Scale,
    /// y scale.
    pub y_scale: Scale,
    /// The series.
    pub series: Vec<Series>,
    /// Horizontal dashed reference lines (y, label).
    pub hlines: Vec<(f64, String)>,
}

/// A legend entry: a colour and marker with its meaning.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendEntry {
    /// Text.
    pub text: String,
    /// Colour.
    pub color: [u8; 3],
    /// Marker shape.
    pub marker: Marker,
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled triangle pointing up.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// No marker (lines only).
    None,
}

/// A figure: a grid of panels and a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Title at the top.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Legend, drawn on the right.
    pub legend: Vec<LegendEntry>,
}

/// A qualitative palette that stays distinguishable on white (Okabe–Ito plus extras).
pub const PALETTE: [[u8; 3]; 10] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [120, 120, 120],
    [0, 0, 0],
    [160, 40, 40],
    [90, 60, 160],
];

/// The marker for the i-th style.
pub fn marker_of(i: usize) -> Marker {
    [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
    ][i % 4]
}

const PANEL_W: f64 = 420.0;
const PANEL_H: f64 = 300.0;
const MARGIN_L: f64 = 78.0;
const MARGIN_R: f64 = 16.0;
const MARGIN_T: f64 = 44.0;
const MARGIN_B: f64 = 50.0;
const TITLE_H: f64 = 36.0;
const LEGEND_W: f64 = 260.0;

/// A resolved axis: data range and mapping onto a pixel interval.
#[derive(Debug, Clone)]
struct Axis {
    scale: Scale,
    lo: f64,
    hi: f64,
}

impl Axis {
    fn from_values(scale: &Scale, vals: &[f64]) -> Axis {
        match scale {
            Scale::Category(c) => Axis {
                scale: scale.clone(),
                lo: -0.5,
                hi: c.len().max(1) as f64 - 0.5,
            },
            Scale::Log => {
                let pos: Vec<f64> = vals
                    .iter()
                    .copied()
                    .filter(|v| *v > 0.0 && v.is_finite())
                    .collect();
                let (mut lo, mut hi) = min_max(&pos).unwrap_or((1e-7, 1e-1));
                lo = 10f64.powf(lo.log10().floor());
                hi = 10f64.powf(hi.log10().ceil());
                if hi <= lo {
                    hi = lo * 10.0;
                }
                Axis {
                    scale: Scale::Log,
                    lo,
                    hi,
                }
            }
            Scale::Linear => {
                let f: Vec<f64> = vals.iter().copied().filter(|v| v.is_finite()).collect();
                let (lo, hi) = min_max(&f).unwrap_or((0.0, 1.0));
                let (mut lo, mut hi) = (lo.min(0.0), hi);
                if hi <= lo {
                    hi = lo + 1.0;
                }
                let step = nice_step((hi - lo) / 5.0);
                lo = (lo / step).floor() * step;
                hi = (hi / step).ceil() * step;
                Axis {
                    scale: Scale::Linear,
                    lo,
                    hi,
                }
            }
        }
    }

    /// Position in [0, 1] of value `v`.
    fn frac(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Log => {
                let v = v.max(self.lo);
                (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
            }
            _ => (v - self.lo) / (self.hi - self.lo),
        }
    }

    /// Tick values and their labels.
    fn ticks(&self) -> Vec<(f64, String)> {
        match &self.scale {
            Scale::Category(c) => c
                .iter()
                .enumerate()
                .map(|(i, s)| (i as f64, s.clone()))
                .collect(),
            Scale::Log => {
                let (a, b) = (
                    self.lo.log10().round() as i32,
                    self.hi.log10().round() as i32,
                );
                let every = ((b - a) as f64 / 6.0).ceil().max(1.0) as i32;
                (a..=b)
                    .filter(|e| (e - a) % every == 0)
                    .map(|e| (10f64.powi(e), format!("1e{e}")))
                    .collect()
            }
            Scale::Linear => {
                let step = nice_step((self.hi - self.lo) / 5.0);
                let mut v = self.lo;
                let mut out = Vec::new();
                while v <= self.hi + step * 1e-9 {
                    out.push((v, fmt_num(v)));
                    v += step;
                }
                out
            }
        }
    }
}

fn min_max(v: &[f64]) -> Option<(f64, f64)> {
    let mut it = v.iter().copied();
    let first = it.next()?;
    Some(it.fold((first, first), |(a, b), x| (a.min(x), b.max(x))))
}

fn nice_step(raw: f64) -> f64 {
    if raw <= 0.0 || !raw.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let n = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    n * p
}

/// Formats a tick value compactly (1.5k, 2M, 0.25).
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a >= 1e6 {
        trim(format!("{:.2}", v / 1e6)) + "M"
    } else if a >= 1e4 {
        trim(format!("{:.1}", v / 1e3)) + "k"
    } else if a >= 100.0 || v == 0.0 {
        format!("{v:.0}")
    } else {
        trim(format!("{v:.3}"))
    }
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Geometry of one laid-out panel.
struct Layout {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    xa: Axis,
    ya: Axis,
}

impl Layout {
    fn px(&self, x: f64) -> f64 {
        self.x0 + self.xa.frac(x) * self.w
    }
    fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - self.ya.frac(y) * self.h
    }
}

impl Figure {
    fn size(&self) -> (f64, f64) {
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        (
            cols as f64 * PANEL_W + LEGEND_W,
            TITLE_H + rows as f64 * PANEL_H,
        )
    }

    fn layouts(&self) -> Vec<Layout> {
        let cols = self.columns.max(1).min(self.panels.len().max(1));
        self.panels
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let (c, r) = (i % cols, i / cols);
                let xs: Vec<f64> = p
                    .series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|q| q.x))
                    .collect();
                let mut ys: Vec<f64> = p
                    .series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|q| q.y))
                    .collect();
                ys.extend(p.hlines.iter().map(|h| h.0));
                Layout {
                    x0: c as f64 * PANEL_W + MARGIN_L,
                    y0: TITLE_H + r as f64 * PANEL_H + MARGIN_T,
                    w: PANEL_W - MARGIN_L - MARGIN_R,
                    h: PANEL_H - MARGIN_T - MARGIN_B,
                    xa: Axis::from_values(&p.x_scale, &xs),
                    ya: Axis::from_values(&p.y_scale, &ys),
                }
            })
            .collect()
    }

    fn style(&self, i: usize) -> ([u8; 3], Marker) {
        self.legend
            .get(i)
            .map(|e| (e.color, e.marker))
            .unwrap_or((PALETTE[i % PALETTE.len()], marker_of(i)))
    }

    /// The figure as an SVG document.
    pub fn to_svg(&self) -> String {
        let (w, h) = self.size();
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="12" y="24" font-size="17" font-weight="bold">{}</text>"#,
            esc(&self.title)
        );
        for (p, l) in self.panels.iter().zip(self.layouts()) {
            let _ = writeln!(
                s,
                r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444"/>"##,
                l.x0, l.y0, l.w, l.h
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" font-size="14" font-weight="bold">{}</text>"#,
                l.x0,
                l.y0 - 24.0,
                esc(&p.title)
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}">{}</text>"#,
                l.x0 - 60.0,
                l.y0 - 8.0,
                esc(&p.y_label)
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
                l.x0 + l.w / 2.0,
                l.y0 + l.h + 40.0,
                esc(&p.x_label)
            );
            for (v, t) in l.xa.ticks() {
                let x = l.px(v);
                let _ = writeln!(
                    s,
                    r##"<line x1="{x}" y1="{}" x2="{x}" y2="{}" stroke="#ddd"/><text x="{x}" y="{}" text-anchor="middle" font-size="11">{}</text>"##,
                    l.y0,
                    l.y0 + l.h,
                    l.y0 + l.h + 16.0,
                    esc(&t)
                );
            }
            for (v, t) in l.ya.ticks() {
                let y = l.py(v);
                let _ = writeln!(
                    s,
                    r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/><text x="{}" y="{}" text-anchor="end" font-size="11">{}</text>"##,
                    l.x0,
                    l.x0 + l.w,
                    l.x0 - 5.0,
                    y + 4.0,
                    esc(&t)
                );
            }
            for (v, t) in &p.hlines {
                let y = l.py(*v);
                let _ = writeln!(
                    s,
                    r##"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="#999" stroke-dasharray="5,4"/><text x="{}" y="{}" text-anchor="end" font-size="10" fill="#777">{}</text>"##,
                    l.x0,
                    l.x0 + l.w,
                    l.x0 + l.w - 3.0,
                    y - 3.0,
                    esc(t)
                );
            }
            for ser in &p.series {
                let (c, m) = self.style(ser.style);
                let col = format!("rgb({},{},{})", c[0], c[1], c[2]);
                if ser.line && ser.points.len() > 1 {
                    let pts: Vec<String> = ser
                        .points
                        .iter()
                        .map(|q| format!("{:.1},{:.1}", l.px(q.x), l.py(q.y)))
                        .collect();
                    let _ = writeln!(
                        s,
                        r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="1.5"/>"#,
                        pts.join(" ")
                    );
                }
                for q in &ser.points {
                    let (x, y) = (l.px(q.x), l.py(q.y));
                    if ser.markers {
                        s.push_str(&svg_marker(m, x, y, &col));
                    }
                    if let Some(t) = &q.label {
                        let _ = writeln!(
                            s,
                            r#"<text x="{:.1}" y="{:.1}" font-size="11" fill="{col}">{}</text>"#,
                            x + 7.0,
                            y - 5.0,
                            esc(t)
                        );
                    }
                }
            }
        }
        let lx = w - LEGEND_W + 12.0;
        let _ = writeln!(
            s,
            r#"<text x="{lx}" y="{}" font-weight="bold">legend</text>"#,
            TITLE_H + MARGIN_T - 8.0
        );
        for (i, e) in self.legend.iter().enumerate() {
            let y = TITLE_H + MARGIN_T + 10.0 + i as f64 * 20.0;
            let col = format!("rgb({},{},{})", e.color[0], e.color[1], e.color[2]);
            if e.marker == Marker::None {
                let _ = writeln!(
                    s,
                    r#"<line x1="{}" y1="{y}" x2="{}" y2="{y}" stroke="{col}" stroke-width="1.5"/>"#,
                    lx,
                    lx + 14.0
                );
            } else {
                s.push_str(&svg_marker(e.marker, lx + 7.0, y, &col));
            }
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}">{}</text>"#,
                lx + 20.0,
                y + 4.0,
                esc(&e.text)
            );
        }
        s.push_str("</svg>\n");
        s
    }

    /// The same figure rasterised to an RGB image (labels in a 5×7 bitmap font).
    pub fn to_image(&self) -> crate::metrics::Image {
        let (w, h) = self.size();
        let mut c = Canvas::new(w as u32, h as u32);
        c.text(12.0, 10.0, &self.title, [0, 0, 0], 2);
        for (p, l) in self.panels.iter().zip(self.layouts()) {
            for (v, t) in l.xa.ticks() {
                let x = l.px(v);
                c.line(x, l.y0, x, l.y0 + l.h, [221, 221, 221], false);
                c.text_centered(x, l.y0 + l.h + 8.0, &t, [40, 40, 40], 1);
            }
            for (v, t) in l.ya.ticks() {
                let y = l.py(v);
                c.line(l.x0, y, l.x0 + l.w, y, [221, 221, 221], false);
                let tw = text_width(&t, 1);
                c.text(l.x0 - 6.0 - tw, y - 3.0, &t, [40, 40, 40], 1);
            }
            c.rect(l.x0, l.y0, l.w, l.h, [68, 68, 68]);
            c.text(l.x0, l.y0 - 34.0, &p.title, [0, 0, 0], 2);
            c.text(l.x0 - 60.0, l.y0 - 14.0, &p.y_label, [0, 0, 0], 1);
            c.text_centered(
                l.x0 + l.w / 2.0,
                l.y0 + l.h + 26.0,
                &p.x_label,
                [0, 0, 0],
                1,
            );
            for (v, t) in &p.hlines {
                let y = l.py(*v);
                c.line(l.x0, y, l.x0 + l.w, y, [150, 150, 150], true);
                let tw = text_width(t, 1);
                c.text(l.x0 + l.w - 3.0 - tw, y - 9.0, t, [120, 120, 120], 1);
            }
            for ser in &p.series {
                let (col, m) = self.style(ser.style);
                if ser.line {
                    for pair in ser.points.windows(2) {
                        c.thick_line(
                            l.px(pair[0].x),
                            l.py(pair[0].y),
                            l.px(pair[1].x),
                            l.py(pair[1].y),
                            col,
                        );
                    }
                }
                for q in &ser.points {
                    let (x, y) = (l.px(q.x), l.py(q.y));
                    if ser.markers {
                        c.marker(m, x, y, col);
                    }
                    if let Some(t) = &q.label {
                        c.text(x + 7.0, y - 12.0, t, col, 1);
                    }
                }
            }
        }
        let lx = w - LEGEND_W + 12.0;
        c.text(lx, TITLE_H + MARGIN_T - 16.0, "LEGEND", [0, 0, 0], 1);
        for (i, e) in self.legend.iter().enumerate() {
            let y = TITLE_H + MARGIN_T + 10.0 + i as f64 * 20.0;
            if e.marker == Marker::None {
                c.thick_line(lx, y, lx + 14.0, y, e.color);
            } else {
                c.marker(e.marker, lx + 7.0, y, e.color);
            }
            c.text(lx + 20.0, y - 3.0, &e.text, [0, 0, 0], 1);
        }
        c.img
    }
}

fn svg_marker(m: Marker, x: f64, y: f64, col: &str) -> String {
    let s = match m {
        Marker::Circle => format!(r#"<circle cx="{x:.1}" cy="{y:.1}" r="4.5" fill="{col}"/>"#),
        Marker::Square => format!(
            r#"<rect x="{:.1}" y="{:.1}" width="8" height="8" fill="{col}"/>"#,
            x - 4.0,
            y - 4.0
        ),
        Marker::Triangle => format!(
            r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{col}"/>"#,
            x,
            y - 5.5,
            x - 5.0,
            y + 4.0,
            x + 5.0,
            y + 4.0
        ),
        Marker::Diamond => format!(
            r#"<polygon points="{:.1},{:.1} {:.1},{:.1} {:.1},{:.1} {:.1},{:.1}" fill="{col}"/>"#,
            x,
            y - 5.5,
            x + 5.5,
            y,
            x,
            y + 5.5,
            x - 5.5,
            y
        ),
        Marker::None => String::new(),
    };
    s + "\n"
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A white RGB canvas with the few primitives the plots need.
struct Canvas {
    img: crate::metrics::Image,
}

impl Canvas {
    fn new(w: u32, h: u32) -> Canvas {
        Canvas {
            img: crate::metrics::Image::new(w, h, [255, 255, 255]),
        }
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width && (y as u32) < self.img.height {
            self.img.set(x as u32, y as u32, c);
        }
    }

    fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3], dashed: bool) {
        let n = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as i64;
        for i in 0..=n {
            if dashed && (i / 5) % 2 == 1 {
                continue;
            }
            let t = i as f64 / n as f64;
            self.put(
                (x0 + (x1 - x0) * t).round() as i64,
                (y0 + (y1 - y0) * t).round() as i64,
                c,
            );
        }
    }

    fn thick_line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3]) {
        for (dx, dy) in [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5)] {
            self.line(x0 + dx, y0 + dy, x1 + dx, y1 + dy, c, false);
        }
    }

    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, c: [u8; 3]) {
        self.line(x, y, x + w, y, c, false);
        self.line(x, y + h, x + w, y + h, c, false);
        self.line(x, y, x, y + h, c, false);
        self.line(x + w, y, x + w, y + h, c, false);
    }

    fn marker(&mut self, m: Marker, x: f64, y: f64, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for dy in -6i64..=6 {
            for dx in -6i64..=6 {
                let (fx, fy) = (dx as f64, dy as f64);
                let inside = match m {
                    Marker::Circle => fx * fx + fy * fy <= 20.0,
                    Marker::Square => fx.abs() <= 4.0 && fy.abs() <= 4.0,
                    Marker::Triangle => (-5.0..=4.0).contains(&fy) && fx.abs() <= (fy + 5.0) * 0.56,
                    Marker::Diamond => fx.abs() + fy.abs() <= 5.5,
                    Marker::None => false,
                };
                if inside {
                    self.put(cx + dx, cy + dy, c);
                }
            }
        }
    }

    fn text(&mut self, x: f64, y: f64, s: &str, c: [u8; 3], scale: i64) {
        let (x0, y0) = (x.round() as i64, y.round() as i64);
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        for sy in 0..scale {
                            for sx in 0..scale {
                                self.put(
                                    x0 + (i as i64 * 6 + col) * scale + sx,
                                    y0 + row as i64 * scale + sy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    fn text_centered(&mut self, x: f64, y: f64, s: &str, c: [u8; 3], scale: i64) {
        let w = text_width(s, scale);
        self.text(x - w / 2.0, y, s, c, scale);
    }
}

fn text_width(s: &str, scale: i64) -> f64 {
    (s.chars().count() as i64 * 6 * scale) as f64
}

/// 5×7 glyphs, one byte per row, bit 4 the leftmost column. Lower case is drawn as upper case.
fn glyph(ch: char) -> [u8; 7] {
    let ch = ch.to_ascii_uppercase();
    match ch {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        ',' => [0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        '-' | '—' | '–' | '−' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '=' => [0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00],
        '/' => [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '[' => [0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E],
        ']' => [0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '_' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F],
        '<' => [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02],
        '>' => [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08],
        '*' => [0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00],
        '\'' => [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00],
        '×' => [0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x00],
        '→' => [0x00, 0x04, 0x02, 0x1F, 0x02, 0x04, 0x00],
        '√' => [0x07, 0x04, 0x04, 0x04, 0x14, 0x0C, 0x04],
        '·' => [0x00, 0x00, 0x00, 0x0C, 0x0C, 0x00, 0x00],
        '≤' => [0x02, 0x04, 0x08, 0x04, 0x02, 0x00, 0x0E],
        'Ε' | 'ε' => [0x00, 0x00, 0x0E, 0x10, 0x0C, 0x10, 0x0E],
        'Μ' | 'μ' => [0x00, 0x00, 0x12, 0x12, 0x12, 0x1C, 0x10],
        ' ' => [0; 7],
        _ => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig() -> Figure {
        Figure {
            title: "t".into(),
            columns: 2,
            legend: vec![LegendEntry {
                text: "a".into(),
                color: PALETTE[0],
                marker: Marker::Circle,
            }],
            panels: vec![Panel {
                title: "p".into(),
                x_label: "x".into(),
                y_label: "y".into(),
                x_scale: Scale::Linear,
                y_scale: Scale::Log,
                series: vec![Series {
                    style: 0,
                    points: vec![
                        Point {
                            x: 1.0,
                            y: 1e-6,
                            label: Some("A".into()),
                        },
                        Point {
                            x: 3.0,
                            y: 1e-3,
                            label: None,
                        },
                    ],
                    line: true,
                    markers: true,
                }],
                hlines: vec![(1e-4, "1e-4".into())],
            }],
        }
    }

    #[test]
    fn log_axis_spans_whole_decades_and_maps_monotonically() {
        let a = Axis::from_values(&Scale::Log, &[2e-7, 3e-3, 0.0]);
        assert_eq!((a.lo, a.hi), (1e-7, 1e-2));
        assert!(a.frac(1e-6) < a.frac(1e-5));
        assert_eq!(a.frac(0.0), 0.0);
    }

    #[test]
    fn svg_and_png_draw_the_points() {
        let f = fig();
        let svg = f.to_svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(
            svg.matches("<circle").count(),
            3,
            "two points and a legend marker"
        );
        let img = f.to_image();
        let coloured = img.pixels.iter().filter(|p| **p == PALETTE[0]).count();
        assert!(
            coloured > 100,
            "markers and the line are drawn ({coloured} pixels)"
        );
    }
}
