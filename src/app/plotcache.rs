//! The time responses as drawn: each trace decimated to the plot's pixel columns (the
//! smallest and the largest value of each column), kept between frames and rebuilt only when
//! the result, the plot's width in pixels or its visible x span changed.

use egui_plot::PlotPoint;

/// Min/max decimation: `(x, y)` cut into columns of width `dx` along x (from `x[0]`); of
/// each column the points with the smallest and the largest y are kept, in their order, and
/// the first and the last point of the trace always. A line through the result covers the
/// same pixels as one through all points; it never has more points than the input. `dx` not
/// positive (or NaN) keeps every point. Points whose x or y is not finite are kept as they
/// are (egui_plot leaves them out).
pub(crate) fn decimate(x: &[f64], y: &[f64], dx: f64) -> Vec<PlotPoint> {
    let n = x.len().min(y.len());
    let all = || (0..n).map(|i| PlotPoint::new(x[i], y[i])).collect();
    if n <= 4 || !dx.is_finite() || dx <= 0.0 || !x[0].is_finite() {
        return all();
    }
    let column = |v: f64| ((v - x[0]) / dx).floor();
    let mut out = Vec::with_capacity(n.min(4 * ((x[n - 1] - x[0]).abs() / dx).min(n as f64) as usize + 4));
    let push = |i: usize, out: &mut Vec<PlotPoint>| {
        if out.last().is_none_or(|p: &PlotPoint| p.x != x[i] || p.y != y[i]) {
            out.push(PlotPoint::new(x[i], y[i]));
        }
    };
    push(0, &mut out);
    let mut i = 1;
    while i < n - 1 {
        if !(x[i].is_finite() && y[i].is_finite()) {
            push(i, &mut out);
            i += 1;
            continue;
        }
        let c = column(x[i]);
        let (mut lo, mut hi) = (i, i);
        let mut j = i + 1;
        while j < n - 1 && x[j].is_finite() && y[j].is_finite() && column(x[j]) == c {
            if y[j] < y[lo] {
                lo = j;
            }
            if y[j] > y[hi] {
                hi = j;
            }
            j += 1;
        }
        push(lo.min(hi), &mut out);
        push(lo.max(hi), &mut out);
        i = j;
    }
    push(n - 1, &mut out);
    out
}

/// The decimated plots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    /// Time responses: the further cases' φ̇₀, then r, φ̇₀, φ̇_L and (PFC) ỹ.
    Time,
    /// log10 k(t).
    Gain,
}

impl Series {
    fn index(self) -> usize {
        match self {
            Series::Time => 0,
            Series::Gain => 1,
        }
    }
}

/// What a decimated set of series was made for.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key {
    /// Request id of the result.
    id: u64,
    /// Pixel columns of the plot.
    columns: u32,
    /// The x span [s] each column is a `columns`-th of.
    span: f64,
}

#[derive(Debug, Default)]
struct Entry {
    key: Option<Key>,
    series: Vec<Vec<PlotPoint>>,
    /// The x span the plot showed in its last frame.
    shown_span: Option<f64>,
}

/// The decimated series of each plot, kept between frames.
#[derive(Debug, Default)]
pub(crate) struct TraceCache {
    entries: [Entry; 2],
    /// How many times series were built (the cache's misses).
    pub builds: u64,
}

impl TraceCache {
    /// The series of `plot` for the result of request `id`, in a plot `columns` pixels wide
    /// whose x span is the one it showed in the last frame (`data_span` before the first
    /// frame). `make(dx)` builds them with column width `dx` (see [`decimate`]); it is called
    /// only when the result, the width or the span changed.
    pub fn get(
        &mut self,
        plot: Series,
        id: u64,
        columns: f32,
        data_span: f64,
        make: impl FnOnce(f64) -> Vec<Vec<PlotPoint>>,
    ) -> &[Vec<PlotPoint>] {
        let e = &mut self.entries[plot.index()];
        let span = e.shown_span.filter(|s| s.is_finite() && *s > 0.0).unwrap_or(data_span);
        let columns = if columns.is_finite() { columns.round().clamp(1.0, 1e5) as u32 } else { 1 };
        let key = Key { id, columns, span };
        if e.key != Some(key) {
            e.series = make(span / columns as f64);
            e.key = Some(key);
            self.builds += 1;
        }
        &e.series
    }

