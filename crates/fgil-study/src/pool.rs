//! Independent runs on worker threads (rayon), their results in the order of the work.

use fgil_sim::{SimError, SimResult};
use rayon::prelude::*;

/// `f` over `items` on `threads` workers; the results in the order of `items`. Each run is
/// deterministic and independent, so the results do not depend on `threads`.
pub(crate) fn parallel<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(usize, &T) -> R + Sync + Send,
) -> SimResult<Vec<R>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| SimError::Config(format!("cannot start {threads} worker threads: {e}")))?;
    Ok(pool.install(|| items.par_iter().enumerate().map(|(i, t)| f(i, t)).collect()))
}
