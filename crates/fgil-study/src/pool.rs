//! Independent runs on worker threads (rayon), their results in the order of the work.

use crate::error::{StudyError, StudyResult};
use rayon::prelude::*;

/// The most worker threads a command may ask for: far beyond any machine this runs on (each
/// worker runs a whole simulation), and a bound on what a typo (`--jobs 100000`) can spawn.
pub const MAX_THREADS: usize = 256;

/// Refuses a thread count outside 1..=[`MAX_THREADS`], naming the option.
pub fn check_threads(threads: usize, option: &str) -> StudyResult<()> {
    if (1..=MAX_THREADS).contains(&threads) {
        return Ok(());
    }
    Err(StudyError::Config(format!(
        "{option} {threads}: must be in 1..={MAX_THREADS}"
    )))
}

/// Worker threads: `jobs` as asked (checked where they are used), or one per available core
/// up to [`MAX_THREADS`].
pub fn threads_or_cores(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .min(MAX_THREADS)
    })
}

/// `f` over `items` on `threads` workers; the results in the order of `items`. Each run is
/// deterministic and independent, so the results do not depend on `threads`.
pub(crate) fn parallel<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(usize, &T) -> R + Sync + Send,
) -> StudyResult<Vec<R>> {
    check_threads(threads, "threads")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::Config(format!("cannot start {threads} worker threads: {e}")))?;
    Ok(pool.install(|| items.par_iter().enumerate().map(|(i, t)| f(i, t)).collect()))
}
