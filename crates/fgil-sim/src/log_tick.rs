//! The part of a tick's log every mode writes the same way, after its arm and NN records.

use crate::error::SimResult;
use crate::log::TrialLog;
use crate::scene::{Nib, DT_SECS};
use fgil_core::control_loop::TickRecord;

/// The nib's ground truth, the tick timing (when asked) and the periodic flush.
pub(crate) fn log_nib_and_timing(
    log: &mut TrialLog,
    rec: &TickRecord<'_>,
    nib: &Nib,
    log_timing: bool,
) -> SimResult<()> {
    let t_ns = rec.tick.t_ns;
    log.nib(t_ns, &nib.pose, &nib.contact)?;
    if log_timing {
        log.timing(t_ns, rec.tick.k, rec.compute_secs, DT_SECS)?;
    }
    log.maybe_flush(t_ns)
}
