//! The PNG backend that draws the combining marks of the labels the figure font lacks.

use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};

/// Combining marks of the labels (dot of φ̇, tilde of P̃) and the spacing forms the figure
/// font has (Ubuntu Light has U+02D9, U+02DC, U+00AF, U+02C6 but no U+0300–U+036F).
const MARKS: [(char, char); 4] =
    [('\u{307}', '\u{2d9}'), ('\u{303}', '\u{2dc}'), ('\u{304}', '\u{af}'), ('\u{302}', '\u{2c6}')];

/// Precomposed letters of the labels that the figure font lacks (ỹ of ỹ = φ̇₀ + y_F): base
/// letter and spacing mark.
const PRECOMPOSED: [(char, char, char); 1] = [('\u{1ef9}', 'y', '\u{2dc}')];

/// `text` without the combining marks of `MARKS` (and with `PRECOMPOSED` letters split), and each mark as (its spacing form, the
/// index of the character it sits on in the stripped text). A mark at the start is dropped.
pub(crate) fn split_marks(text: &str) -> (String, Vec<(char, usize)>) {
    let mut s = String::with_capacity(text.len());
    let mut marks = Vec::new();
    let mut n = 0usize;
    for c in text.chars() {
        // precomposed letters the font lacks: the base letter and its mark
        if let Some(&(_, b, m)) = PRECOMPOSED.iter().find(|p| p.0 == c) {
            s.push(b);
            marks.push((m, n));
            n += 1;
            continue;
        }
        if let Some(&(_, m)) = MARKS.iter().find(|m| m.0 == c) {
            if n > 0 {
                marks.push((m, n - 1));
            }
            continue;
        }
        s.push(c);
        n += 1;
    }
    (s, marks)
}

/// A drawing backend that draws text with combining marks the font lacks: the text without
/// the marks, then each mark as a shape (a disc for the dot, a short wave for the tilde)
/// centred over the ink of its base character and just above it (the font rasteriser of plotters places glyphs by advance only, so a
/// combining glyph would land beside its base even in a font that has it). Everything else
/// goes to the wrapped backend unchanged.
pub(crate) struct Marks<B>(pub B);

type Ink = Vec<(i32, i32, plotters_backend::BackendColor)>;

fn ink<S: plotters_backend::BackendTextStyle>(style: &S, text: &str) -> std::result::Result<Ink, S::FontError> {
    let mut buf = Vec::new();
    let _ = style.draw(text, (0, 0), |x, y, c| {
        if c.alpha > 0.0 {
            buf.push((x, y, c));
        }
        Ok::<(), std::convert::Infallible>(())
    })?;
    Ok(buf)
}

/// Methods of [`DrawingBackend`] that `Marks` hands to the wrapped backend as they are: each
/// `fn name<generics>(arguments);` becomes `fn name(&mut self, arguments)` calling
/// `self.0.name(arguments)`.
macro_rules! forward {
    ($(fn $name:ident $(<$($g:ident: $bound:path),+>)? ($($arg:ident: $ty:ty),*);)*) => {
        $(
            fn $name $(<$($g: $bound),+>)? (
                &mut self,
                $($arg: $ty),*
            ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
                self.0.$name($($arg),*)
            }
        )*
    };
}

