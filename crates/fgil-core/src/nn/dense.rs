//! A dense layer `y = W·x + b` with padded, kernel-ready storage.

use super::kernel::{
    gemv_f16, gemv_f16_rows, gemv_f32, gemv_f32_rows, padded, panel_index, Isa, Rows,
    WeightPrecision,
};

#[derive(Debug, Clone)]
enum Storage {
    F32(Vec<f32>),
    F16(Vec<u16>),
}

/// One fully connected layer, `out × in` as in PyTorch's `nn.Linear.weight`.
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    pub(crate) outputs: usize,
    cols: usize,
    weights: Storage,
    bias: Vec<f32>,
    /// Padded row-major f32 copy for the batched product, made on first use.
    row_major: std::sync::OnceLock<Vec<f32>>,
}

impl Dense {
    /// Packs a row-major `outputs × inputs` weight and its bias.
    pub(crate) fn new(
        weight: &[f32],
        bias: &[f32],
        outputs: usize,
        inputs: usize,
        precision: WeightPrecision,
    ) -> Self {
        let (rows, cols) = (padded(outputs), padded(inputs));
        let mut w = vec![0.0f32; rows * cols];
        for r in 0..outputs {
            for c in 0..inputs {
                w[panel_index(r, c, cols)] = weight[r * inputs + c];
            }
        }
        let mut b = vec![0.0f32; rows];
        b[..outputs].copy_from_slice(bias);
        let weights = match precision {
            WeightPrecision::F32 => Storage::F32(w),
            WeightPrecision::F16 => Storage::F16(
                w.iter()
                    .map(|&v| half::f16::from_f32(v).to_bits())
                    .collect(),
            ),
        };
        Self {
            outputs,
            cols,
            weights,
            bias: b,
            row_major: std::sync::OnceLock::new(),
        }
    }

    /// Padded input length.
    pub(crate) fn cols(&self) -> usize {
        self.cols
    }

    /// Padded output length.
    pub(crate) fn rows(&self) -> usize {
        self.bias.len()
    }

    /// `y = W·x + b` over padded buffers (`x.len() ≥ cols`, `y.len() == rows`).
    #[inline]
    pub(crate) fn apply(&self, isa: Isa, x: &[f32], y: &mut [f32]) {
        match &self.weights {
            Storage::F32(w) => gemv_f32(isa, w, self.cols, x, &self.bias, y),
            Storage::F16(w) => gemv_f16(isa, w, self.cols, x, &self.bias, y),
        }
    }

    /// [`Dense::apply`] on `rows.n` vectors at once, each bit-identical to `apply` alone; the
    /// weights stream through the cache once for all of them.
    pub(crate) fn apply_rows(&self, isa: Isa, rows: Rows<'_>) {
        match &self.weights {
            Storage::F32(w) => gemv_f32_rows(isa, w, self.cols, &self.bias, rows),
            Storage::F16(w) => gemv_f16_rows(isa, w, self.cols, &self.bias, rows),
        }
    }

    /// Bytes of weight storage.
    pub(crate) fn weight_bytes(&self) -> usize {
        match &self.weights {
            Storage::F32(w) => w.len() * 4,
            Storage::F16(w) => w.len() * 2,
        }
    }
}

impl Dense {
    /// Whether the weights are f32 (the batched product needs them).
    pub(crate) fn is_f32(&self) -> bool {
        matches!(self.weights, Storage::F32(_))
    }

    /// `Y = X·Wᵀ + b` for `n` rows of stride `stride` (f32 weights only; others are a no-op
    /// guarded by [`is_f32`](Self::is_f32)).
    pub(crate) fn apply_batch(&self, x: &[f32], stride: usize, n: usize, y: &mut [f32]) {
        let Storage::F32(panels) = &self.weights else {
            return;
        };
        let (rows, cols) = (self.rows(), self.cols);
        let w = self.row_major.get_or_init(|| {
            let mut w = vec![0.0; rows * cols];
            for r in 0..rows {
                for c in 0..cols {
                    w[r * cols + c] = panels[panel_index(r, c, cols)];
                }
            }
            w
        });
        for r in 0..n {
            y[r * stride..r * stride + rows].copy_from_slice(&self.bias);
        }
        // SAFETY: X is n × cols with row stride `stride`, Wᵀ is cols × rows read from the
        // row-major W (element (k, j) at j·cols + k), Y is n × rows with row stride `stride`;
        // all within the slices' bounds (stride ≥ max(rows, cols)).
        unsafe {
            matrixmultiply::sgemm(
                n,
                cols,
                rows,
                1.0,
                x.as_ptr(),
                stride as isize,
                1,
                w.as_ptr(),
                1,
                cols as isize,
                1.0,
                y.as_mut_ptr(),
                stride as isize,
                1,
            );
        }
    }
}
