//! The loop driver: one schedule for every plant.

use super::drive::Drive;
use super::plant::{Plant, PlantFault, Tick, FOLLOWER, LEADER};
use super::sink::{LoopSink, NnStep, NnView, TickRecord};
use crate::blocks::controller::{
    force_free_law, hold_torque_nm, position_law, ArmParams, BilateralController, Reference,
};
use crate::error::{CoreError, Result as CoreResult};
use crate::runtime::Fault;
use crate::schedule::{Clock, DeadlineStats, Rates, Scheduler, TickPlan};
use crate::tick::ArmObserver;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// How a run of the loop ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopEnd {
    /// Ticks run.
    pub ticks: u64,
    /// Stopped by the caller's flag (a signal).
    pub interrupted: bool,
    /// A fault ended it after the brake time.
    pub faulted: bool,
    /// Ticks at which the controller saturated some axis.
    pub saturated_ticks: u64,
    /// What the plant reported when it ended the run.
    pub plant_fault: Option<PlantFault>,
}

/// The control loop of one arm: its observers, its buffers (sized at construction) and its
/// schedule. Per tick: read → observers → (network step) → controller → commit | write →
/// advance | sink. Nothing in the timed part allocates, locks or prints.
pub struct ControlLoop {
    sched: Scheduler,
    observer: ArmObserver,
    leader: Option<LeaderArm>,
    theta_rad: Vec<f64>,
    tau_ref_nm: Vec<f64>,
    ref_theta_rad: Vec<f64>,
    ref_omega_rad_s: Vec<f64>,
    zeros: Vec<f64>,
    period_ns: u64,
}

/// The leader's observers and buffers (bilateral teleoperation).
struct LeaderArm {
    observer: ArmObserver,
    theta_rad: Vec<f64>,
    tau_ref_nm: Vec<f64>,
}

impl ControlLoop {
    /// A loop at `rates` around the follower's `observer` (already primed at the plant's
    /// first reading).
    pub fn new(rates: Rates, observer: ArmObserver) -> CoreResult<Self> {
        let n = observer.n_dof();
        Ok(Self {
            sched: Scheduler::new(rates)?,
            observer,
            leader: None,
            theta_rad: vec![0.0; n],
            tau_ref_nm: vec![0.0; n],
            ref_theta_rad: vec![0.0; n],
            ref_omega_rad_s: vec![0.0; n],
            zeros: vec![0.0; n],
            period_ns: (rates.control_period_secs * 1e9).round() as u64,
        })
    }

    /// A loop of two arms (bilateral teleoperation): the follower's and the leader's observers.
    pub fn with_leader(
        rates: Rates,
        follower: ArmObserver,
        leader: ArmObserver,
    ) -> CoreResult<Self> {
        let n = leader.n_dof();
        let mut looped = Self::new(rates, follower)?;
        looped.leader = Some(LeaderArm {
            observer: leader,
            theta_rad: vec![0.0; n],
            tau_ref_nm: vec![0.0; n],
        });
        Ok(looped)
    }

    /// The schedule's deadline statistics so far.
    pub fn stats(&self) -> &DeadlineStats {
        self.sched.stats()
    }

    fn tick(&self, k: u64) -> Tick {
        let period = self.sched.rates().control_period_secs;
        Tick {
            k,
            t_ns: k * self.period_ns,
            t_secs: k as f64 * period,
        }
    }

    /// Runs up to `ticks` ticks of `drive` on `plant`, reporting to `sink`; a fault of the
    /// runtime brakes for `brake_ticks` more and ends the run; a fault the plant reports ends
    /// it at once; `stop` ends it at the next tick. A run that ends early (plant fault,
    /// interrupt, error) calls [`Plant::halt`]. The drive is checked against the loop first
    /// (axes, rates); each run starts a fresh schedule.
    #[allow(clippy::too_many_arguments)]
    pub fn run<P: Plant, S: LoopSink<P>>(
        &mut self,
        plant: &mut P,
        drive: &mut Drive<'_>,
        sink: &mut S,
        clock: &mut dyn Clock,
        ticks: u64,
        brake_ticks: u64,
        stop: &AtomicBool,
    ) -> Result<LoopEnd, P::Error> {
        self.check_drive(drive)?;
        self.sched.reset();
        let result = self.run_ticks(plant, drive, sink, clock, (ticks, brake_ticks), stop);
        let early = result
            .as_ref()
            .map_or(true, |e| e.interrupted || e.plant_fault.is_some());
        if early {
            let halted = plant.halt();
            if result.is_ok() {
                halted?;
            }
        }
        result
    }

