//! The shaft in 3D for the run recording: one disk per grid node along z (n + 1, thinned
//! evenly beyond `MAX_DISKS`), coloured by φ̇(z, t) over a fixed range, and two stripes
//! painted along the disks that turn with each disk's twist relative to the motor end, so a
//! straight stripe means an untwisted shaft. Animated on `sim_time` (one `send_columns` call
//! per component for all frames).
//!
//! Not to scale, and the view says so: the shaft's length L (1500 m in the paper) is drawn
//! as [`DRAWN_LENGTH`] units, compressed along z, and the disks have radius `DISK_RADIUS`,
//! so the disks are large beside the length shown. The twist of node i is
//! θ_i(t) = ∫₀ᵗ (φ̇_i − φ̇_0) dt (trapezoidal rule over the field frames); it is drawn
//! multiplied by a round factor ([`twist_scale`], 1, 2 or 5 × 10^k) chosen from the run's
//! own largest |θ| so that it is drawn as at most `MAX_DRAWN_TWIST`; the factor is on the
//! load end's label. The colour range ([`colour_range`]) comes from the scenario's
//! reference, not from the run, so the same colour is the same speed in every recording.

use super::SIM_TIME;
use crate::scenario::Scenario;
use crate::sim::CaseResult;
use rerun::{
    Boxes3D, Color, Cylinders3D, LineStrips3D, Points3D, RecordingStream, RecordingStreamResult as R, TimeColumn,
    ViewCoordinates,
};

/// Drawn length of the shaft (scene units); z is compressed by L / DRAWN_LENGTH.
pub const DRAWN_LENGTH: f32 = 10.0;
/// Radius of the disks (scene units), not to scale.
pub(crate) const DISK_RADIUS: f32 = 1.2;
/// The largest twist of a run is drawn as at most this angle \[rad\] (90°).
pub(crate) const MAX_DRAWN_TWIST: f64 = std::f64::consts::FRAC_PI_2;
/// At most this many disks (nodes are thinned evenly beyond, both ends kept).
pub(crate) const MAX_DISKS: usize = 101;
/// At most this many animation frames (every k-th field frame beyond).
pub const MAX_FRAMES: usize = 3000;
/// Angles of the two stripes on the untwisted shaft \[rad\] about +z from +x: the first faces
/// the default camera (at −x, above), the second is opposite.
pub const STRIPE_ANGLES: [f64; 2] = [2.6, 2.6 - std::f64::consts::PI];
/// The stripes' radius (scene units), just outside the disks.
pub(crate) const STRIPE_RADIUS: f32 = 1.03 * DISK_RADIUS;
/// The default camera of the 3D view: position, look target, up (scene units, +y up).
pub const EYE: ([f32; 3], [f32; 3], [f32; 3]) = ([-6.5, 3.5, 3.0], [0.0, 0.2, 0.5 * DRAWN_LENGTH], [0.0, 1.0, 0.0]);
/// The grid plane of the 3D view lies this far below the axis (scene units).
pub(crate) const FLOOR: f32 = DISK_RADIUS + 0.6;

/// Twists θ_i(t_j) − relative to the motor end — of the field frames `keep` \[rad\].
pub fn twists(t: &[f64], field: &[Vec<f64>], keep: &[usize]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(keep.len());
    let mut prev: Option<(f64, &Vec<f64>)> = None;
    let mut acc: Vec<f64> = Vec::new();
    for &j in keep {
        let f = &field[j];
        if acc.len() != f.len() {
            acc = vec![0.0; f.len()];
        }
        if let Some((tp, fp)) = prev.filter(|p| p.1.len() == f.len()) {
            let dt = t[j] - tp;
            for i in 0..f.len() {
                acc[i] += 0.5 * dt * ((f[i] - f[0]) + (fp[i] - fp[0]));
            }
        }
        out.push(acc.clone());
        prev = Some((t[j], f));
    }
    out
}

/// The drawing factor of the twist: the largest round number (1, 2 or 5 × 10^k) that draws
/// the largest |twist| of the run as at most `MAX_DRAWN_TWIST` (1 when the shaft does not
/// twist).
pub fn twist_scale(tw: &[Vec<f64>]) -> f64 {
    let m = tw.iter().flatten().filter(|v| v.is_finite()).fold(0.0f64, |a, b| a.max(b.abs()));
    if m <= 1e-15 {
        return 1.0;
    }
    let raw = MAX_DRAWN_TWIST / m;
    let e = raw.log10().floor();
    let p = 10f64.powf(e);
    [5.0, 2.0, 1.0].iter().map(|k| k * p).find(|f| *f <= raw * (1.0 + 1e-12)).unwrap_or(p)
}

/// The fixed colour range of φ̇ \[rad/s\]: from −r_max to 2 r_max, r_max the largest |r| of
/// the reference (1 rad/s without one): standstill (stick) and reversal at the dark end,
/// tracking in the middle, overshoot of the load toward yellow.
pub fn colour_range(sc: &Scenario) -> (f64, f64) {
    let r = sc.reference.steps.iter().map(|s| s[1].abs()).filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    let r = if r > 1e-9 { r } else { 1.0 };
    (-r, 2.0 * r)
}

