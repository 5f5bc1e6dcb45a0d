//! The part of a tick's log every mode writes the same way, after its arm and NN records.

use crate::error::SimResult;
use crate::nib::Nib;
use fgil_core::control_loop::TickRecord;
use fgil_log::TrialLog;

/// The nib's ground truth, the tick timing (when asked) and the periodic flush.
pub(crate) fn log_nib_and_timing(
    log: &mut TrialLog,
    rec: &TickRecord<'_>,
    nib: &Nib,
    log_timing: bool,
) -> SimResult<()> {
    let t_ns = rec.tick.t_ns;
    log_nib(log, t_ns, nib)?;
    if log_timing {
        log.timing(t_ns, rec.tick.k, rec.compute_secs, rec.period_secs)?;
    }
    Ok(log.maybe_flush(t_ns)?)
}

/// The nib's ground truth this tick: wrench, pose and, when it inks, the ink point.
pub(crate) fn log_nib(log: &mut TrialLog, t_ns: u64, nib: &Nib) -> SimResult<()> {
    let f = nib.contact.force_world_n;
    log.wrench(t_ns, [f.x, f.y, f.z])?;
    let (p, q) = (nib.pose.translation.vector, nib.pose.rotation);
    log.pose(t_ns, [p.x, p.y, p.z], [q.i, q.j, q.k, q.w])?;
    if nib.contact.inking {
        let c = nib.contact.point_world_m;
        log.ink(t_ns, [c.x, c.y, c.z])?;
    }
    Ok(())
}
