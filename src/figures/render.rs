//! Drawing a [`Figure`] with plotters: its panels and caption, as SVG and as PNG (the PNG
//! through [`Marks`]).

use super::marks::Marks;
use super::{Figure, Mark, Panel, LIGHT_RED};
use crate::error::{Error, Result};
use crate::linear::poly::fmt_g;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub(super) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

/// Figure size \[px\]: 900 wide per panel (at most two), 640 high with the caption.
pub fn size(f: &Figure) -> (u32, u32) {
    (if f.panels.len() > 1 { 1700 } else { 1100 }, 720)
}

/// Writes `f` as `DIR/<file>.svg` and `DIR/<file>.png`; returns both paths.
pub fn write(f: &Figure, dir: &Path) -> Result<[PathBuf; 2]> {
    register_font();
    let io = |p: &Path, reason: String| Error::Figure { path: p.to_path_buf(), reason };
    let (w, h) = size(f);
    let svg_path = dir.join(format!("{}.svg", f.file));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        draw(f, &root).map_err(|e| io(&svg_path, e))?;
        root.present().map_err(|e| io(&svg_path, e.to_string()))?;
    }
    crate::fsio::write_atomic(&svg_path, svg.as_bytes(), "the figure")?;
    let png_path = dir.join(format!("{}.png", f.file));
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = Marks(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
        draw(f, &root).map_err(|e| io(&png_path, e))?;
        root.present().map_err(|e| io(&png_path, e.to_string()))?;
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        &buf,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| Error::FigureEncode { path: png_path.clone(), source: std::sync::Arc::new(e) })?;
    crate::fsio::write_atomic(&png_path, &png, "the figure")?;
    Ok([svg_path, png_path])
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        if !cur.is_empty() && cur.chars().count() + word.chars().count() + 1 > width {
            lines.push(std::mem::take(&mut cur));
        } else if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    lines.push(cur);
    lines
}

fn draw<DB: DrawingBackend>(f: &Figure, root: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (w, h) = root.dim_in_pixel();
    let lines = wrap(&f.caption, (w as usize / 9).max(40));
    let cap_h = 20 + 22 * lines.len() as u32;
    let (plots, cap) = root.split_vertically(h.saturating_sub(cap_h));
    for (k, l) in lines.iter().enumerate() {
        cap.draw_text(l, &TextStyle::from(("sans-serif", 18).into_font()).color(&BLACK), (20, 8 + 22 * k as i32))
            .map_err(e)?;
    }
    let areas = plots.split_evenly((1, f.panels.len().max(1)));
    for (p, a) in f.panels.iter().zip(&areas) {
        panel(p, a)?;
    }
    Ok(())
}

fn range(p: &Panel) -> ([f64; 2], [f64; 2]) {
    let mut x = [f64::INFINITY, f64::NEG_INFINITY];
    let mut y = x;
    for (a, b) in p.series.iter().flat_map(|s| s.pts.iter()).filter(|(a, b)| a.is_finite() && b.is_finite()) {
        x = [x[0].min(*a), x[1].max(*a)];
        y = [y[0].min(*b), y[1].max(*b)];
    }
    if let Some(hm) = &p.heat {
        x = hm.x;
        y = hm.y;
    }
    let pad = |r: [f64; 2], f: f64| {
        if !r[0].is_finite() {
            return [0.0, 1.0];
        }
        let d = (r[1] - r[0]).max(1e-9 * r[1].abs().max(1.0));
        [r[0] - f * d, r[1] + f * d]
    };
    (
        p.x.unwrap_or_else(|| pad(x, if p.heat.is_some() { 0.0 } else { 0.03 })),
        p.y.unwrap_or_else(|| pad(y, if p.heat.is_some() { 0.0 } else { 0.06 })),
    )
}

fn viridis(t: f64) -> RGBColor {
    // a five-stop approximation of viridis
    const S: [[f64; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) * 4.0 } else { 0.0 };
    let i = (t.floor() as usize).min(3);
    let u = t - i as f64;
    let c = |k: usize| (S[i][k] + u * (S[i + 1][k] - S[i][k])) as u8;
    RGBColor(c(0), c(1), c(2))
}

