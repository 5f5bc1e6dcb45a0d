//! The loop driver: one schedule for every plant.

use super::drive::Drive;
use super::guard::{ArmTick, Guard};
use super::plant::{Plant, PlantFault, Tick, FOLLOWER, LEADER};
use super::sink::{LoopSink, NnStep, NnView, TickRecord};
use super::supervisor::{SafetyLimits, Tracked};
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
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoopEnd {
    /// Ticks run.
    pub ticks: u64,
    /// Stopped by the caller's flag (a signal).
    pub interrupted: bool,
    /// A fault stopped the arm: it braked for the brake time (or until the run's last tick).
    pub faulted: bool,
    /// The fault that began the brake (the runtime's or the supervisor's), if any.
    pub fault: Option<Fault>,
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
    guard: Guard,
    leader: Option<LeaderArm>,
    theta_rad: Vec<f64>,
    tau_ref_nm: Vec<f64>,
    ref_theta_rad: Vec<f64>,
    ref_omega_rad_s: Vec<f64>,
    zeros: Vec<f64>,
    period_ns: u64,
    progress: RunState,
}

/// What the ticks of the run so far decided, and the tick begun.
#[derive(Debug, Clone, Copy, Default)]
struct RunState {
    end: LoopEnd,
    brake_ticks: u64,
    brake_until: Option<u64>,
    pending: Option<Pending>,
    /// Between `start` and `finish`.
    started: bool,
}

/// A tick between [`ControlLoop::begin_tick`] and [`ControlLoop::end_tick`].
#[derive(Debug, Clone, Copy)]
struct Pending {
    tick: Tick,
    plan: TickPlan,
    now_secs: f64,
    /// Compute time of the first half [s].
    compute_secs: f64,
    /// The runtime had faulted before this tick's network step.
    had_fault: bool,
    /// The network step waits for the network's output.
    network: bool,
}

/// A tick step called out of its order (start → begin_tick → end_tick … → finish).
fn out_of_order(why: &'static str) -> CoreError {
    CoreError::InvalidParameter {
        block: "ControlLoop",
        name: "tick order",
        value: 0.0,
        why,
    }
}

/// How the loop logs a fault the plant reported (a servo, the bus): the run ended at once (a
/// record whose log holds one is refused as an upper layer).
pub const PLANT_FAULT_PREFIX: &str = "plant fault: ";

/// How a tick began.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickStart {
    /// The run is over (interrupted, a plant fault, the brake time after a runtime fault).
    Ended,
    /// The tick runs; `network`: its NN step waits for the network's output.
    Running {
        /// The network is to run on the runtime's [`crate::runtime::NnRuntime::network_input`].
        network: bool,
    },
}

/// The network's output for a tick that waits for one.
#[derive(Debug, Clone, Copy)]
pub enum NetworkOutput<'a> {
    /// The runtime runs its own network (one run).
    Own,
    /// Computed by the caller (a batch of runs sharing one network).
    Given(&'a [f32]),
    /// The network refused the input (non-finite).
    Refused,
}

/// The leader's observers and buffers (bilateral teleoperation).
struct LeaderArm {
    observer: ArmObserver,
    theta_rad: Vec<f64>,
    tau_ref_nm: Vec<f64>,
}

impl ControlLoop {
    /// A loop at `rates` around the follower's `observer` (already primed at the plant's
    /// first reading), its safety supervisor enforcing `safety` whatever the drive.
    pub fn new(rates: Rates, observer: ArmObserver, safety: SafetyLimits) -> CoreResult<Self> {
        let n = observer.n_dof();
        Ok(Self {
            sched: Scheduler::new(rates)?,
            guard: Guard::new(safety, n, rates.control_period_secs)?,
            observer,
            leader: None,
            theta_rad: vec![0.0; n],
            tau_ref_nm: vec![0.0; n],
            ref_theta_rad: vec![0.0; n],
            ref_omega_rad_s: vec![0.0; n],
            zeros: vec![0.0; n],
            progress: RunState::default(),
            period_ns: (rates.control_period_secs * 1e9).round() as u64,
        })
    }

    /// A loop of two arms (bilateral teleoperation): the follower's and the leader's observers,
    /// both arms supervised under `safety`.
    pub fn with_leader(
        rates: Rates,
        follower: ArmObserver,
        leader: ArmObserver,
        safety: SafetyLimits,
    ) -> CoreResult<Self> {
        let n = leader.n_dof();
        let mut looped = Self::new(rates, follower, safety)?;
        looped.guard.add_leader();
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
    ///
    /// The same as [`ControlLoop::start`], then [`ControlLoop::begin_tick`] and
    /// [`ControlLoop::end_tick`] (the runtime's own network between them) per tick, then
    /// [`ControlLoop::finish`].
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
        self.start(drive, brake_ticks)?;
        let mut result = Ok(());
        for k in 0..ticks {
            result = match self.begin_tick(plant, drive, sink, clock, k, stop) {
                Ok(TickStart::Ended) => break,
                Ok(TickStart::Running { .. }) => {
                    self.end_tick(plant, drive, sink, NetworkOutput::Own)
                }
                Err(e) => Err(e),
            };
            if result.is_err() {
                break;
            }
        }
        self.finish(plant, result)
    }