/// [`super::style::viridis`] at `t` in \[0, 1\] (clamped; NaN → 0) as a Rerun colour.
pub fn viridis(t: f64) -> Color {
    let [r, g, b] = super::style::viridis(t);
    Color::from_rgb(r, g, b)
}

/// The nodes drawn as disks: all n + 1 up to [`MAX_DISKS`], else evenly thinned.
pub(crate) fn disk_nodes(n1: usize) -> Vec<usize> {
    if n1 <= MAX_DISKS {
        (0..n1).collect()
    } else {
        (0..MAX_DISKS).map(|k| k * (n1 - 1) / (MAX_DISKS - 1)).collect()
    }
}

fn fmt_num(v: f64) -> String {
    if v == v.round() && v.abs() < 1e6 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// The twist factor as written on the label (e.g. "×0.5", "×2e-3").
pub fn fmt_scale(f: f64) -> String {
    if (0.01..10000.0).contains(&f) {
        format!("×{}", crate::linear::poly::fmt_g(f, 3))
    } else {
        format!("×{f:.0e}")
    }
}

/// Logs `{p}shaft/3d`: the disks (static sizes and centres, per frame colours), the two
/// stripes (per frame, turned by the scaled twist), the untwisted reference line, the axis,
/// the colour bar and the labels. `keep` are the field frames that are finite.
pub fn log(rec: &RecordingStream, p: &str, sc: &Scenario, c: &CaseResult, keep: &[usize]) -> R<()> {
    let tr = &c.trace;
    let n1 = tr.field.first().map_or(0, Vec::len);
    let keep: Vec<usize> = keep
        .iter()
        .copied()
        .filter(|&j| j < tr.field.len() && j < tr.field_t.len() && tr.field[j].len() == n1)
        .collect();
    if n1 < 2 || keep.len() < 2 {
        return Ok(());
    }
    let stride = keep.len().div_ceil(MAX_FRAMES).max(1);
    let frames: Vec<usize> = keep.iter().copied().step_by(stride).collect();
    let tw = twists(&tr.field_t, &tr.field, &frames);
    let scale = twist_scale(&tw);
    let nodes = disk_nodes(n1);
    let nd = nodes.len();
    let dz = DRAWN_LENGTH / (nd - 1) as f32;
    let z = |k: usize| k as f32 * dz;
    let root = format!("{p}shaft/3d");
    rec.log_static(root.as_str(), &ViewCoordinates::RIGHT_HAND_Y_UP())?;

    let disks = format!("{root}/disks");
    rec.log_static(
        disks.as_str(),
        &Cylinders3D::from_lengths_and_radii((0..nd).map(|_| 0.7 * dz), (0..nd).map(|_| DISK_RADIUS))
            .with_centers((0..nd).map(|k| (0.0f32, 0.0f32, z(k))))
            .with_fill_mode(rerun::components::FillMode::Solid),
    )?;
    let (lo, hi) = colour_range(sc);
    let mut colors = Vec::with_capacity(frames.len() * nd);
    let mut strips: Vec<Vec<[f32; 3]>> = Vec::with_capacity(frames.len() * 2);
    for (f, &j) in frames.iter().enumerate() {
        for &i in &nodes {
            colors.push(viridis((tr.field[j][i] - lo) / (hi - lo)));
        }
        for a0 in STRIPE_ANGLES {
            strips.push(
                nodes
                    .iter()
                    .enumerate()
                    .map(|(k, &i)| {
                        let a = a0 + scale * tw[f][i];
                        [STRIPE_RADIUS * a.cos() as f32, STRIPE_RADIUS * a.sin() as f32, z(k)]
                    })
                    .collect(),
            );
        }
    }
    let time = || TimeColumn::new_duration_secs(SIM_TIME, frames.iter().map(|&j| tr.field_t[j]));
    rec.send_columns(
        disks.as_str(),
        [time()],
        Cylinders3D::update_fields().with_colors(colors).columns(std::iter::repeat_n(nd, frames.len()))?,
    )?;
    let stripes = format!("{root}/stripes");
    rec.log_static(
        stripes.as_str(),
        &LineStrips3D::update_fields()
            .with_colors([Color::from_rgb(255, 255, 255), Color::from_rgb(255, 140, 60)])
            .with_radii([rerun::Radius::new_ui_points(2.5)]),
    )?;
    rec.send_columns(
        stripes.as_str(),
        [time()],
        LineStrips3D::update_fields().with_strips(strips).columns(std::iter::repeat_n(2, frames.len()))?,
    )?;

    // the untwisted stripe (thin, grey) and the axis
    let (ca, sa) = (STRIPE_ANGLES[0].cos() as f32, STRIPE_ANGLES[0].sin() as f32);
    let rr = STRIPE_RADIUS + 0.12;
    rec.log_static(
        format!("{root}/untwisted"),
        &LineStrips3D::new([vec![(rr * ca, rr * sa, -0.3f32), (rr * ca, rr * sa, DRAWN_LENGTH + 0.3)]])
            .with_colors([Color::from_rgb(150, 150, 150)])
            .with_radii([rerun::Radius::new_ui_points(1.0)]),
    )?;
    rec.log_static(
        format!("{root}/axis"),
        &LineStrips3D::new([vec![(0.0f32, 0.0f32, -0.8f32), (0.0, 0.0, DRAWN_LENGTH + 0.8)]])
            .with_colors([Color::from_rgb(160, 160, 160)]),
    )?;

    // the colour bar above the shaft, along z: lo at the motor side, hi at the load side
    const BAR: usize = 13;
    let (yb, z0, z1) = (DISK_RADIUS + 1.0, 0.2 * DRAWN_LENGTH, 0.8 * DRAWN_LENGTH);
    let zk = |k: usize| z0 + (z1 - z0) * k as f32 / (BAR - 1) as f32;
    rec.log_static(
        format!("{root}/colour_bar"),
        &Boxes3D::from_centers_and_half_sizes(
            (0..BAR).map(|k| (0.0f32, yb, zk(k))),
            (0..BAR).map(|_| (0.15f32, 0.12f32, 0.5 * (z1 - z0) / (BAR - 1) as f32)),
        )
        .with_colors((0..BAR).map(|k| viridis(k as f64 / (BAR - 1) as f64)))
        .with_fill_mode(rerun::components::FillMode::Solid),
    )?;
    let mid = 0.5 * (lo + hi);
    rec.log_static(
        format!("{root}/colour_bar/labels"),
        &Points3D::new([(0.0f32, yb + 0.35, zk(0)), (0.0, yb + 0.35, zk(BAR / 2)), (0.0, yb + 0.35, zk(BAR - 1))])
            .with_labels([
                format!("φ̇ = {} rad/s", fmt_num(lo)),
                format!("{} rad/s", fmt_num(mid)),
                format!("{} rad/s", fmt_num(hi)),
            ])
            .with_show_labels(true)
            .with_radii([rerun::Radius::new_ui_points(1.0)]),
    )?;
    let below = -DISK_RADIUS - 0.35;
    rec.log_static(
        format!("{root}/labels"),
        &Points3D::new([(0.0f32, below, 0.0f32), (0.0, below, DRAWN_LENGTH)])
            .with_labels([
                "motor, z = 0".to_string(),
                format!(
                    "load, z = {} m (drawn {} units); twist {}",
                    fmt_num(sc.plant.l),
                    fmt_num(DRAWN_LENGTH as f64),
                    fmt_scale(scale)
                ),
            ])
            .with_show_labels(true)
            .with_radii([rerun::Radius::new_ui_points(2.0)]),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twist_is_the_integral_of_the_speed_difference() {
        // node 1 turns 0.5 rad/s faster than the motor for 2 s, then as fast: θ₁ = 1.25 rad
        let t = vec![0.0, 1.0, 2.0, 3.0];
        let field = vec![vec![1.0, 1.5], vec![1.0, 1.5], vec![1.0, 1.5], vec![2.0, 2.0]];
        let tw = twists(&t, &field, &[0, 1, 2, 3]);
        assert_eq!(tw.iter().map(|v| v[0]).collect::<Vec<_>>(), vec![0.0; 4]);
        assert_eq!(tw.iter().map(|v| v[1]).collect::<Vec<_>>(), vec![0.0, 0.5, 1.0, 1.25]);
        // π/2 / 1.25 = 1.257: the round factor below is 1
        assert_eq!(twist_scale(&tw), 1.0);
        assert_eq!(twist_scale(&[vec![0.0, 0.0]]), 1.0);
    }

    #[test]
    fn the_twist_factor_is_round_and_draws_at_most_ninety_degrees() {
        for m in [1e-6, 3.3e-4, 0.01, 0.07, 0.5, 1.0, 3.0, 40.0] {
            let f = twist_scale(&[vec![0.0, m], vec![0.0, -0.5 * m]]);
            assert!(f * m <= MAX_DRAWN_TWIST * (1.0 + 1e-9), "{m}: {f}");
            assert!(f * m > MAX_DRAWN_TWIST / 2.5 * (1.0 - 1e-9), "{m}: {f} draws too little");
            let mant = f / 10f64.powf(f.log10().floor());
            assert!([1.0, 2.0, 5.0].iter().any(|k| (mant - k).abs() < 1e-9), "{m}: {f} is not round");
        }
        assert_eq!(twist_scale(&[vec![0.0, 0.01]]), 100.0);
        assert_eq!(fmt_scale(100.0), "×100");
        assert_eq!(fmt_scale(2e-5), "×2e-5");
    }

    #[test]
    fn colours_and_disks() {
        let sc = Scenario::paper();
        assert_eq!(colour_range(&sc), (-2.0, 4.0));
        assert_eq!(viridis(0.0), Color::from_rgb(68, 1, 84));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(disk_nodes(41).len(), 41);
        let d = disk_nodes(401);
        assert_eq!((d.len(), d[0], d[100]), (MAX_DISKS, 0, 400));
    }
}
