//! Matrix–vector kernels and the vectorized tanh used by the networks.
//!
//! Weights are `rows × cols`, both padded to a multiple of [`LANES`] with zeros, and stored in
//! *panels*: for each block of 8 rows, the 8 × 8 tiles of successive column chunks follow each
//! other (tile = 8 rows of 8 columns, row-major). A gemv then reads the weights as one linear
//! stream, which the hardware prefetcher follows (the paper's f32 MLP, 3.3 MB, does not fit a
//! 2 MB L2, so the stream bandwidth bounds it). On x86-64 with AVX2 and FMA (detected at run
//! time) the kernels are hand-vectorized; elsewhere a portable scalar loop runs.

/// SIMD width in f32 lanes, and the padding unit of rows and columns.
pub const LANES: usize = 8;

/// Rounds `n` up to a multiple of [`LANES`].
pub const fn padded(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// Which implementation runs the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KernelChoice {
    /// AVX2+FMA where the CPU has it, else portable.
    #[default]
    Auto,
    /// Always the portable scalar loops (libm tanh).
    Portable,
}

/// Weight storage of a layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WeightPrecision {
    /// f32 weights (exact with PyTorch within rounding).
    #[default]
    F32,
    /// f16 weights, f32 activations and accumulation: half the memory traffic, weights
    /// rounded to 11 significant bits (see `docs/benchmarks.md` for the measured error).
    F16,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2Fma,
    #[cfg(target_arch = "x86_64")]
    Avx2FmaF16c,
}

impl Isa {
    pub(crate) fn select(choice: KernelChoice) -> Self {
        #[cfg(target_arch = "x86_64")]
        if choice == KernelChoice::Auto
            && is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
        {
            return if is_x86_feature_detected!("f16c") {
                Isa::Avx2FmaF16c
            } else {
                Isa::Avx2Fma
            };
        }
        let _ = choice;
        Isa::Portable
    }

    pub(crate) fn has_f16(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self == Isa::Avx2FmaF16c {
            return true;
        }
        false
    }
}

/// Index of element `(r, c)` in the panel layout of a matrix with `cols` (padded) columns.
#[inline]
pub(crate) fn panel_index(r: usize, c: usize, cols: usize) -> usize {
    ((r / LANES) * (cols / LANES) + c / LANES) * LANES * LANES + (r % LANES) * LANES + c % LANES
}

/// `n` input vectors of a batch: `xs` holds vector `j` at `j·stride..j·stride + cols`, and
/// `ys` gets its `rows` outputs at `j·stride`.
#[derive(Debug)]
pub(crate) struct Rows<'a> {
    pub(crate) xs: &'a [f32],
    pub(crate) ys: &'a mut [f32],
    pub(crate) stride: usize,
    pub(crate) n: usize,
}

impl<'a> Rows<'a> {
    /// One vector: `xs` in, `ys` out.
    fn one(xs: &'a [f32], ys: &'a mut [f32]) -> Self {
        let stride = xs.len().max(ys.len());
        Self {
            xs,
            ys,
            stride,
            n: 1,
        }
    }

    fn check(&self, rows: usize, cols: usize) {
        assert!(
            cols % LANES == 0
                && rows % LANES == 0
                && self.stride >= rows.max(cols)
                && self.n.saturating_sub(1) * self.stride + cols <= self.xs.len()
                && self.n.saturating_sub(1) * self.stride + rows <= self.ys.len(),
            "gemv: buffers too small for {} vectors of {cols} → {rows}",
            self.n
        );
    }
}

/// `y = W·x + b` for padded f32 `W` (`rows × cols`, panels), `x` (`cols`), `b` and `y` (`rows`).
pub(crate) fn gemv_f32(isa: Isa, w: &[f32], cols: usize, x: &[f32], b: &[f32], y: &mut [f32]) {
    gemv_f32_rows(isa, w, cols, b, Rows::one(x, y));
}