impl<B: DrawingBackend> DrawingBackend for Marks<B> {
    type ErrorType = B::ErrorType;
    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    forward! {
        fn ensure_prepared();
        fn present();
        fn draw_pixel(p: BackendCoord, c: plotters_backend::BackendColor);
        fn draw_line<S: plotters_backend::BackendStyle>(a: BackendCoord, b: BackendCoord, s: &S);
        fn draw_rect<S: plotters_backend::BackendStyle>(a: BackendCoord, b: BackendCoord, s: &S, fill: bool);
        fn draw_path<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(path: I, s: &S);
        fn draw_circle<S: plotters_backend::BackendStyle>(c: BackendCoord, r: u32, s: &S, fill: bool);
        fn fill_polygon<S: plotters_backend::BackendStyle, I: IntoIterator<Item = BackendCoord>>(v: I, s: &S);
        fn blit_bitmap(pos: BackendCoord, size: (u32, u32), src: &[u8]);
    }
    fn estimate_text_size<S: plotters_backend::BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> std::result::Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        self.0.estimate_text_size(&split_marks(text).0, style)
    }
    fn draw_text<S: plotters_backend::BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        let (s, marks) = split_marks(text);
        self.0.draw_text(&s, style, pos)?;
        if marks.is_empty() || style.color().alpha == 0.0 {
            return Ok(());
        }
        let fe = |e: S::FontError| DrawingErrorKind::FontError(Box::new(e));
        // the placement of the wrapped backend's default `draw_text`
        let ((min_x, min_y), (max_x, max_y)) = style.layout_box(&s).map_err(fe)?;
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            plotters_backend::text_anchor::HPos::Left => 0,
            plotters_backend::text_anchor::HPos::Right => -(max_x - min_x),
            plotters_backend::text_anchor::HPos::Center => -(max_x - min_x) / 2,
        };
        let dy = match anchor.v_pos {
            plotters_backend::text_anchor::VPos::Top => 0,
            plotters_backend::text_anchor::VPos::Center => -(max_y - min_y) / 2,
            plotters_backend::text_anchor::VPos::Bottom => -(max_y - min_y),
        };
        let trans = style.transform();
        let (w, h) = self.0.get_size();
        let chars: Vec<char> = s.chars().collect();
        let width = |t: &str| style.layout_box(t).map(|((a, _), (b, _))| b - a);
        for (m, k) in marks {
            let base = chars[k].to_string();
            let upto: String = chars[..=k].iter().collect();
            let pen = width(&upto).map_err(fe)? - width(&base).map_err(fe)?;
            let b = ink(style, &base).map_err(fe)?;
            if b.is_empty() {
                continue;
            }
            let span = |f: fn(&(i32, i32, plotters_backend::BackendColor)) -> i32| {
                b.iter().map(f).fold((i32::MAX, i32::MIN), |(a, z), q| (a.min(q), z.max(q)))
            };
            let ((bx0, bx1), (by0, _)) = (span(|p| p.0), span(|p| p.1));
            // the mark is drawn as a shape (the font's spacing glyphs vanish at some sizes):
            // a dot, or a tilde / bar / hat as a short stroke, above the base's ink
            let sz = style.size();
            let r = (0.07 * sz).max(1.0);
            let cx = (pen + (bx0 + bx1) / 2) as f64;
            let cy = by0 as f64 - (0.1 * sz).max(2.0) - r;
            let at = |x: f64, y: f64| {
                let (x, y) = trans.transform(x.round() as i32 + dx - min_x, y.round() as i32 + dy - min_y);
                (pos.0 + x, pos.1 + y)
            };
            let c = style.color();
            let colour = RGBColor(c.rgb.0, c.rgb.1, c.rgb.2);
            let half = 0.22 * (bx1 - bx0).max(2) as f64 + r;
            let pts: Vec<BackendCoord> = match m {
                '\u{2d9}' => {
                    self.0.draw_circle(at(cx, cy), r.round().max(1.0) as u32, &colour.filled(), true)?;
                    continue;
                }
                '\u{2dc}' => (0..=8)
                    .map(|k| {
                        let t = -1.0 + k as f64 / 4.0;
                        at(cx + half * t, cy - 0.8 * r * (std::f64::consts::PI * t).sin())
                    })
                    .collect(),
                '\u{2c6}' => vec![at(cx - half, cy + r), at(cx, cy - r), at(cx + half, cy + r)],
                _ => vec![at(cx - half, cy), at(cx + half, cy)],
            };
            self.0.draw_path(pts, &colour.stroke_width((0.6 * r).round().max(1.0) as u32))?;
            let _ = (w, h);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::render::register_font;
    use super::*;

    /// Dark pixels of `text` drawn at size 48 on a white 160 × 100 PNG backend with marks.
    fn ink_of(text: &str) -> Vec<(u32, u32)> {
        register_font();
        let (w, h) = (160u32, 100u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = Marks(BitMapBackend::with_buffer(&mut buf, (w, h))).into_drawing_area();
            root.draw_text(text, &TextStyle::from(("sans-serif", 48).into_font()).color(&BLACK), (20, 20)).unwrap();
            root.present().unwrap();
        }
        (0..w * h).filter(|k| buf[(3 * k) as usize] < 128).map(|k| (k % w, k / w)).collect()
    }

    #[test]
    fn marks_are_split_off_their_base() {
        assert_eq!(split_marks("φ̇_L [rad/s]"), ("φ_L [rad/s]".to_string(), vec![('\u{2d9}', 0)]));
        assert_eq!(
            split_marks("ỹ = φ̇₀ + P̃"),
            ("y = φ₀ + P".to_string(), vec![('\u{2dc}', 0), ('\u{2d9}', 4), ('\u{2dc}', 9)])
        );
        assert_eq!(split_marks("\u{307}x"), ("x".to_string(), vec![]));
    }

    #[test]
    fn the_dot_of_phi_dot_is_drawn_over_the_phi() {
        let phi = ink_of("φ");
        let dot = ink_of("φ̇");
        assert!(!phi.is_empty());
        let extra: Vec<_> = dot.iter().filter(|p| !phi.contains(p)).collect();
        assert!(extra.len() >= 6, "no dot: {} extra pixels", extra.len());
        let (x0, x1) = (phi.iter().map(|p| p.0).min().unwrap(), phi.iter().map(|p| p.0).max().unwrap());
        let top = phi.iter().map(|p| p.1).min().unwrap();
        // above the φ, and centred over it within a fifth of its width
        assert!(extra.iter().all(|p| p.1 < top), "the dot overlaps the φ");
        let cx = extra.iter().map(|p| p.0 as f64).sum::<f64>() / extra.len() as f64;
        let mid = 0.5 * (x0 + x1) as f64;
        assert!((cx - mid).abs() < 0.2 * (x1 - x0) as f64, "dot at x = {cx}, φ centre {mid}");
        // the rest of the label is where it is without the mark
        assert_eq!(ink_of("φ̇_L").len() - ink_of("φ_L").len(), extra.len());
    }
}