    /// The tick loop of [`ControlLoop::run`].
    fn run_ticks<P: Plant, S: LoopSink<P>>(
        &mut self,
        plant: &mut P,
        drive: &mut Drive<'_>,
        sink: &mut S,
        clock: &mut dyn Clock,
        (ticks, brake_ticks): (u64, u64),
        stop: &AtomicBool,
    ) -> Result<LoopEnd, P::Error> {
        let mut end = LoopEnd::default();
        let mut brake_until: Option<u64> = None;
        for k in 0..ticks {
            let tick = self.tick(k);
            if stop.load(Ordering::Relaxed) {
                end.interrupted = true;
                sink.event(tick, "interrupted")?;
                break;
            }
            if let Some(f) = plant.fault() {
                end.plant_fault = Some(f);
                sink.event(tick, &format!("plant fault: {f}; halting"))?;
                break;
            }
            if brake_until.is_some_and(|e| k >= e) {
                end.faulted = true;
                break;
            }
            let (plan, saturated, new_fault, compute_secs) =
                self.timed_tick(plant, drive, clock, tick)?;
            end.saturated_ticks += u64::from(saturated > 0);
            if new_fault.is_some() {
                brake_until = Some(k + brake_ticks);
            }
            let nn = if plan.run_network {
                self.view(drive)
            } else {
                None
            };
            let rec = TickRecord {
                tick,
                state: self.observer.state(),
                tau_ref_nm: &self.tau_ref_nm,
                leader: self
                    .leader
                    .as_ref()
                    .map(|l| (l.observer.state(), l.tau_ref_nm.as_slice())),
                compute_secs,
                period_secs: self.sched.period_secs(),
                nn,
                new_fault,
            };
            sink.record(&rec, plant)?;
            end.ticks += 1;
        }
        Ok(end)
    }

    /// Refuses a drive the loop cannot run: laws sized for other axes, a runtime whose NN
    /// period or chunk length is not the schedule's (the PID would integrate at the wrong
    /// period without a word).
    fn check_drive(&self, drive: &Drive<'_>) -> CoreResult<()> {
        let n = self.observer.n_dof();
        let rates = self.sched.rates();
        let axes = match drive {
            Drive::Autonomous {
                runtime,
                controller,
                ..
            } => {
                let p = runtime.params();
                let period_ok = (p.nn_period_secs - rates.nn_period_secs()).abs() < 1e-12;
                if !period_ok || p.chunk_steps != rates.upper_every_nn as usize {
                    return Err(CoreError::InvalidParameter {
                        block: "ControlLoop",
                        name: "runtime rates",
                        value: p.nn_period_secs,
                        why: "the runtime's NN period and chunk length must be the loop's schedule",
                    });
                }
                controller.params().n_dof()
            }
            Drive::Playback { params, .. } | Drive::ForceFree { params, .. } => params.n_dof(),
            Drive::Bilateral { .. } => n, // BilateralController checks its arms' state widths
        };
        if axes != n {
            return Err(CoreError::Shape {
                what: "the drive's axes",
                expected: n,
                got: axes,
            });
        }
        Ok(())
    }

    /// The timed part of a tick: read every arm, update the observers, compute and commit the
    /// command; then write it and let the plant advance (outside the timing). Returns the
    /// tick's plan, the saturated-axis count, a fault that began, and the compute time.
    fn timed_tick<P: Plant>(
        &mut self,
        plant: &mut P,
        drive: &mut Drive<'_>,
        clock: &mut dyn Clock,
        tick: Tick,
    ) -> Result<(TickPlan, usize, Option<Fault>, f64), P::Error> {
        clock.wait_until(self.sched.due_secs(tick.k));
        let now_secs = clock.now_secs();
        let started = Instant::now();
        let plan = self.sched.begin_tick(now_secs);
        plant.read(FOLLOWER, tick, &mut self.theta_rad)?;
        self.observer.update(&self.theta_rad)?;
        if let Some(l) = self.leader.as_mut() {
            plant.read(LEADER, tick, &mut l.theta_rad)?;
            l.observer.update(&l.theta_rad)?;
        }
        let nn_step = plan.run_network.then_some(plan.nn_step);
        let (saturated, new_fault) = self.control(nn_step, tick.k, drive)?;
        self.observer.commit(&self.tau_ref_nm);
        let compute_secs = started.elapsed().as_secs_f64();
        self.sched.end_tick(now_secs + compute_secs);
        plant.write(FOLLOWER, tick, &self.tau_ref_nm)?;
        if let Some(l) = self.leader.as_ref() {
            plant.write(LEADER, tick, &l.tau_ref_nm)?;
        }
        plant.advance(tick)?;
        Ok((plan, saturated, new_fault, compute_secs))
    }

