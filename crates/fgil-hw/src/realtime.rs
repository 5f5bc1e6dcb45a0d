//! The control loop's thread as a real-time one, on Linux: the `SCHED_FIFO` policy at a
//! priority (nothing of lower priority preempts it; the log's writer runs in `SCHED_IDLE`)
//! and the process's memory locked in RAM (no page fault from swapping in the tick), as
//! ros2_control's real-time tools do. Entered before the torque comes on, left when dropped.
//!
//! Both need privileges: root, or an rtprio limit at least the priority (`ulimit -r`) and an
//! unlimited memlock limit (`ulimit -l`; a bounded one would fail allocations mid-run, since
//! future pages are locked too), e.g. from `/etc/security/limits.conf` for a `realtime`
//! group. A refusal is an error that names them, and leaves the thread as it was.

use crate::error::HwError;

/// The calling thread in `SCHED_FIFO`, memory locked, until dropped (then as before).
#[derive(Debug)]
pub struct RealTime {
    #[cfg(target_os = "linux")]
    previous: (libc::c_int, libc::sched_param),
}

/// `SCHED_FIFO`'s priorities on Linux.
pub const PRIORITIES: std::ops::RangeInclusive<u8> = 1..=99;

impl RealTime {
    /// The calling thread at `priority` (1–99) in `SCHED_FIFO`, the process's memory locked.
    pub fn enter(priority: u8) -> Result<Self, HwError> {
        if !PRIORITIES.contains(&priority) {
            return Err(HwError::Setup(format!(
                "real-time priority {priority}: within 1–99"
            )));
        }
        enter_linux(priority)
    }
}

#[cfg(target_os = "linux")]
fn enter_linux(priority: u8) -> Result<RealTime, HwError> {
    let errno = || std::io::Error::last_os_error();
    // SAFETY: plain system calls on the calling thread (pid 0) with valid pointers.
    unsafe {
        let policy = libc::sched_getscheduler(0);
        let mut param = libc::sched_param { sched_priority: 0 };
        if policy < 0 || libc::sched_getparam(0, &mut param) != 0 {
            return Err(HwError::Setup(format!(
                "cannot read the thread's policy: {}",
                errno()
            )));
        }
        let fifo = libc::sched_param {
            sched_priority: i32::from(priority),
        };
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &fifo) != 0 {
            return Err(HwError::Setup(format!(
                "SCHED_FIFO at priority {priority} refused ({}): it needs CAP_SYS_NICE or an rtprio limit of at least {priority} (`ulimit -r`, /etc/security/limits.conf)",
                errno()
            )));
        }
        if let Err(e) = memlock_unbounded() {
            libc::sched_setscheduler(0, policy, &param);
            return Err(e);
        }
        if libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) != 0 {
            let e = errno();
            libc::sched_setscheduler(0, policy, &param);
            return Err(HwError::Setup(format!(
                "locking the process's memory refused ({e}): it needs CAP_IPC_LOCK or a memlock limit of at least the process's size (`ulimit -l`, /etc/security/limits.conf)"
            )));
        }
        Ok(RealTime {
            previous: (policy, param),
        })
    }
}

/// Refuses a bounded memlock limit: with future pages locked, every allocation past the limit
/// would fail, mid-run with the torque on; the run grows to ~100 MB after its start, so only
/// an unlimited limit (or root, whom the limit does not bind) is safe.
#[cfg(target_os = "linux")]
fn memlock_unbounded() -> Result<(), HwError> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain system calls with a valid pointer.
    let (got, root) = unsafe {
        (
            libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) == 0,
            libc::geteuid() == 0,
        )
    };
    if root || (got && lim.rlim_cur == libc::RLIM_INFINITY) {
        return Ok(());
    }
    Err(HwError::Setup(format!(
        "the memlock limit is {} kB: a real-time run locks all its memory as it grows (~100 MB), so it needs the limit unlimited (`ulimit -l unlimited`, or `@realtime - memlock unlimited` in /etc/security/limits.conf) or root",
        lim.rlim_cur / 1024
    )))
}

#[cfg(not(target_os = "linux"))]
fn enter_linux(_priority: u8) -> Result<RealTime, HwError> {
    Err(HwError::Setup(
        "a real-time priority is for Linux only".into(),
    ))
}

impl Drop for RealTime {
    fn drop(&mut self) {
        #[cfg(target_os = "linux")]
        // SAFETY: plain system calls on the calling thread, as in `enter`.
        unsafe {
            libc::munlockall();
            libc::sched_setscheduler(0, self.previous.0, &self.previous.1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Entered where the machine allows it (root, or the limits), refused with the limits named
    /// where it does not; left as it was either way.
    #[test]
    fn the_thread_is_real_time_until_dropped_or_refused_with_the_reason() {
        #[cfg(target_os = "linux")]
        // SAFETY: reads the calling thread's policy.
        let policy = || unsafe { libc::sched_getscheduler(0) };
        #[cfg(target_os = "linux")]
        let before = policy();
        match RealTime::enter(10) {
            Ok(rt) => {
                #[cfg(target_os = "linux")]
                assert_eq!(policy(), libc::SCHED_FIFO);
                drop(rt);
            }
            Err(e) => {
                let e = e.to_string();
                assert!(e.contains("ulimit") || e.contains("Linux only"), "{e}");
            }
        }
        #[cfg(target_os = "linux")]
        assert_eq!(policy(), before);
        for bad in [0, 100] {
            assert!(RealTime::enter(bad)
                .unwrap_err()
                .to_string()
                .contains("1–99"));
        }
    }
}