/// [`gemv_f32`] for each of `rows.n` vectors, each bit-identical to a single call.
pub(crate) fn gemv_f32_rows(isa: Isa, w: &[f32], cols: usize, b: &[f32], rows: Rows<'_>) {
    rows.check(b.len(), cols);
    assert_eq!(w.len(), b.len() * cols, "gemv: weights are not rows × cols");
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the ISA was detected at run time; the slice lengths are checked above.
        Isa::Avx2Fma | Isa::Avx2FmaF16c => unsafe {
            x86::gemv_f32(
                w,
                cols,
                (rows.xs, rows.stride),
                b,
                (rows.ys, rows.stride),
                rows.n,
            )
        },
        Isa::Portable => portable_rows(b, rows, |r, c| w[panel_index(r, c, cols)], cols),
    }
}

/// The portable kernel: one dot product per output, vector by vector.
fn portable_rows(b: &[f32], rows: Rows<'_>, weight: impl Fn(usize, usize) -> f32, cols: usize) {
    for j in 0..rows.n {
        let x = &rows.xs[j * rows.stride..j * rows.stride + cols];
        let y = &mut rows.ys[j * rows.stride..j * rows.stride + b.len()];
        for (r, out) in y.iter_mut().enumerate() {
            *out = b[r] + (0..cols).map(|c| weight(r, c) * x[c]).sum::<f32>();
        }
    }
}

/// `y = W·x + b` with `W` stored as IEEE f16 bit patterns.
pub(crate) fn gemv_f16(isa: Isa, w: &[u16], cols: usize, x: &[f32], b: &[f32], y: &mut [f32]) {
    gemv_f16_rows(isa, w, cols, b, Rows::one(x, y));
}

/// [`gemv_f16`] for each of `rows.n` vectors, each bit-identical to a single call.
pub(crate) fn gemv_f16_rows(isa: Isa, w: &[u16], cols: usize, b: &[f32], rows: Rows<'_>) {
    rows.check(b.len(), cols);
    assert_eq!(w.len(), b.len() * cols, "gemv: weights are not rows × cols");
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: F16C was detected at run time; the slice lengths are checked above.
        Isa::Avx2FmaF16c => unsafe {
            x86::gemv_f16(
                w,
                cols,
                (rows.xs, rows.stride),
                b,
                (rows.ys, rows.stride),
                rows.n,
            )
        },
        _ => portable_rows(
            b,
            rows,
            |r, c| half::f16::from_bits(w[panel_index(r, c, cols)]).to_f32(),
            cols,
        ),
    }
}

/// In-place `tanh` on a slice whose length is a multiple of [`LANES`].
pub(crate) fn tanh_inplace(isa: Isa, v: &mut [f32]) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 and FMA were detected at run time.
        Isa::Avx2Fma | Isa::Avx2FmaF16c => unsafe { x86::tanh_inplace(v) },
        Isa::Portable => v.iter_mut().for_each(|x| *x = x.tanh()),
    }
}

