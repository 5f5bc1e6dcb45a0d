//! Termination signals: a run stops at the next tick, closes its log, and the process exits
//! 128 + the signal.

use anyhow::{Context, Result};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The last termination signal received (0: none), so that the process can exit 128 + it, as
/// shells report a process ended by a signal: a script tells an interrupted run from a
/// finished one (issue 13).
static RECEIVED: std::sync::OnceLock<Arc<AtomicUsize>> = std::sync::OnceLock::new();

/// SIGINT, SIGTERM and SIGHUP set the returned flag: the run stops at the next tick, closes
/// its log and writes its summary (`interrupted: true`). A second one exits at once.
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    let received = RECEIVED.get_or_init(|| Arc::new(AtomicUsize::new(0)));
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        // a second signal ends the process at once (registered first: it sees the flag as the
        // first signal left it)
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
    }
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("installing the signal handler")?;
        signal_hook::flag::register_usize(sig, Arc::clone(received), sig as usize)
            .context("installing the signal handler")?;
    }
    Ok(stop)
}

pub fn received_signal() -> Option<usize> {
    RECEIVED
        .get()
        .map(|r| r.load(Ordering::Relaxed))
        .filter(|&s| s != 0)
}
