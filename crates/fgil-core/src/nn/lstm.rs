//! The stacked-LSTM baseline: `L` LSTM layers of width `H` and a linear head, with state.
//!
//! Per layer `l`, with input `x^l_k` (`x̃_k` for the first layer, `h^{l−1}_k` after), as
//! PyTorch's `nn.LSTM` computes it (gates i, f, g, o):
//!
//! ```text
//! [i; f; g; o] = W_ih x^l_k + b_ih + W_hh h^l_{k−1} + b_hh
//! c^l_k = σ(f) ⊙ c^l_{k−1} + σ(i) ⊙ tanh(g),     h^l_k = σ(o) ⊙ tanh(c^l_k)
//! ỹ_k = W_head h^L_k + b_head
//! ```
//!
//! The state `(h, c)` is carried across [`Lstm::step`] calls until [`Lstm::reset`].

use super::dense::Dense;
use super::kernel::{padded, sigmoid_inplace, tanh_inplace, Isa, WeightPrecision};
use super::{
    check_input, check_output, scratch, Architecture, KernelOptions, PolicySpec, Scaler, WeightFile,
};
use crate::error::{CoreError, Result};
use std::path::Path;

#[derive(Debug, Clone)]
struct Layer {
    /// `[W_ih | W_hh]`, `4H × (in + H)`, bias `b_ih + b_hh`.
    gates: Dense,
    inputs: usize,
    /// `[x^l | h^l_{k−1} | 0…]`: the layer's input and, in place, its hidden state.
    input_and_h: Vec<f32>,
    c: Vec<f32>,
}

/// Stacked LSTM with a linear head.
#[derive(Debug, Clone)]
pub struct Lstm {
    isa: Isa,
    hidden: usize,
    layers: Vec<Layer>,
    head: Dense,
    scaler: Scaler,
    gates_buf: Vec<f32>,
    tanh_c: Vec<f32>,
    head_in: Vec<f32>,
    out_buf: Vec<f32>,
    file: WeightFile,
}

impl Lstm {
    /// Reads `path`, refuses it unless it is an LSTM matching `spec`, and builds the network.
    pub fn load(path: impl AsRef<Path>, spec: &PolicySpec, options: KernelOptions) -> Result<Self> {
        let file = WeightFile::read(path)?;
        file.check(spec, Some(Architecture::Lstm))?;
        Self::from_file(file, options)
    }

    /// Builds the network from an already read file. `layer_sizes` is
    /// `[input, H, …, H, output]` with one `H` per LSTM layer.
    pub fn from_file(file: WeightFile, options: KernelOptions) -> Result<Self> {
        let fail = |m: String| CoreError::Weights {
            path: file.path.clone(),
            message: m,
        };
        if file.meta.architecture != Architecture::Lstm {
            return Err(fail("is not an LSTM".into()));
        }
        let sizes = &file.meta.layer_sizes;
        if sizes.len() < 3 || sizes[1..sizes.len() - 1].iter().any(|&h| h != sizes[1]) {
            return Err(fail(format!(
                "LSTM layer_sizes {sizes:?} must be [input, H, …, H, output] with equal H"
            )));
        }
        let (hidden, n_layers, output) = (sizes[1], sizes.len() - 2, sizes[sizes.len() - 1]);
        let mut layers = Vec::with_capacity(n_layers);
        for l in 0..n_layers {
            let inputs = if l == 0 { sizes[0] } else { hidden };
            let w_ih = file.tensor(&format!("lstm.weight_ih_l{l}"), &[4 * hidden, inputs])?;
            let w_hh = file.tensor(&format!("lstm.weight_hh_l{l}"), &[4 * hidden, hidden])?;
            let b_ih = file.tensor(&format!("lstm.bias_ih_l{l}"), &[4 * hidden])?;
            let b_hh = file.tensor(&format!("lstm.bias_hh_l{l}"), &[4 * hidden])?;
            let cols = inputs + hidden;
            let mut w = Vec::with_capacity(4 * hidden * cols);
            for r in 0..4 * hidden {
                w.extend_from_slice(&w_ih[r * inputs..(r + 1) * inputs]);
                w.extend_from_slice(&w_hh[r * hidden..(r + 1) * hidden]);
            }
            let b: Vec<f32> = b_ih.iter().zip(b_hh).map(|(a, b)| a + b).collect();
            let gates = Dense::new(&w, &b, 4 * hidden, cols, options.precision);
            layers.push(Layer {
                input_and_h: scratch(cols),
                gates,
                inputs,
                c: vec![0.0; hidden],
            });
        }
        let head = Dense::new(
            file.tensor("head.weight", &[output, hidden])?,
            file.tensor("head.bias", &[output])?,
            output,
            hidden,
            options.precision,
        );
        let mut isa = Isa::select(options.choice);
        if options.precision == WeightPrecision::F16 && !isa.has_f16() {
            isa = Isa::Portable;
        }
        Ok(Self {
            isa,
            hidden,
            gates_buf: scratch(4 * hidden),
            tanh_c: vec![0.0; hidden],
            head_in: scratch(hidden),
            out_buf: vec![0.0; padded(output)],
            scaler: Scaler::new(&file.norm, &file.meta.channels),
            layers,
            head,
            file,
        })
    }