fn panel<DB: DrawingBackend>(p: &Panel, area: &DrawingArea<DB, Shift>) -> std::result::Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let ([x0, x1], [y0, y1]) = range(p);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 24))
        .margin(14)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let logfmt = |v: &f64| format!("1e{}", v.round() as i64);
    let plain = |v: &f64| fmt_g(*v, 3);
    let (xf, yf): (&dyn Fn(&f64) -> String, &dyn Fn(&f64) -> String) =
        (if p.x_log10 { &logfmt } else { &plain }, if p.y_log10 { &logfmt } else { &plain });
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 20))
        .x_label_formatter(xf)
        .y_label_formatter(yf)
        .x_labels(if p.x_log10 { ((x1 - x0).round() as usize + 1).max(2) } else { 8 })
        .y_labels(if p.y_log10 { ((y1 - y0).round() as usize + 1).max(2) } else { 8 })
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    let shade = RGBColor(LIGHT_RED[0], LIGHT_RED[1], LIGHT_RED[2]);
    for (a, b) in &p.spans {
        let (a, b) = (a.max(x0), b.min(x1));
        if a < b {
            chart
                .draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], shade.mix(0.6).filled())))
                .map_err(e)?;
        }
    }
    if let Some(hm) = &p.heat {
        let (dx, dy) = ((hm.x[1] - hm.x[0]) / hm.cols as f64, (hm.y[1] - hm.y[0]) / hm.rows as f64);
        let span = hm.v_range[1] - hm.v_range[0];
        chart
            .draw_series((0..hm.rows).flat_map(|r| (0..hm.cols).map(move |k| (r, k))).map(|(r, k)| {
                let v = (hm.v[r * hm.cols + k] - hm.v_range[0]) / span;
                let (xa, ya) = (hm.x[0] + k as f64 * dx, hm.y[0] + r as f64 * dy);
                Rectangle::new([(xa, ya), (xa + dx, ya + dy)], viridis(v).filled())
            }))
            .map_err(e)?;
    }
    let mut any_legend = false;
    for sr in &p.series {
        let c = RGBColor(sr.color[0], sr.color[1], sr.color[2]);
        let pts: Vec<(f64, f64)> = sr
            .pts
            .iter()
            .copied()
            .filter(|(a, b)| {
                a.is_finite() && b.is_finite() && *a >= x0 && *a <= x1 && *b >= y0 && *b <= y1
                    || matches!(sr.mark, Mark::Line(_) | Mark::Dashed(_)) && a.is_finite() && b.is_finite()
            })
            .collect();
        let anno = match sr.mark {
            Mark::Line(wd) => chart.draw_series(LineSeries::new(pts, c.stroke_width(wd))).map_err(e)?,
            Mark::Dashed(wd) => chart.draw_series(DashedLineSeries::new(pts, 10, 6, c.stroke_width(wd))).map_err(e)?,
            Mark::Dot(r) => chart.draw_series(pts.into_iter().map(|q| Circle::new(q, r, c.filled()))).map_err(e)?,
            Mark::Circle(r) => {
                chart.draw_series(pts.into_iter().map(|q| Circle::new(q, r, c.stroke_width(2)))).map_err(e)?
            }
            Mark::Cross(r) => {
                chart.draw_series(pts.into_iter().map(|q| Cross::new(q, r, c.stroke_width(2)))).map_err(e)?
            }
        };
        if !sr.name.is_empty() {
            any_legend = true;
            let m = sr.mark;
            anno.label(sr.name.as_str()).legend(move |(x, y)| -> DynElement<'static, _, _> {
                match m {
                    Mark::Line(wd) | Mark::Dashed(wd) => {
                        PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(wd)).into_dyn()
                    }
                    Mark::Cross(r) => Cross::new((x + 12, y), r as i32, c.stroke_width(2)).into_dyn(),
                    Mark::Circle(r) => Circle::new((x + 12, y), r as i32, c.stroke_width(2)).into_dyn(),
                    Mark::Dot(r) => Circle::new((x + 12, y), r.clamp(3, 6) as i32, c.filled()).into_dyn(),
                }
            });
        }
    }
    if any_legend {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 17))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}
