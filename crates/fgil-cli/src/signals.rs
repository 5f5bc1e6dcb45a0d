//! The signal policy of every command, installed once, first thing in `main` (before any
//! work, so that no signal meets a default handler during set-up):
//!
//! - SIGINT, SIGTERM and SIGHUP: the command stops at its next check (a run at the next tick,
//!   a study before its next run), closes its outputs and the process exits 128 + the signal;
//!   a second one exits at once in the simulator, and does nothing more on the arm (the stop
//!   the first began must reach brake and torque off). Installed whatever the process inherited (a command started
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
}

static INSTALLED: OnceLock<Installed> = OnceLock::new();

/// What a second termination signal does.
#[derive(Clone, Copy, PartialEq, Eq)]
#[allow(dead_code)] // this file is compiled into both binaries; each uses one variant
pub enum Second {
    /// Exits at once (the simulator: nothing moves, the outputs are staged).
    ExitsAtOnce,
    /// Nothing more than the first (the arm: the stop that the first began — brake, torque
    /// off — must finish; it is bounded in time, and the servos' watchdog covers a hang).
    Waits,
}

/// Installs the policy above; idempotent (the first call's `second` stands).
pub fn install(second: Second) -> Result<()> {
    if INSTALLED.get().is_some() {
        return Ok(());
    }
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(AtomicUsize::new(0));
    let ctx = "installing the signal handlers";
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        // a second signal ends the process at once (registered first: it sees the flag as the
        // first signal left it)
        if second == Second::ExitsAtOnce {
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))
                .context(ctx)?;
        }
    }
    for sig in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context(ctx)?;
        signal_hook::flag::register_usize(sig, Arc::clone(&received), sig as usize).context(ctx)?;
    }
    // caught only so that the default action (exit, torque on) never runs: the write's own
    // error (EFBIG) is what reports it
    signal_hook::flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false))).context(ctx)?;
    let _ = INSTALLED.set(Installed { stop, received });
    Ok(())
}

/// The process's stop flag: set by SIGINT, SIGTERM or SIGHUP.
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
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