    /// Zeroes `h` and `c` of every layer.
    pub fn reset(&mut self) {
        for layer in &mut self.layers {
            layer.input_and_h.fill(0.0);
            layer.c.fill(0.0);
        }
    }

    /// One time step on the normalized input already in the first layer's buffer.
    fn run(&mut self) -> &[f32] {
        let (h, isa) = (self.hidden, self.isa);
        for l in 0..self.layers.len() {
            let layer = &mut self.layers[l];
            let gates = &mut self.gates_buf[..layer.gates.rows()];
            layer.gates.apply(isa, &layer.input_and_h, gates);
            let (i_f, g_o) = gates.split_at_mut(2 * h);
            let (g, o) = g_o.split_at_mut(h);
            sigmoid_inplace(isa, i_f);
            sigmoid_inplace(isa, &mut o[..h]);
            tanh_inplace(isa, g);
            let (i, f) = i_f.split_at(h);
            for k in 0..h {
                layer.c[k] = f[k] * layer.c[k] + i[k] * g[k];
            }
            self.tanh_c.copy_from_slice(&layer.c);
            tanh_inplace(isa, &mut self.tanh_c);
            let start = layer.inputs;
            for k in 0..h {
                layer.input_and_h[start + k] = o[k] * self.tanh_c[k];
            }
            // This step's h^l is the next layer's input (or the head's).
            let (done, rest) = self.layers.split_at_mut(l + 1);
            let h_now = &done[l].input_and_h[start..start + h];
            match rest.first_mut() {
                Some(next) => next.input_and_h[..h].copy_from_slice(h_now),
                None => self.head_in[..h].copy_from_slice(h_now),
            }
        }
        self.head.apply(isa, &self.head_in, &mut self.out_buf);
        &self.out_buf[..self.head.outputs]
    }

    /// One step in normalized units, state carried; no allocation.
    pub fn step_normalized(&mut self, x_n: &[f32], y_n: &mut [f32]) -> Result<()> {
        check_input(x_n, self.file.meta.input_dim())?;
        check_output(y_n, self.file.meta.output_dim())?;
        self.layers[0].input_and_h[..x_n.len()].copy_from_slice(x_n);
        y_n.copy_from_slice(self.run());
        Ok(())
    }

    /// One step in physical units (normalization inside), state carried; no allocation.
    pub fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        check_output(y, self.file.meta.output_dim())?;
        let d = self.file.meta.input_dim();
        self.scaler
            .normalize_into(x, &mut self.layers[0].input_and_h[..d])?;
        self.run();
        let Self {
            scaler,
            out_buf,
            head,
            ..
        } = self;
        scaler.denormalize(&out_buf[..head.outputs], y);
        Ok(())
    }

    /// Runs a whole sequence (`T × input_dim` → `T × output_dim`) from the current state.
    pub fn forward_sequence(&mut self, xs: &[f32], ys: &mut [f32]) -> Result<()> {
        let (din, dout) = (self.file.meta.input_dim(), self.file.meta.output_dim());
        if xs.len() % din != 0 || ys.len() != xs.len() / din * dout {
            return Err(CoreError::Shape {
                what: "sequence output (T × output_dim)",
                expected: xs.len() / din * dout,
                got: ys.len(),
            });
        }
        for (x, y) in xs.chunks_exact(din).zip(ys.chunks_exact_mut(dout)) {
            self.step(x, y)?;
        }
        Ok(())
    }
}

impl super::Network for Lstm {
    fn weights(&self) -> &WeightFile {
        &self.file
    }

    fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        Lstm::step(self, x, y)
    }

    fn step_normalized(&mut self, x_n: &[f32], y_n: &mut [f32]) -> Result<()> {
        Lstm::step_normalized(self, x_n, y_n)
    }

    fn reset(&mut self) {
        Lstm::reset(self);
    }

    fn boxed_clone(&self) -> Box<dyn super::Network> {
        Box::new(self.clone())
    }
}