    /// Starts a run of `drive` (checked against the loop: axes, rates) on a fresh schedule;
    /// a fault of the runtime will brake for `brake_ticks` before the run ends.
    pub fn start(&mut self, drive: &Drive<'_>, brake_ticks: u64) -> CoreResult<()> {
        self.check_drive(drive)?;
        self.sched.reset();
        self.guard.reset();
        self.progress = RunState {
            brake_ticks,
            started: true,
            ..RunState::default()
        };
        Ok(())
    }

    /// The first half of tick `k`: the checks that end a run (`stop`, a plant fault, the end
    /// of a brake), then read every arm, update the observers, and begin a due network step
    /// up to the network's input. [`TickStart::Running`] says whether that step waits for
    /// the network's output, given to [`ControlLoop::end_tick`].
    pub fn begin_tick<P: Plant, S: LoopSink<P>>(
        &mut self,
        plant: &mut P,
        drive: &mut Drive<'_>,
        sink: &mut S,
        clock: &mut dyn Clock,
        k: u64,
        stop: &AtomicBool,
    ) -> Result<TickStart, P::Error> {
        if !self.progress.started || self.progress.pending.is_some() {
            return Err(out_of_order("begin_tick comes after start or end_tick").into());
        }
        let tick = self.tick(k);
        if stop.load(Ordering::Relaxed) {
            self.progress.end.interrupted = true;
            sink.event(tick, "interrupted")?;
            return Ok(TickStart::Ended);
        }
        if let Some(f) = plant.fault() {
            self.progress.end.plant_fault = Some(f);
            sink.event(tick, &format!("{PLANT_FAULT_PREFIX}{f}; halting"))?;
            return Ok(TickStart::Ended);
        }
        if self.progress.brake_until.is_some_and(|e| k >= e) {
            self.progress.end.faulted = true;
            return Ok(TickStart::Ended);
        }
        clock.wait_until(self.sched.due_secs(k));
        let now_secs = clock.now_secs();
        let started = Instant::now();
        let plan = self.sched.begin_tick(now_secs);
        plant.read(FOLLOWER, tick, &mut self.theta_rad)?;
        self.observer.update(&self.theta_rad)?;
        if let Some(l) = self.leader.as_mut() {
            plant.read(LEADER, tick, &mut l.theta_rad)?;
            l.observer.update(&l.theta_rad)?;
        }
        let mut network = false;
        let mut had_fault = false;
        if let (true, Drive::Autonomous { runtime, upper, .. }) = (plan.run_network, &mut *drive) {
            had_fault = runtime.fault().is_some();
            network = runtime.begin_step(plan.nn_step, self.observer.state(), &mut **upper)?;
        }
        self.progress.pending = Some(Pending {
            tick,
            plan,
            now_secs,
            compute_secs: started.elapsed().as_secs_f64(),
            had_fault,
            network,
        });
        Ok(TickStart::Running { network })
    }