    /// Notes the x span `plot` showed in this frame (from its [`egui_plot::PlotResponse`]).
    pub fn shown(&mut self, plot: Series, span: f64) {
        self.entries[plot.index()].shown_span = Some(span);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn xy(v: &[PlotPoint]) -> Vec<[f64; 2]> {
        v.iter().map(|p| [p.x, p.y]).collect()
    }

    #[test]
    fn keeps_the_extremes_of_each_column_and_the_ends() {
        // 1000 points of a fast sine over 10 s, 10 columns of 1 s
        let x: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = x.iter().map(|t| (7.0 * t).sin() * (1.0 + t)).collect();
        let d = decimate(&x, &y, 1.0);
        assert!(d.len() <= 2 * 10 + 2, "{} points", d.len());
        assert_eq!(xy(&d[..1]), vec![[x[0], y[0]]]);
        assert_eq!(xy(&d[d.len() - 1..]), vec![[x[999], y[999]]]);
        for c in 0..10 {
            let inside: Vec<usize> = (1..999).filter(|&i| (x[i] / 1.0).floor() as usize == c).collect();
            let lo = inside.iter().map(|&i| y[i]).fold(f64::INFINITY, f64::min);
            let hi = inside.iter().map(|&i| y[i]).fold(f64::NEG_INFINITY, f64::max);
            let kept: Vec<f64> = d.iter().filter(|p| (p.x / 1.0).floor() as usize == c).map(|p| p.y).collect();
            assert!(kept.contains(&lo) && kept.contains(&hi), "column {c}: {kept:?} lacks {lo} or {hi}");
        }
        // in x order
        assert!(d.windows(2).all(|w| w[0].x <= w[1].x));
    }

    #[test]
    fn fine_columns_keep_every_point() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v * v).collect();
        assert_eq!(decimate(&x, &y, 0.5).len(), 50);
        assert_eq!(decimate(&x, &y, 0.0).len(), 50);
        assert_eq!(decimate(&x, &y, f64::NAN).len(), 50);
    }

    #[test]
    fn odd_input_does_not_panic() {
        assert!(decimate(&[], &[], 1.0).is_empty());
        assert_eq!(decimate(&[1.0], &[2.0, 3.0], 1.0).len(), 1);
        let x = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0, 6.0];
        let y = [0.0, f64::INFINITY, 1.0, f64::NAN, 2.0, 3.0, 4.0];
        let d = decimate(&x, &y, 10.0);
        assert_eq!(d.len(), 7, "nothing to merge around non-finite points: {:?}", xy(&d));
    }

    #[test]
    fn rebuilds_only_when_the_result_width_or_span_changes() {
        let mut c = TraceCache::default();
        let mk = |dx: f64| vec![vec![PlotPoint::new(dx, 0.0)]];
        assert_eq!(c.get(Series::Time, 1, 800.0, 60.0, mk)[0][0].x, 60.0 / 800.0);
        c.get(Series::Time, 1, 800.0, 60.0, mk);
        assert_eq!(c.builds, 1);
        c.shown(Series::Time, 60.0);
        c.get(Series::Time, 1, 800.0, 60.0, mk);
        assert_eq!(c.builds, 1, "the same span as before the first frame");
        c.get(Series::Time, 2, 800.0, 60.0, mk);
        assert_eq!(c.builds, 2, "a new result");
        c.get(Series::Time, 2, 400.0, 60.0, mk);
        assert_eq!(c.builds, 3, "a new width");
        c.shown(Series::Time, 6.0);
        assert_eq!(c.get(Series::Time, 2, 400.0, 60.0, mk)[0][0].x, 6.0 / 400.0, "zoomed in");
        assert_eq!(c.builds, 4);
        c.get(Series::Gain, 2, 400.0, 60.0, mk);
        assert_eq!(c.builds, 5, "each plot its own");
    }
}
