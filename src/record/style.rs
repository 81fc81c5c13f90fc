//! One home for how recordings look and for the small helpers every logger needs: the
//! signals' colours, the pole–zero sets' colours, sizes and legend texts (used by the CLI's
//! recordings and by the app's session alike), the colour maps, and the conversions of
//! pfclab values into Rerun components.

use crate::error::Error;
use crate::linear::tridiag::C64;
use crate::signal::Signal;
use rerun::{Radius, TensorBuffer, TensorData};

/// Red of what is unstable (RHP points, crossings, unstable closed-loop poles).
pub(crate) const RED: [u8; 3] = [220, 30, 30];
/// Grey of the axes.
pub(crate) const GRAY: [u8; 3] = [150, 150, 150];
/// Blue of the field profile and of stable closed-loop poles.
pub(crate) const BLUE: [u8; 3] = [31, 119, 180];

/// Colors of the non-nominal cases of a multi-case scenario.
pub(crate) const CASE_PALETTE: [[u8; 3]; 8] = [
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
    [127, 127, 127],
];

/// The colour of a signal's series.
pub const fn signal_color(s: Signal) -> [u8; 3] {
    match s {
        Signal::R => [127, 127, 127],
        Signal::Yr => [23, 190, 207],
        Signal::Omega0 => BLUE,
        Signal::OmegaL => [214, 39, 40],
        Signal::Ytilde => [44, 160, 44],
        Signal::E => [148, 103, 189],
        Signal::U => [255, 127, 14],
        Signal::K => [140, 86, 75],
    }
}

/// The pole and zero sets of a pole–zero map, logged under `analysis/pz/<path>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PzSet {
    /// Poles of the full model P (10)-(11).
    PlantPoles,
    /// Zeros of the full model P.
    PlantZeros,
    /// Poles of the reduced model P_r (modal truncation).
    ReducedPoles,
    /// Zeros of P_r.
    ReducedZeros,
    /// Zeros of the reduced augmented plant P̃ = P_r + F (19).
    PTildeZeros,
    /// Poles of the compensator F (18).
    PfcPoles,
    /// Zeros of F.
    PfcZeros,
    /// Zeros of the full-order P + F.
    PTildeFullZeros,
}

impl PzSet {
    /// Path below `analysis/pz/`, legend text, colour, point radius [UI points].
    const fn style(self) -> (&'static str, &'static str, [u8; 3], f32) {
        match self {
            PzSet::PlantPoles => ("plant/poles", "P poles (full model)", BLUE, 5.0),
            PzSet::PlantZeros => ("plant/zeros", "P zeros (full model)", [44, 160, 44], 5.0),
            PzSet::ReducedPoles => ("reduced/poles", "P_r poles (reduced)", [23, 190, 207], 3.0),
            PzSet::ReducedZeros => ("reduced/zeros", "P_r zeros (reduced)", [188, 189, 34], 3.0),
            PzSet::PTildeZeros => ("p_tilde/zeros", "P~ = P_r + F zeros", [214, 39, 40], 4.0),
            PzSet::PfcPoles => ("pfc/poles", "F poles", [255, 127, 14], 5.0),
            PzSet::PfcZeros => ("pfc/zeros", "F zeros", [148, 103, 189], 5.0),
            PzSet::PTildeFullZeros => ("p_tilde_full/zeros", "P + F zeros (full order)", [227, 119, 194], 2.5),
        }
    }

    /// Entity path below `analysis/pz/`.
    pub const fn path(self) -> &'static str {
        self.style().0
    }

    /// Legend text.
    pub const fn label(self) -> &'static str {
        self.style().1
    }

    /// Colour.
    pub const fn color(self) -> [u8; 3] {
        self.style().2
    }

    /// Point radius [UI points].
    pub const fn radius(self) -> f32 {
        self.style().3
    }
}

/// A compact viridis over x ∈ [0, 1] (clamped; NaN → 0): 0 → dark violet, 1 → yellow (the atlas
/// maps, the 3D shaft).
pub fn viridis(x: f64) -> [u8; 3] {
    const C: [[f64; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let x = if x.is_finite() { x.clamp(0.0, 1.0) * 4.0 } else { 0.0 };
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for (k, o) in out.iter_mut().enumerate() {
        *o = (C[i][k] + f * (C[i + 1][k] - C[i][k])).round() as u8;
    }
    out
}

/// A dark-purple → teal → yellow ramp over t ∈ [0, 1] (root loci: low gain dark).
pub(crate) fn ramp(t: f64) -> [u8; 3] {
    let stops = [[68.0, 1.0, 84.0], [33.0, 145.0, 140.0], [253.0, 231.0, 37.0]];
    let t = t.clamp(0.0, 1.0) * 2.0;
    let (i, f) = if t >= 2.0 { (1, 1.0) } else { (t.floor() as usize, t.fract()) };
    let c = |k: usize| (stops[i][k] + (stops[i + 1][k] - stops[i][k]) * f).round() as u8;
    [c(0), c(1), c(2)]
}

/// A one-dimensional f64 tensor.
pub(crate) fn tensor1(v: &[f64]) -> TensorData {
    TensorData::new(vec![v.len() as u64], TensorBuffer::F64(v.to_vec().into()))
}

/// A radius in UI points.
pub fn ui(r: f32) -> Radius {
    Radius::new_ui_points(r)
}

/// The finite points with |s| < `cut` as (Re, Im) positions.
pub fn points(v: &[C64], cut: f64) -> Vec<(f32, f32)> {
    v.iter()
        .filter(|z| z.norm() < cut && z.re.is_finite() && z.im.is_finite())
        .map(|z| (z.re as f32, z.im as f32))
        .collect()
}

/// An error of the Rerun adapter that says what it was doing.
pub(crate) fn rerr(what: &str, e: rerun::RecordingStreamError) -> Error {
    Error::Recording { what: what.to_string(), source: std::sync::Arc::new(e) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_maps_span_their_stops() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(-1.0), [68, 1, 84]);
        assert_eq!(ramp(0.0), [68, 1, 84]);
        assert_eq!(ramp(0.5), [33, 145, 140]);
        assert_eq!(ramp(1.0), [253, 231, 37]);
        let pts = points(&[C64::new(1.0, 2.0), C64::new(f64::NAN, 0.0), C64::new(40.0, 0.0)], 30.0);
        assert_eq!(pts, vec![(1.0, 2.0)]);
    }
}
