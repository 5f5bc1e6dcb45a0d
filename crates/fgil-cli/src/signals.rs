//! The signal policy of every command, installed once, first thing in `main` (before any
//! work, so that no signal meets a default handler during set-up):
//!
//! - SIGINT, SIGTERM and SIGHUP: the command stops at its next check (a run at the next tick,
//!   a study before its next run), closes its outputs and the process exits 128 + the signal;
//!   a second one exits at once. Installed whatever the process inherited (a command started
//!   from a script may inherit SIGINT ignored).
//! - SIGXFSZ (a file-size limit, `ulimit -f`): caught, so that the write that crossed the
//!   limit fails with "File too large" and takes the error path — on the arm, brake and torque
//!   off — instead of the default action, which kills the process with the torque on.
//! - SIGPIPE: ignored by the Rust runtime already (a closed stdout is an error, `say!`).

use anyhow::{Context, Result};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

/// The process's stop flag and the last termination signal received (0: none), so that the
/// process can exit 128 + it, as shells report a process ended by a signal.
struct Installed {
    stop: Arc<AtomicBool>,
    received: Arc<AtomicUsize>,
    /// SIGXFSZ seen: a write crossed a file-size limit (its error says so; kept for tests).
    _file_size: Arc<AtomicBool>,
}

static INSTALLED: OnceLock<Installed> = OnceLock::new();

/// Installs the policy above; idempotent.
pub fn install() -> Result<()> {
    if INSTALLED.get().is_some() {
        return Ok(());
    }
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicUsize::new(0));
    let file_size = Arc::new(AtomicBool::new(false));
    let ctx = "installing the signal handlers";
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        // a second signal ends the process at once (registered first: it sees the flag as the
        // first signal left it)
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))
            .context(ctx)?;
    }
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context(ctx)?;
        signal_hook::flag::register_usize(sig, Arc::clone(&received), sig as usize).context(ctx)?;
    }
    signal_hook::flag::register(SIGXFSZ, Arc::clone(&file_size)).context(ctx)?;
    let _ = INSTALLED.set(Installed {
        stop,
        received,
        _file_size: file_size,
    });
    Ok(())
}

/// The process's stop flag: set by SIGINT, SIGTERM or SIGHUP.
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
    install()?;
    let i = INSTALLED
        .get()
        .context("the signal handlers are not installed")?;
    Ok(Arc::clone(&i.stop))
}

/// The termination signal received, if any.
pub fn received_signal() -> Option<usize> {
    INSTALLED
        .get()
        .map(|i| i.received.load(Ordering::Relaxed))
        .filter(|&s| s != 0)
}
