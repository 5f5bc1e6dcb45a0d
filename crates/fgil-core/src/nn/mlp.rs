//! The paper's memoryless MLP: `x̃ → tanh(W_1 x̃ + b_1) → … → W_L h + b_L → ỹ`.

use super::dense::Dense;
use super::kernel::{padded, tanh_inplace, Isa, Rows, WeightPrecision};
use super::{
    check_input, check_output, scratch, Architecture, KernelOptions, PolicySpec, Scaler, WeightFile,
};
use crate::error::{CoreError, Result};
use std::path::Path;
use std::sync::Arc;

/// A multilayer perceptron with tanh after every layer but the last.
///
/// A clone shares the weights (`Arc`) and has buffers of its own: one network per runtime
/// costs kilobytes, not the weights' megabytes.
#[derive(Debug, Clone)]
pub struct Mlp {
    isa: Isa,
    layers: Arc<Vec<Dense>>,
    scaler: Scaler,
    buf_a: Vec<f32>,
    buf_b: Vec<f32>,
    /// The two activation buffers of [`Mlp::forward_rows`], `n × width` each, one after the
    /// other, grown to the largest batch seen.
    rows: Vec<f32>,
    file: Arc<WeightFile>,
}

/// Runs `layers` on the normalized input in the front of `a`; returns the normalized output.
fn run<'a>(
    layers: &[Dense],
    isa: Isa,
    mut a: &'a mut Vec<f32>,
    mut b: &'a mut Vec<f32>,
) -> &'a [f32] {
    let last = layers.len() - 1;
    for (i, layer) in layers.iter().enumerate() {
        let out = &mut b[..layer.rows()];
        layer.apply(isa, &a[..layer.cols()], out);
        if i < last {
            tanh_inplace(isa, out);
        }
        std::mem::swap(&mut a, &mut b);
    }
    &a[..layers[last].outputs]
}

impl Mlp {
    /// Reads `path`, refuses it unless it is an MLP matching `spec`, and builds the network.
    pub fn load(path: impl AsRef<Path>, spec: &PolicySpec, options: KernelOptions) -> Result<Self> {
        let file = WeightFile::read(path)?;
        file.check(spec, Some(Architecture::Mlp))?;
        Self::from_file(file, options)
    }

    /// Builds the network from an already read file (any layer sizes; no spec check).
    pub fn from_file(file: WeightFile, options: KernelOptions) -> Result<Self> {
        if file.meta.architecture != Architecture::Mlp {
            return Err(CoreError::Weights {
                path: file.path.clone(),
                message: "is not an MLP".into(),
            });
        }
        let sizes = file.meta.layer_sizes.clone();
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        for (i, pair) in sizes.windows(2).enumerate() {
            let (inputs, outputs) = (pair[0], pair[1]);
            let w = file.tensor(&format!("mlp.{i}.weight"), &[outputs, inputs])?;
            let b = file.tensor(&format!("mlp.{i}.bias"), &[outputs])?;
            layers.push(Dense::new(w, b, outputs, inputs, options.precision));
        }
        let width = sizes.iter().map(|&n| padded(n)).max().unwrap_or(0);
        let mut isa = Isa::select(options.choice);
        if options.precision == WeightPrecision::F16 && !isa.has_f16() {
            isa = Isa::Portable;
        }
        Ok(Self {
            isa,
            layers: Arc::new(layers),
            scaler: Scaler::new(&file.norm, &file.meta.channels),
            buf_a: scratch(width),
            buf_b: scratch(width),
            rows: Vec::new(),
            file: Arc::new(file),
        })
    }

    /// Bytes of weight storage (what each forward pass streams through the cache).
    pub fn weight_bytes(&self) -> usize {
        self.layers.iter().map(Dense::weight_bytes).sum()
    }

    /// Batch-1 forward pass in normalized units (`x̃ → ỹ`), no allocation.
    pub fn forward_normalized(&mut self, x_n: &[f32], y_n: &mut [f32]) -> Result<()> {
        check_input(x_n, self.file.meta.input_dim())?;
        check_output(y_n, self.file.meta.output_dim())?;
        self.buf_a.fill(0.0);
        self.buf_a[..x_n.len()].copy_from_slice(x_n);
        y_n.copy_from_slice(run(
            &self.layers,
            self.isa,
            &mut self.buf_a,
            &mut self.buf_b,
        ));
        Ok(())
    }

    /// Batch-1 forward pass in physical units (normalization inside), no allocation.
    pub fn forward(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        check_output(y, self.file.meta.output_dim())?;
        self.buf_a.fill(0.0);
        self.scaler.normalize_into(x, &mut self.buf_a)?;
        let y_n = run(&self.layers, self.isa, &mut self.buf_a, &mut self.buf_b);
        self.scaler.denormalize(y_n, y);
        Ok(())
    }