/// In-place logistic sigmoid `σ(x) = (1 + tanh(x/2))/2`.
pub(crate) fn sigmoid_inplace(isa: Isa, v: &mut [f32]) {
    v.iter_mut().for_each(|x| *x *= 0.5);
    tanh_inplace(isa, v);
    v.iter_mut().for_each(|x| *x = 0.5 * *x + 0.5);
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// Sums each of eight accumulators into one lane of the result.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn reduce8(a: [__m256; 8]) -> __m256 {
        let s01 = _mm256_hadd_ps(a[0], a[1]);
        let s23 = _mm256_hadd_ps(a[2], a[3]);
        let s45 = _mm256_hadd_ps(a[4], a[5]);
        let s67 = _mm256_hadd_ps(a[6], a[7]);
        let s0123 = _mm256_hadd_ps(s01, s23);
        let s4567 = _mm256_hadd_ps(s45, s67);
        let lo = _mm256_permute2f128_ps(s0123, s4567, 0x20);
        let hi = _mm256_permute2f128_ps(s0123, s4567, 0x31);
        _mm256_add_ps(lo, hi)
    }

    /// A gemv kernel over the panel layout: eight rows at a time, one accumulator per row
    /// (eight independent FMA chains), the weights read as one stream of 8 × 8 tiles; `$load`
    /// turns eight stored weights into eight f32. One body for every weight precision, so the
    /// kernels differ only in the load and in the target features it needs.
    ///
    /// `n` input vectors (`xs`, row stride `xstride`) go through each panel of eight rows
    /// before the next panel: the panel (8 × cols weights, 12.8 KB for 400 columns) is read
    /// from memory once and from L1 for the other vectors, and every vector's arithmetic is
    /// exactly that of `n = 1` (same FMA chains, same order), so a batch is bit-identical to
    /// its rows run one by one.
    macro_rules! panel_gemv {
        ($(#[$doc:meta])* $name:ident, $ty:ty, $features:literal, $load:ident) => {
            $(#[$doc])*
            #[target_feature(enable = $features)]
            #[allow(clippy::too_many_arguments)]
            pub(super) unsafe fn $name(
                w: &[$ty],
                cols: usize,
                (xs, xstride): (&[f32], usize),
                b: &[f32],
                (ys, ystride): (&mut [f32], usize),
                n: usize,
            ) {
                let rows = b.len();
                let wp = w.as_ptr();
                for r0 in (0..rows).step_by(LANES) {
                    let panel = unsafe { wp.add(r0 * cols) };
                    let bias = unsafe { _mm256_loadu_ps(b.as_ptr().add(r0)) };
                    for j in 0..n {
                        let xp = unsafe { xs.as_ptr().add(j * xstride) };
                        let mut acc = [_mm256_setzero_ps(); 8];
                        for c in (0..cols).step_by(LANES) {
                            // SAFETY: the panel of rows r0..r0+8 holds cols/8 tiles of 64
                            // weights; vector j holds cols inputs from j·xstride.
                            let xv = unsafe { _mm256_loadu_ps(xp.add(c)) };
                            let tile = unsafe { panel.add(c * LANES) };
                            for (k, a) in acc.iter_mut().enumerate() {
                                let wv = unsafe { $load(tile.add(k * LANES)) };
                                *a = _mm256_fmadd_ps(wv, xv, *a);
                            }
                        }
                        let sums = _mm256_add_ps(reduce8(acc), bias);
                        let yp = unsafe { ys.as_mut_ptr().add(j * ystride + r0) };
                        unsafe { _mm256_storeu_ps(yp, sums) };
                    }
                }
            }
        };
    }

    // The loads are functions with the kernel's target features, not closures: a closure
    // inherits its caller's target features only from Rust 1.86 (the MSRV is 1.85).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load_f32(p: *const f32) -> __m256 {
        // SAFETY: the caller reads eight floats inside the panel.
        unsafe { _mm256_loadu_ps(p) }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma,f16c")]
    unsafe fn load_f16(p: *const u16) -> __m256 {
        // SAFETY: the caller reads eight f16 (16 bytes) inside the panel.
        unsafe { _mm256_cvtph_ps(_mm_loadu_si128(p.cast())) }
    }

    panel_gemv!(
        /// f32 weights.
        gemv_f32,
        f32,
        "avx2,fma",
        load_f32
    );

    panel_gemv!(
        /// f16 weights (eight f16 are 16 bytes), converted by F16C.
        gemv_f16,
        u16,
        "avx2,fma,f16c",
        load_f16
    );

    /// `e^y` for `y ≤ 0`: `y = n·ln2 + r`, `|r| ≤ ln2/2`, degree-7 Taylor polynomial of `e^r`
    /// (truncation < 6e-9 relative), scaled by `2^n` through the exponent bits.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn exp_nonpositive(y: __m256) -> __m256 {
        let y = _mm256_max_ps(y, _mm256_set1_ps(-87.0));
        let n = _mm256_round_ps(
            _mm256_mul_ps(y, _mm256_set1_ps(std::f32::consts::LOG2_E)),
            _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC,
        );
        // Cody–Waite: ln2 = 0.693359375 − 2.12194440e-4, the first part exact in few bits so
        // n·0.693359375 has no rounding error.
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693_359_4), y);
        let r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.121_944_4e-4), r);
        let mut p = _mm256_set1_ps(1.0 / 5040.0);
        for c in [
            1.0 / 720.0,
            1.0 / 120.0,
            1.0 / 24.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
        ] {
            p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
        }
        let bits = _mm256_slli_epi32(
            _mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)),
            23,
        );
        _mm256_mul_ps(p, _mm256_castsi256_ps(bits))
    }

    /// `tanh x = sign(x)·(1 − t)/(1 + t)`, `t = e^{−2|x|}`; absolute error ≲ 1.5e-7.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn tanh8(x: __m256) -> __m256 {
        let sign = _mm256_and_ps(x, _mm256_set1_ps(-0.0));
        let ax = _mm256_andnot_ps(_mm256_set1_ps(-0.0), x);
        let t = exp_nonpositive(_mm256_mul_ps(ax, _mm256_set1_ps(-2.0)));
        let one = _mm256_set1_ps(1.0);
        let v = _mm256_div_ps(_mm256_sub_ps(one, t), _mm256_add_ps(one, t));
        _mm256_or_ps(v, sign)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn tanh_inplace(v: &mut [f32]) {
        for chunk in v.chunks_exact_mut(LANES) {
            // SAFETY: a chunk is exactly 8 f32.
            unsafe { _mm256_storeu_ps(chunk.as_mut_ptr(), tanh8(_mm256_loadu_ps(chunk.as_ptr()))) };
        }
        let rest = v.chunks_exact_mut(LANES).into_remainder();
        rest.iter_mut().for_each(|x| *x = x.tanh());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_tanh_is_accurate_everywhere() {
        let isa = Isa::select(KernelChoice::Auto);
        let mut xs: Vec<f32> = (-200_000..=200_000).map(|i| i as f32 * 1e-4).collect();
        xs.extend([
            -100.0,
            -30.0,
            30.0,
            100.0,
            f32::MIN_POSITIVE,
            -0.0,
            0.0,
            1e-30,
        ]);
        xs.resize(padded(xs.len()), 0.5);
        let mut ys = xs.clone();
        tanh_inplace(isa, &mut ys);
        let worst = xs
            .iter()
            .zip(&ys)
            .map(|(&x, &y)| (f64::from(x).tanh() - f64::from(y)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-7, "{isa:?}: max |error| {worst}");
        assert!(ys.iter().all(|y| y.abs() <= 1.0));
    }

    #[test]
    fn gemv_matches_a_plain_dot_product() {
        let (rows, cols) = (24, 40);
        let dense: Vec<f32> = (0..rows * cols)
            .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
            .collect();
        let mut w = vec![0.0; rows * cols];
        for r in 0..rows {
            for c in 0..cols {
                w[panel_index(r, c, cols)] = dense[r * cols + c];
            }
        }
        let x: Vec<f32> = (0..cols).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..rows).map(|i| i as f32 * 0.01).collect();
        for choice in [KernelChoice::Auto, KernelChoice::Portable] {
            let isa = Isa::select(choice);
            let mut y = vec![0.0; rows];
            gemv_f32(isa, &w, cols, &x, &b, &mut y);
            let wh: Vec<u16> = w
                .iter()
                .map(|&v| half::f16::from_f32(v).to_bits())
                .collect();
            let mut yh = vec![0.0; rows];
            gemv_f16(isa, &wh, cols, &x, &b, &mut yh);
            for r in 0..rows {
                let exact: f64 = f64::from(b[r])
                    + (0..cols)
                        .map(|c| f64::from(dense[r * cols + c]) * f64::from(x[c]))
                        .sum::<f64>();
                assert!((f64::from(y[r]) - exact).abs() < 1e-5, "{choice:?} row {r}");
                assert!(
                    (f64::from(yh[r]) - exact).abs() < 1e-2,
                    "{choice:?} f16 row {r}"
                );
            }
        }
    }
}
