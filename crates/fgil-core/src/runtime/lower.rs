//! The lower layer: any [`Network`] (the paper's MLP, the LSTM baseline) behind one `step`.

use crate::error::Result;
use crate::nn::Network;
use crate::nn::{Architecture, KernelOptions, Lstm, Mlp, PolicySpec, WeightFile};
use std::path::Path;

/// The network that maps the inputs of one NN step to its outputs (the paper's 35 → 42).
#[derive(Debug)]
pub struct LowerLayer {
    net: Box<dyn Network>,
}

impl Clone for LowerLayer {
    fn clone(&self) -> Self {
        Self {
            net: self.net.boxed_clone(),
        }
    }
}

impl<N: Network + 'static> From<N> for LowerLayer {
    fn from(net: N) -> Self {
        Self { net: Box::new(net) }
    }
}

impl LowerLayer {
    /// Reads a weight file and refuses it, before anything moves, unless it is what the
    /// runtime runs (`spec`: DOF order, vector orders, widths, NN period).
    pub fn load(path: impl AsRef<Path>, spec: &PolicySpec, options: KernelOptions) -> Result<Self> {
        let file = WeightFile::read(path)?;
        file.check(spec, None)?;
        Self::from_file(file, options)
    }

    /// The network a read weight file describes (its `architecture`).
    pub fn from_file(file: WeightFile, options: KernelOptions) -> Result<Self> {
        Ok(match file.meta.architecture {
            Architecture::Mlp => Mlp::from_file(file, options)?.into(),
            Architecture::Lstm => Lstm::from_file(file, options)?.into(),
        })
    }

    /// One NN step in physical units; no allocation.
    pub fn step(&mut self, x: &[f32], y: &mut [f32]) -> Result<()> {
        self.net.step(x, y)
    }

    /// Which network.
    pub fn architecture(&self) -> Architecture {
        self.net.architecture()
    }

    /// The weight file's metadata.
    pub fn weights(&self) -> &WeightFile {
        self.net.weights()
    }

    /// Clears the network's state (no effect on a memoryless one).
    pub fn reset(&mut self) {
        self.net.reset();
    }

    /// The network.
    pub fn network(&self) -> &dyn Network {
        self.net.as_ref()
    }

    /// The network, to step it otherwise (normalized units, rows).
    pub fn network_mut(&mut self) -> &mut dyn Network {
        self.net.as_mut()
    }
}
