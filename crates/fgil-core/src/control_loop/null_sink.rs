//! A sink that keeps nothing: the loop alone, for benchmarks.

use super::plant::{Plant, Tick};
use super::sink::{LoopSink, TickRecord};

/// Counts ticks and NN steps and keeps nothing else.
#[derive(Debug, Clone, Copy, Default)]
pub struct NullSink {
    /// Ticks recorded.
    pub ticks: u64,
    /// Ticks with a network (or playback) step.
    pub nn_steps: u64,
}

impl<P: Plant> LoopSink<P> for NullSink {
    fn event(&mut self, _: Tick, _: &str) -> Result<(), P::Error> {
        Ok(())
    }

    fn record(&mut self, rec: &TickRecord<'_>, _: &P) -> Result<(), P::Error> {
        self.ticks += 1;
        self.nn_steps += u64::from(rec.nn.is_some());
        Ok(())
    }
}
