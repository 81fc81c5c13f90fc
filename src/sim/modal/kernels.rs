//! The per-mode loops of a step: the free responses at the stage points and at the
//! dense-output samples, and the step-end update of the modal coordinates. They are the
//! O(n) part of every step, so each is compiled for the baseline target and, on x86-64,
//! again with AVX2 (four lanes instead of SSE2's two), chosen at run time. Each lane computes
//! the same operations in the same order (no reduction is reordered, no mul-add is fused), so
//! both give the same bits.

use super::{END_INPUTS, STAGE_ROWS};

/// A function with a baseline and an AVX2 body (the same code), the AVX2 one taken when the
/// CPU has it.
macro_rules! avx2_dispatch {
    ($(#[$m:meta])* fn $name:ident / $wide:ident ( $($a:ident : $t:ty),* ) $body:block) => {
        $(#[$m])*
        pub(super) fn $name($($a: $t),*) {
            #[inline(always)]
            fn body($($a: $t),*) $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn $wide($($a: $t),*) {
                body($($a),*)
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above)
                return unsafe { $wide($($a),*) };
            }
            body($($a),*)
        }
    };
}

avx2_dispatch! {
    /// acc[q] += Σ_j Re(row_{j,q} z_j) for rows stored mode-major and split (re/im[j·w + q], w =
    /// acc.len()): the free responses at the dense-output samples, one pass over the modes.
    fn add_free_response / add_free_response_avx2(
        rows_re: &[f64], rows_im: &[f64], z_re: &[f64], z_im: &[f64], acc: &mut [f64]
    ) {
        let w = acc.len();
        for ((a, b), (zr, zi)) in rows_re.chunks_exact(w).zip(rows_im.chunks_exact(w)).zip(z_re.iter().zip(z_im)) {
            for q in 0..w {
                acc[q] += a[q] * zr - b[q] * zi;
            }
        }
    }
}

avx2_dispatch! {
    /// [`add_free_response`] for the [`STAGE_ROWS`] stage rows: the accumulators, a fixed
    /// dozen, stay in registers (the general one keeps them in memory, which is slower for
    /// these rows).
    fn add_stage_free_response / add_stage_free_response_avx2(
        rows_re: &[f64], rows_im: &[f64], z_re: &[f64], z_im: &[f64], out: &mut [f64; STAGE_ROWS]
    ) {
        let mut acc = [0.0f64; STAGE_ROWS];
        let rows = rows_re.chunks_exact(STAGE_ROWS).zip(rows_im.chunks_exact(STAGE_ROWS));
        for ((a, b), (zr, zi)) in rows.zip(z_re.iter().zip(z_im)) {
            for q in 0..STAGE_ROWS {
                acc[q] += a[q] * zr - b[q] * zi;
            }
        }
        for q in 0..STAGE_ROWS {
            out[q] += acc[q];
        }
    }
}

avx2_dispatch! {
    /// z ← e^{λh} z + Σ_q update_q inputs_q over [Re z; Im z] (`update` holds the
    /// [`END_INPUTS`] inputs' rows, each 2·K long, real parts then imaginary): the step-end
    /// update, one pass over the modes.
    fn advance_modes / advance_modes_avx2(
        update: &[f64],
        exp_re: &[f64],
        exp_im: &[f64],
        inputs: &[f64; END_INPUTS],
        z_re: &mut [f64],
        z_im: &mut [f64]
    ) {
        let modes = z_re.len();
        let rows: [&[f64]; END_INPUTS] = std::array::from_fn(|q| &update[q * 2 * modes..(q + 1) * 2 * modes]);
        let (exp_re, exp_im, z_im) = (&exp_re[..modes], &exp_im[..modes], &mut z_im[..modes]);
        for j in 0..modes {
            let (a, b) = (z_re[j], z_im[j]);
            let mut nr = exp_re[j] * a - exp_im[j] * b;
            let mut ni = exp_re[j] * b + exp_im[j] * a;
            for q in 0..END_INPUTS {
                nr += rows[q][j] * inputs[q];
                ni += rows[q][modes + j] * inputs[q];
            }
            z_re[j] = nr;
            z_im[j] = ni;
        }
    }
}
