//! The lower layer: the paper's MLP or the LSTM baseline, behind one `step`.

use crate::error::Result;
use crate::nn::Network;
use crate::nn::{Architecture, KernelOptions, Lstm, Mlp, PolicySpec, WeightFile};
use std::path::Path;

/// A network that maps the 35 inputs of one NN step to the 42 outputs.
#[derive(Debug, Clone)]
pub enum LowerLayer {
    /// Memoryless: every step is independent.
    Mlp(Mlp),
    /// Carries its internal state from step to step (the paper's baseline). Boxed: its
    /// state and weights are large next to an MLP, whose clone shares its weights.
    Lstm(Box<Lstm>),
}

impl LowerLayer {
    /// Reads a weight file and refuses it, before anything moves, unless it is what the
    /// runtime runs (`spec`: DOF order, vector orders, widths, NN period).
    pub fn load(path: impl AsRef<Path>, spec: &PolicySpec, options: KernelOptions) -> Result<Self> {
        let file = WeightFile::read(path)?;
        file.check(spec, None)?;
        Ok(match file.meta.architecture {
            Architecture::Mlp => LowerLayer::Mlp(Mlp::from_file(file, options)?),
            Architecture::Lstm => LowerLayer::Lstm(Box::new(Lstm::from_file(file, options)?)),
        })
    }

    /// One NN step in physical units; no allocation.
    pub fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        match self {
            LowerLayer::Mlp(m) => m.forward(x, y),
            LowerLayer::Lstm(l) => l.step(x, y),
        }
    }

    /// Which network.
    pub fn architecture(&self) -> Architecture {
        match self {
            LowerLayer::Mlp(_) => Architecture::Mlp,
            LowerLayer::Lstm(_) => Architecture::Lstm,
        }
    }

    /// The weight file's metadata.
    pub fn weights(&self) -> &WeightFile {
        match self {
            LowerLayer::Mlp(m) => m.weights(),
            LowerLayer::Lstm(l) => l.weights(),
        }
    }

    /// Clears the LSTM's state (no effect on the MLP).
    pub fn reset(&mut self) {
        if let LowerLayer::Lstm(l) = self {
            l.reset();
        }
    }
}