    /// [`Mlp::forward`] on `n` independent inputs at once (`xs` is `n × input_dim`, `ys`
    /// `n × output_dim`, row-major, physical units): every row's output is bit-identical to
    /// `forward` on that row alone (the same kernel and order of operations), and the weights
    /// stream through the cache once per call instead of once per row. What batched rollouts
    /// use. Allocates only when `n` exceeds every earlier call's.
    pub fn forward_rows(&mut self, xs: &[f32], ys: &mut [f32]) -> Result<()> {
        self.forward_many(xs, ys, |layer, isa, rows| layer.apply_rows(isa, rows))
    }

    /// Forward pass on `n` rows at once (`xs` is `n × input_dim`, row-major, physical units).
    ///
    /// f32 weights go through a cache-blocked matrix product (matrixmultiply); f16 weights
    /// through the batch-1 kernel row by row. Not bit-identical to [`Mlp::forward`] (another
    /// order of sums); allocates only when `n` exceeds every earlier call's.
    pub fn forward_batch(&mut self, xs: &[f32], ys: &mut [f32]) -> Result<()> {
        if !self.layers.iter().all(Dense::is_f32) {
            let (din, dout) = (self.file.meta.input_dim(), self.file.meta.output_dim());
            batch_rows(xs.len(), ys.len(), din, dout)?;
            for (x, y) in xs.chunks_exact(din).zip(ys.chunks_exact_mut(dout)) {
                self.forward(x, y)?;
            }
            return Ok(());
        }
        // Each layer makes its row-major copy for the product on first use (shared by clones).
        self.forward_many(xs, ys, |layer, _, r| {
            layer.apply_batch(r.xs, r.stride, r.n, r.ys);
        })
    }

    /// `n` rows through the layers: each normalized into its padded row of the activation
    /// buffers, `apply` from one buffer into the other per layer (tanh between), then
    /// denormalized. Allocates only when `n` exceeds every earlier call's.
    fn forward_many(
        &mut self,
        xs: &[f32],
        ys: &mut [f32],
        apply: impl Fn(&Dense, Isa, Rows<'_>),
    ) -> Result<()> {
        let (din, dout) = (self.file.meta.input_dim(), self.file.meta.output_dim());
        let n = batch_rows(xs.len(), ys.len(), din, dout)?;
        if n == 0 {
            return Ok(());
        }
        let width = self.buf_a.len();
        if self.rows.len() < 2 * n * width {
            self.rows.resize(2 * n * width, 0.0);
        }
        let (mut a, mut b) = self.rows.split_at_mut(n * width);
        for (r, x) in xs.chunks_exact(din).enumerate() {
            let row = &mut a[r * width..(r + 1) * width];
            row.fill(0.0);
            self.scaler
                .normalize_into(x, row)
                .map_err(|e| batch_error(e, r, din))?;
        }
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let rows = Rows {
                xs: &a[..n * width],
                ys: &mut b[..n * width],
                stride: width,
                n,
            };
            apply(layer, self.isa, rows);
            if i < last {
                for r in 0..n {
                    tanh_inplace(self.isa, &mut b[r * width..r * width + layer.rows()]);
                }
            }
            std::mem::swap(&mut a, &mut b);
        }
        for (r, y) in ys.chunks_exact_mut(dout).enumerate() {
            self.scaler.denormalize(&a[r * width..r * width + dout], y);
        }
        Ok(())
    }
}

/// The number of rows of a batch of `x_len` inputs and `y_len` outputs, or why they are not one.
fn batch_rows(x_len: usize, y_len: usize, din: usize, dout: usize) -> Result<usize> {
    if x_len % din != 0 {
        return Err(CoreError::Shape {
            what: "batch input (rows × input_dim)",
            expected: din,
            got: x_len % din,
        });
    }
    let n = x_len / din;
    if y_len != n * dout {
        return Err(CoreError::Shape {
            what: "batch output (rows × output_dim)",
            expected: n * dout,
            got: y_len,
        });
    }
    Ok(n)
}

/// A row's input error, its channel counted over the whole batch.
fn batch_error(e: CoreError, row: usize, din: usize) -> CoreError {
    match e {
        CoreError::NonFinite { channel, value, .. } => CoreError::NonFinite {
            block: "network",
            signal: "batch input",
            channel: row * din + channel,
            value,
        },
        other => other,
    }
}

impl super::Network for Mlp {
    fn weights(&self) -> &WeightFile {
        &self.file
    }

    fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        self.forward(x, y)
    }

    fn step_normalized(&mut self, x_n: &[f32], y_n: &mut [f32]) -> Result<()> {
        self.forward_normalized(x_n, y_n)
    }

    fn step_rows(&mut self, xs: &[f32], ys: &mut [f32]) -> Result<()> {
        self.forward_batch(xs, ys)
    }

    fn boxed_clone(&self) -> Box<dyn super::Network> {
        Box::new(self.clone())
    }

    fn as_mlp(&self) -> Option<&Mlp> {
        Some(self)
    }
}