    /// The second half of the tick begun: the network step finished on `output` (when it
    /// waits for one), the controller, the command committed, written, the plant advanced,
    /// and the tick recorded.
    pub fn end_tick<P: Plant, S: LoopSink<P>>(
        &mut self,
        plant: &mut P,
        drive: &mut Drive<'_>,
        sink: &mut S,
        output: NetworkOutput<'_>,
    ) -> Result<(), P::Error> {
        let p = (self.progress.pending.take())
            .ok_or_else(|| out_of_order("end_tick comes after a begin_tick that ran"))?;
        let started = Instant::now();
        let (saturated, runtime_fault) = self.control(&p, drive, output)?;
        // the supervisor checks every tick, the runtime's brake included, until it trips
        let guard_fault = match self.guard.braking() {
            true => None,
            false => self.supervise(p.tick.k, drive),
        };
        // the run's first fault is the one: a later one neither renames it nor moves the brake
        let new_fault = match self.progress.end.fault {
            Some(_) => None,
            None => runtime_fault.or(guard_fault),
        };
        if self.guard.braking() {
            self.brake(drive);
        }
        self.observer.commit(&self.tau_ref_nm);
        let compute_secs = p.compute_secs + started.elapsed().as_secs_f64();
        self.sched.end_tick(p.now_secs + compute_secs);
        plant.write(FOLLOWER, p.tick, &self.tau_ref_nm)?;
        if let Some(l) = self.leader.as_ref() {
            plant.write(LEADER, p.tick, &l.tau_ref_nm)?;
        }
        plant.advance(p.tick)?;
        self.progress.end.saturated_ticks += u64::from(saturated > 0);
        if new_fault.is_some() {
            self.progress.brake_until = Some(p.tick.k + self.progress.brake_ticks);
            self.progress.end.fault = new_fault;
            self.progress.end.faulted = true;
        }
        let nn = if p.plan.run_network {
            self.view(drive)
        } else {
            None
        };
        let rec = TickRecord {
            tick: p.tick,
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
        self.progress.end.ticks += 1;
        Ok(())
    }

    /// Ends the run on the ticks' `result`: a run that ended early (plant fault, interrupt,
    /// error) halts the plant. Returns how it ended.
    pub fn finish<P: Plant>(
        &mut self,
        plant: &mut P,
        result: Result<(), P::Error>,
    ) -> Result<LoopEnd, P::Error> {
        let end = self.progress.end;
        self.progress.started = false;
        self.progress.pending = None;
        let early = result.is_err() || end.interrupted || end.plant_fault.is_some();
        if early {
            let halted = plant.halt();
            result?;
            halted?;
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

    /// This tick's command into `tau_ref_nm`: the network step (if due) and the hybrid
    /// controller, or the position law on the reference. Returns the saturated-axis count and
    /// a fault that began now.
    fn control(
        &mut self,
        p: &Pending,
        drive: &mut Drive<'_>,
        output: NetworkOutput<'_>,
    ) -> CoreResult<(usize, Option<Fault>)> {
        let state = self.observer.state();
        let k = p.tick.k;
        match drive {
            Drive::Autonomous {
                runtime,
                controller,
                ..
            } => {
                if p.network {
                    let step = p.plan.nn_step;
                    match output {
                        NetworkOutput::Own => runtime.run_network(step, state),
                        NetworkOutput::Given(y) => runtime.finish_step(step, state, Some(y))?,
                        NetworkOutput::Refused => runtime.finish_step(step, state, None)?,
                    }
                }
                let new_fault = match p.plan.run_network {
                    true => runtime.fault().filter(|_| !p.had_fault),
                    false => None,
                };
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

    /// The supervisor's check of this tick's state and command (every arm), with what the
    /// drive tracks: the network's angle command, the record, the leader.
    fn supervise(&mut self, k: u64, drive: &Drive<'_>) -> Option<Fault> {
        let (params, leader_params) = drive_params(drive);
        let reference = match drive {
            Drive::Autonomous { runtime, .. } => {
                Some(Tracked::Command(runtime.command().theta_rad))
            }
            Drive::Playback { .. } => Some(Tracked::Position(&self.ref_theta_rad)),
            Drive::Bilateral { .. } => self
                .leader
                .as_ref()
                .map(|l| Tracked::Position(l.observer.state().theta_rad)),
            Drive::ForceFree { .. } => None,
        };
        let follower = ArmTick {
            state: self.observer.state(),
            tau_ref_nm: &self.tau_ref_nm,
            tau_max_nm: &params.tau_max_nm,
            reference,
        };
        let leader = match (self.leader.as_ref(), leader_params) {
            (Some(l), Some(lp)) => Some(ArmTick {
                state: l.observer.state(),
                tau_ref_nm: &l.tau_ref_nm,
                tau_max_nm: &lp.tau_max_nm,
                reference: None,
            }),
            _ => None,
        };
        self.guard.check(k, follower, leader)
    }

    /// The guard's brake in place of the drive's command, on every arm (the leader's
    /// observers take it as their command).
    fn brake(&mut self, drive: &Drive<'_>) {
        let (params, leader_params) = drive_params(drive);
        self.guard
            .brake(false, params, &self.observer, &mut self.tau_ref_nm);
        if let (Some(l), Some(lp)) = (self.leader.as_mut(), leader_params) {
            self.guard.brake(true, lp, &l.observer, &mut l.tau_ref_nm);
            l.observer.commit(&l.tau_ref_nm);
        }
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

/// The laws' parameters of the follower, and of the leader in teleoperation.
fn drive_params<'a>(drive: &'a Drive<'_>) -> (&'a ArmParams, Option<&'a ArmParams>) {
    match drive {
        Drive::Autonomous { controller, .. } => (controller.params(), None),
        Drive::Playback { params, .. } | Drive::ForceFree { params, .. } => (params, None),
        Drive::Bilateral { controller, .. } => {
            let (leader, follower) = controller.params();
            (follower, Some(leader))
        }
    }
}
