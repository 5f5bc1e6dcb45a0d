//! Inference kernels of the lower layer: the paper's MLP and the stacked-LSTM baseline.
//!
//! Both read a [`WeightFile`] (safetensors + metadata), are `f32`, normalize inside, and run
//! batch 1 without allocating: every buffer is sized when the network is built.

mod dense;
pub mod jacobian;
pub mod kernel;
mod lstm;
mod mlp;
pub mod weights;

pub use kernel::{KernelChoice, WeightPrecision};

/// A network of the lower layer: `y_k = f(x_k; s_k)`, `s_{k+1} = g(x_k; s_k)` per NN step, the
/// state `s` empty for a memoryless network (the paper's MLP) and carried for a recurrent one
/// (the LSTM baseline). The runtime, the batched rollouts and Python step any network through
/// it; a new architecture implements it (and its weight file's `architecture`).
pub trait Network: Send + Sync + std::fmt::Debug {
    /// The file the network came from (metadata, normalization).
    fn weights(&self) -> &WeightFile;

    /// Input width.
    fn input_dim(&self) -> usize {
        self.weights().meta.input_dim()
    }

    /// Output width.
    fn output_dim(&self) -> usize {
        self.weights().meta.output_dim()
    }

    /// Which network (the weight file's `architecture`).
    fn architecture(&self) -> Architecture {
        self.weights().meta.architecture
    }

    /// One NN step in physical units (normalization inside); no allocation.
    fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()>;

    /// One NN step in the network's normalized units (`x̃ → ỹ`).
    fn step_normalized(&mut self, x_n: &[f32], y_n: &mut [f32]) -> Result<()>;

    /// `n` rows in physical units (`xs` is `n × input_dim`, row-major): for a memoryless
    /// network independent rows, for a recurrent one a sequence carrying the state.
    fn step_rows(&mut self, xs: &[f32], ys: &mut [f32]) -> Result<()> {
        let (din, dout) = (self.input_dim(), self.output_dim());
        if xs.len() % din != 0 || ys.len() != xs.len() / din * dout {
            return Err(CoreError::Shape {
                what: "rows of the output (n × output_dim)",
                expected: xs.len() / din * dout,
                got: ys.len(),
            });
        }
        for (x, y) in xs.chunks_exact(din).zip(ys.chunks_exact_mut(dout)) {
            self.step(x, y)?;
        }
        Ok(())
    }

    /// Clears the state carried from step to step (none in a memoryless network).
    fn reset(&mut self) {}

    /// A copy behind a new box (each run of a batch steps its own network).
    fn boxed_clone(&self) -> Box<dyn Network>;

    /// The memoryless MLP, when the rows of many runs may share one forward (batched
    /// rollouts, bit-identical to batch-1 steps); `None` for a network with state.
    fn as_mlp(&self) -> Option<&Mlp> {
        None
    }
}
pub use lstm::Lstm;
pub use mlp::Mlp;
pub use weights::{
    Architecture, ChannelHandling, ModelMeta, Normalization, PolicySpec, StdFloor, WeightFile,
};

use crate::error::{CoreError, Result};
use kernel::padded;

/// How to build a network from its weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KernelOptions {
    /// Which implementation runs.
    pub choice: KernelChoice,
    /// Weight storage.
    pub precision: WeightPrecision,
}

/// Normalization in multiply-ready form. A held channel has a zero factor: a held input is
/// fed as its mean (x̃ = 0), a held output is its mean.
#[derive(Debug, Clone)]
pub(crate) struct Scaler {
    in_mean: Vec<f32>,
    in_inv_std: Vec<f32>,
    out_mean: Vec<f32>,
    out_std: Vec<f32>,
}

impl Scaler {
    pub(crate) fn new(n: &Normalization, channels: &ChannelHandling) -> Self {
        let mut in_inv_std: Vec<f32> = n.input_std.iter().map(|s| 1.0 / s).collect();
        let mut out_std = n.output_std.clone();
        channels
            .held_inputs
            .iter()
            .for_each(|&k| in_inv_std[k] = 0.0);
        channels.held_outputs.iter().for_each(|&k| out_std[k] = 0.0);
        Self {
            in_mean: n.input_mean.clone(),
            in_inv_std,
            out_mean: n.output_mean.clone(),
            out_std,
        }
    }

    /// Writes `(x − μ)/σ` into the front of `dst`; refuses non-finite input.
    pub(crate) fn normalize_into(&self, x: &[f32], dst: &mut [f32]) -> Result<()> {
        check_input(x, self.in_mean.len())?;
        for i in 0..x.len() {
            dst[i] = (x[i] - self.in_mean[i]) * self.in_inv_std[i];
        }
        Ok(())
    }

    /// Writes `μ + σ·ỹ`.
    pub(crate) fn denormalize(&self, y_n: &[f32], y: &mut [f32]) {
        for i in 0..y.len() {
            y[i] = self.out_mean[i] + self.out_std[i] * y_n[i];
        }
    }
}

/// Checks a network input for length and finiteness.
pub(crate) fn check_input(x: &[f32], expected: usize) -> Result<()> {
    if x.len() != expected {
        return Err(CoreError::Shape {
            what: "network input",
            expected,
            got: x.len(),
        });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(channel) => Err(CoreError::NonFinite {
            block: "network",
            signal: "input",
            channel,
            value: f64::from(x[channel]),
        }),
        None => Ok(()),
    }
}

pub(crate) fn check_output(y: &[f32], expected: usize) -> Result<()> {
    if y.len() == expected {
        Ok(())
    } else {
        Err(CoreError::Shape {
            what: "network output",
            expected,
            got: y.len(),
        })
    }
}

pub(crate) fn scratch(n: usize) -> Vec<f32> {
    vec![0.0; padded(n)]
}

#[cfg(test)]
pub(crate) mod tests;