    /// This tick's command into `tau_ref_nm`: the network step (if due) and the hybrid
    /// controller, or the position law on the reference. Returns the saturated-axis count and
    /// a fault that began now.
    fn control(
        &mut self,
        nn_step: Option<u64>,
        k: u64,
        drive: &mut Drive<'_>,
    ) -> CoreResult<(usize, Option<Fault>)> {
        let state = self.observer.state();
        match drive {
            Drive::Autonomous {
                runtime,
                upper,
                controller,
            } => {
                let mut new_fault = None;
                if let Some(step) = nn_step {
                    let had_fault = runtime.fault().is_some();
                    runtime.nn_step(step, state, &mut **upper)?;
                    new_fault = runtime.fault().filter(|_| !had_fault);
                }
                let sat = controller.step(runtime.command(), state, &mut self.tau_ref_nm)?;
                Ok((sat, new_fault))
            }
            Drive::Bilateral {
                controller,
                leader_hold,
            } => Ok((self.bilateral(controller, *leader_hold)?, None)),
            Drive::ForceFree {
                params,
                friction,
                held,
            } => {
                let g = self.observer.gravity_nm();
                Ok((
                    force_free_law(params, friction, g, held, state, &mut self.tau_ref_nm),
                    None,
                ))
            }
            Drive::Playback { reference, params } => {
                reference.reference(k, &mut self.ref_theta_rad, &mut self.ref_omega_rad_s);
                let r = Reference {
                    theta_rad: &self.ref_theta_rad,
                    omega_rad_s: &self.ref_omega_rad_s,
                    tau_nm: &self.zeros,
                };
                Ok((position_law(params, r, state, &mut self.tau_ref_nm), None))
            }
        }
    }

    /// What produced the command at a network step (none in direct teaching).
    /// Bilateral teleoperation: both arms' commands; the leader's observers take the
    /// controller's command, the extra hold is an outside force to them (the operator's
    /// fingers), added after.
    fn bilateral(
        &mut self,
        controller: &BilateralController,
        leader_hold: Option<(usize, f64, &ArmParams)>,
    ) -> CoreResult<usize> {
        let l = self.leader.as_mut().ok_or(CoreError::InvalidParameter {
            block: "ControlLoop",
            name: "leader",
            value: 0.0,
            why: "bilateral teleoperation needs ControlLoop::with_leader",
        })?;
        let follower = self.observer.state();
        let sat = controller.step(
            l.observer.state(),
            follower,
            &mut l.tau_ref_nm,
            &mut self.tau_ref_nm,
        )?;
        let extra = leader_hold.map(|(i, target, p)| {
            let s = l.observer.state();
            let t = hold_torque_nm(p, i, target, s.theta_rad[i], s.omega_rad_s[i]);
            (i, t)
        });
        l.observer.commit(&l.tau_ref_nm);
        if let Some((i, t)) = extra {
            l.tau_ref_nm[i] += t;
        }
        Ok(sat)
    }

    fn view<'a>(&'a self, drive: &'a Drive<'_>) -> Option<NnView<'a>> {
        match drive {
            Drive::Autonomous { runtime, .. } => Some(NnView::Network(NnStep {
                target: runtime.target(),
                upper_input: runtime.upper_input(),
                prediction: runtime.prediction(),
                command: runtime.command(),
                pid: runtime.pid_output(),
                ood_entered: runtime.ood().entered(),
            })),
            Drive::Playback { .. } => Some(NnView::Playback {
                theta_rad: &self.ref_theta_rad,
                omega_rad_s: &self.ref_omega_rad_s,
            }),
            Drive::ForceFree { .. } | Drive::Bilateral { .. } => None,
        }
    }
}
