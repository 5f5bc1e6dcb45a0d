//! The MLP's Jacobian `∂y/∂x` in physical units, for linearizing the learned loop.
//!
//! With `x̃ = S_x (x − μ_x)` (`S_x = diag(1/σ_x)`, zero on held inputs), `a_i = W_i h_{i−1} + b_i`,
//! `h_i = tanh(a_i)` (`h_0 = x̃`), `ỹ = W_L h_{L−1} + b_L`, `y = μ_y + S_y ỹ` (`S_y = diag(σ_y)`,
//! zero on held outputs):
//!
//! ```text
//! ∂y/∂x = S_y · W_L · D_{L−1} · W_{L−1} ⋯ D_1 · W_1 · S_x,     D_i = diag(1 − h_i²)
//! ```
//!
//! Computed in f64 from the stored f32 weights (so the linearization does not carry the
//! kernel's f32 rounding); an analysis tool, not real-time code: it allocates.

use super::{Architecture, WeightFile};
use crate::error::{CoreError, Result};
use nalgebra::{DMatrix, DVector};

/// The layers of an MLP weight file as f64 matrices.
#[derive(Debug, Clone)]
pub struct MlpJacobian {
    layers: Vec<(DMatrix<f64>, DVector<f64>)>,
    in_scale: DVector<f64>,
    in_mean: DVector<f64>,
    out_scale: DVector<f64>,
    out_mean: DVector<f64>,
}

impl MlpJacobian {
    /// The network of `file` (an MLP).
    pub fn new(file: &WeightFile) -> Result<Self> {
        let m = &file.meta;
        if m.architecture != Architecture::Mlp {
            return Err(CoreError::Weights {
                path: file.path.clone(),
                message: "the Jacobian is for an MLP (an LSTM has state)".into(),
            });
        }
        let mut layers = Vec::with_capacity(m.layer_sizes.len() - 1);
        for (i, p) in m.layer_sizes.windows(2).enumerate() {
            let w = file.tensor(&format!("mlp.{i}.weight"), &[p[1], p[0]])?;
            let b = file.tensor(&format!("mlp.{i}.bias"), &[p[1]])?;
            layers.push((
                DMatrix::from_row_iterator(p[1], p[0], w.iter().map(|&v| f64::from(v))),
                DVector::from_iterator(p[1], b.iter().map(|&v| f64::from(v))),
            ));
        }
        let n = &file.norm;
        let vec = |v: &[f32]| DVector::from_iterator(v.len(), v.iter().map(|&x| f64::from(x)));
        let mut in_scale = DVector::from_iterator(
            n.input_std.len(),
            n.input_std.iter().map(|&s| 1.0 / f64::from(s)),
        );
        let mut out_scale = vec(&n.output_std);
        m.channels
            .held_inputs
            .iter()
            .for_each(|&k| in_scale[k] = 0.0);
        m.channels
            .held_outputs
            .iter()
            .for_each(|&k| out_scale[k] = 0.0);
        Ok(Self {
            layers,
            in_scale,
            in_mean: vec(&n.input_mean),
            out_scale,
            out_mean: vec(&n.output_mean),
        })
    }

    /// The forward pass in f64: `y(x)`.
    pub fn forward(&self, x: &[f64]) -> Result<DVector<f64>> {
        Ok(self.forward_with_slopes(x)?.0)
    }

    /// `∂y/∂x` at `x` (output_dim × input_dim), physical units.
    pub fn jacobian(&self, x: &[f64]) -> Result<DMatrix<f64>> {
        let (_, slopes) = self.forward_with_slopes(x)?;
        let last = self.layers.len() - 1;
        let mut j = self.layers[last].0.clone();
        for i in (0..last).rev() {
            // j · D_i · W_i: scale j's columns by the tanh slopes, then through the layer.
            for (c, s) in slopes[i].iter().enumerate() {
                j.column_mut(c).scale_mut(*s);
            }
            j = &j * &self.layers[i].0;
        }
        for (c, s) in self.in_scale.iter().enumerate() {
            j.column_mut(c).scale_mut(*s);
        }
        for (r, s) in self.out_scale.iter().enumerate() {
            j.row_mut(r).scale_mut(*s);
        }
        Ok(j)
    }

    /// `y(x)` and every hidden layer's tanh slope `1 − h_i²`.
    fn forward_with_slopes(&self, x: &[f64]) -> Result<(DVector<f64>, Vec<DVector<f64>>)> {
        if x.len() != self.in_mean.len() || x.iter().any(|v| !v.is_finite()) {
            return Err(CoreError::Shape {
                what: "Jacobian input (finite)",
                expected: self.in_mean.len(),
                got: x.len(),
            });
        }
        let mut h = (DVector::from_column_slice(x) - &self.in_mean).component_mul(&self.in_scale);
        let mut slopes = Vec::with_capacity(self.layers.len() - 1);
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let a = w * &h + b;
            h = if i < last {
                let t = a.map(f64::tanh);
                slopes.push(t.map(|v| 1.0 - v * v));
                t
            } else {
                a
            };
        }
        Ok((&self.out_mean + h.component_mul(&self.out_scale), slopes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{KernelOptions, Mlp};

    fn fixture() -> WeightFile {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/nn_mlp.safetensors");
        WeightFile::read(p).unwrap()
    }

    /// The f64 forward pass is the kernel's (to f32 rounding), and the Jacobian is the central
    /// finite difference of the f64 forward pass.
    #[test]
    fn the_jacobian_matches_finite_differences_and_the_forward_the_kernel() {
        let file = fixture();
        let jac = MlpJacobian::new(&file).unwrap();
        let mut kernel = Mlp::from_file(file.clone(), KernelOptions::default()).unwrap();
        let n_in = file.meta.input_dim();
        let x: Vec<f64> = (0..n_in)
            .map(|i| {
                f64::from(file.norm.input_mean[i])
                    + f64::from(file.norm.input_std[i]) * (0.7 * i as f64).sin()
            })
            .collect();
        let xf: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let mut yk = vec![0.0f32; file.meta.output_dim()];
        kernel.forward(&xf, &mut yk).unwrap();
        let y = jac.forward(&x).unwrap();
        for (a, b) in y.iter().zip(&yk) {
            assert!(
                (a - f64::from(*b)).abs() <= 1e-4 * (1.0 + a.abs()),
                "{a} vs {b}"
            );
        }
        let j = jac.jacobian(&x).unwrap();
        for c in 0..n_in {
            let h = 1e-6 * f64::from(file.norm.input_std[c]);
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[c] += h;
            xm[c] -= h;
            let fd = (jac.forward(&xp).unwrap() - jac.forward(&xm).unwrap()) / (2.0 * h);
            for r in 0..fd.len() {
                let tol = 1e-6 * (1.0 + fd[r].abs()) + 1e-7 * j.column(c).amax();
                assert!(
                    (j[(r, c)] - fd[r]).abs() <= tol,
                    "({r}, {c}): {} vs {}",
                    j[(r, c)],
                    fd[r]
                );
            }
        }
    }
}
