#![allow(clippy::unwrap_used, dead_code)] // test code; each test binary uses a part
//! What the emulated-bus tests share: the emulator on a pseudo-terminal in a thread, the
//! simulated arm behind it, a taught record, the driver connected for a run, one run.

use fgil_core::robot::Profile;
use fgil_core::schedule::WallClock;
use fgil_core::session::RunSettings;
use fgil_emu::emulator::{Backend, Emulator, Faults, ServoTable};
use fgil_emu::sim_servos::SimServos;
use fgil_hw::bus::Bus;
use fgil_hw::plant::{DriverParams, DxlPlant, OnStop};
use fgil_hw::run::{run_autonomous, HwOutcome, HwRun};
use fgil_hw::table::addr;
use fgil_log::record::UpperRecord;
use fgil_log::TrialLog;
use fgil_sim::autonomous::{setup_plant, RunVariation};
use serialport::TTYPort;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

pub const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
/// A status waited for this long: a real bus at 3 Mbps answers in well under 1 ms; the pty and
/// a loaded test machine need more.
pub const TIMEOUT: Duration = Duration::from_millis(20);

/// The runs are real time on 2 cores: one at a time, or the emulators starve each other.
pub static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub struct Still;
impl Backend for Still {
    fn step(&mut self, _servos: &mut [ServoTable], _drive_nm: &[f64]) -> Result<(), String> {
        Ok(())
    }
}

pub type Served<B> = JoinHandle<Emulator<TTYPort, B>>;

/// Servos standing at the IK seed pose (inside every joint limit), backed by nothing.
pub fn at_seed(tables: &mut [ServoTable]) -> Still {
    for (t, q) in tables.iter_mut().zip(x7().ik_seed_rad()) {
        let raw = t.servo.pulse(q);
        t.put(addr::PRESENT_POSITION, &raw.to_le_bytes());
    }
    Still
}

/// The emulator on one end of a pty pair in a thread; the other end for the driver.
pub fn serve<B: Backend + Send + 'static>(
    backend: impl FnOnce(&mut [ServoTable]) -> B + Send + 'static,
    faults: Faults,
    stop: Arc<AtomicBool>,
) -> (TTYPort, Served<B>) {
    serve_on(x7().clone(), backend, faults, stop)
}

/// [`serve`] with the servos of `profile`'s arm.
pub fn serve_on<B: Backend + Send + 'static>(
    profile: Profile,
    backend: impl FnOnce(&mut [ServoTable]) -> B + Send + 'static,
    faults: Faults,
    stop: Arc<AtomicBool>,
) -> (TTYPort, Served<B>) {
    let (ours, theirs) = TTYPort::pair().unwrap();
    let handle = std::thread::spawn(move || {
        let mut tables = ServoTable::of_arm(&profile);
        let b = backend(&mut tables);
        let mut emu = Emulator::new(theirs, &fgil_hw::table::servo_map(&profile), b, faults);
        emu.servos = tables;
        emu.run(&stop).unwrap();
        emu
    });
    (ours, handle)
}

pub fn teach(dir: &Path) -> PathBuf {
    teach_shape(dir, "line-1")
}

/// A direct teaching of the study's `shape` (seed 1) in the simulator, into `dir`.
pub fn teach_shape(dir: &Path, shape: &str) -> PathBuf {
    teach_shape_on(x7(), dir, shape)
}

/// [`teach_shape`] on `profile`'s arm.
pub fn teach_shape_on(profile: &Profile, dir: &Path, shape: &str) -> PathBuf {
    use fgil_study::session::{run_job, Drawing, TrialJob};
    let out = dir.join(format!("{shape}.mcap"));
    let job = TrialJob::direct_teaching(profile, Drawing::Shape(shape.into()), 0.0, 1, out.clone());
    run_job(&job, &AtomicBool::new(false)).unwrap();
    out
}

pub fn lower() -> fgil_core::runtime::LowerLayer {
    fgil_study::runs::load_lower(
        x7(),
        &Path::new(ROOT).join("assets/models/mlp/mlp.safetensors"),
    )
    .unwrap()
}

/// The simulated arm of a run of `upper` (seed 0, h = 0) behind emulated servos.
pub fn sim_backend(upper: &Path) -> impl FnOnce(&mut [ServoTable]) -> SimServos + Send + 'static {
    sim_backend_on(x7().clone(), upper)
}

/// [`sim_backend`] of `profile`'s arm.
pub fn sim_backend_on(
    profile: Profile,
    upper: &Path,
) -> impl FnOnce(&mut [ServoTable]) -> SimServos + Send + 'static {
    let record = UpperRecord::read(upper, &profile).unwrap();
    move |tables| {
        let v = RunVariation::from_seed(0, &profile);
        let (plant, _) = setup_plant(&profile, &record, 0.0, &v).unwrap();
        SimServos::new(plant, tables).unwrap()
    }
}

/// A run of the shipped MLP + PID over the emulated bus; the emulator's ink and the outcome.
pub fn hw_run(
    dir: &Path,
    upper: &Path,
    faults: Faults,
) -> (Result<HwOutcome, String>, Vec<[f64; 2]>, PathBuf) {
    let log_path = dir.join("hw.mcap");
    let (out, emu, closed) = hw_run_into(upper, faults, &log_path);
    closed.unwrap();
    (out, emu.backend().drawn_uv_m.clone(), log_path)
}

/// The arm of a run over the emulated bus on `port`, connected.
pub fn run_plant(port: TTYPort) -> DxlPlant<TTYPort> {
    run_plant_with(port, |_| {})
}

/// [`run_plant`] with its settings edited by `edit` first.
pub fn run_plant_with(port: TTYPort, edit: impl FnOnce(&mut DriverParams)) -> DxlPlant<TTYPort> {
    run_plant_on(x7(), port, edit)
}

/// [`run_plant_with`] of `profile`'s arm.
pub fn run_plant_on(
    profile: &Profile,
    port: TTYPort,
    edit: impl FnOnce(&mut DriverParams),
) -> DxlPlant<TTYPort> {
    let robot = profile.robot().unwrap();
    let mut params = DriverParams::from_profile(profile, &robot);
    // the test machine is not real time: a single stall is not what these tests are about
    // (the late-tick rule still stands, and the slow-bus test trips it)
    params.max_gap_secs = 0.5;
    // nor is the emulator: its Bus Watchdog at the longest (2.54 s), so that a stall of the
    // machine is not a watchdog stop (`a_driver_that_falls_silent…` tests the real setting)
    params.bus_watchdog_20ms = 127;
    edit(&mut params);
    DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap()
}

/// [`hw_run`] into a log at `log_path`: the outcome, the emulator as it ended, and how the log
/// closed.
pub fn hw_run_into(
    upper: &Path,
    faults: Faults,
    log_path: &Path,
) -> (
    Result<HwOutcome, String>,
    Emulator<TTYPort, SimServos>,
    Result<(), String>,
) {
    let record = UpperRecord::read(upper, x7()).unwrap();
    run_record_into(upper, &record, Some(lower()), faults, log_path)
}

/// A run over the bus of the arm emulated at the start of the teaching `upper`, of `record`
/// with `lower` (`None`: playback) into a log at `log_path`: as [`hw_run_into`].
pub fn run_record_into(
    upper: &Path,
    record: &UpperRecord,
    lower: Option<fgil_core::runtime::LowerLayer>,
    faults: Faults,
    log_path: &Path,
) -> (
    Result<HwOutcome, String>,
    Emulator<TTYPort, SimServos>,
    Result<(), String>,
) {
    run_record_on(
        x7(),
        (upper, record),
        lower,
        faults,
        log_path,
        After::default(),
    )
}

/// How a run over the emulated bus ends: the driver's stop (`None`: the profile's default),
/// and how long the host then stays silent while the emulated arm goes on, held or not.
#[derive(Debug, Clone, Copy, Default)]
pub struct After {
    pub on_stop: Option<OnStop>,
    pub silence: Duration,
}

/// [`run_record_into`] on `profile`'s arm, the emulated arm placed at the start of the
/// teaching `placed`, ending as `after` says.
pub fn run_record_on(
    profile: &Profile,
    (placed, record): (&Path, &UpperRecord),
    lower: Option<fgil_core::runtime::LowerLayer>,
    faults: Faults,
    log_path: &Path,
    after: After,
) -> (
    Result<HwOutcome, String>,
    Emulator<TTYPort, SimServos>,
    Result<(), String>,
) {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let backend = sim_backend_on(profile.clone(), placed);
    let (port, emu) = serve_on(profile.clone(), backend, faults, stop.clone());
    // the late-tick rule is what a slow bus trips (`a_slow_bus_misses_deadlines_and_stops`);
    // elsewhere a loaded test machine's late periods are not what the test is about (with
    // both cores busy 38 of 42 ticks came late and a run stopped on the rule before the
    // servo's fault it tests); the 0.5 s gap still stands
    let lax_deadline = faults.delay.is_zero();
    let mut plant = run_plant_on(profile, port, |p| {
        if lax_deadline {
            p.max_late_ticks = 1000;
        }
        if let Some(on_stop) = after.on_stop {
            p.on_stop = on_stop;
        }
    });
    let mut log = TrialLog::create(log_path, &Default::default()).unwrap();
    let run = HwRun {
        upper: record,
        lower,
        settings: RunSettings::paper(), // what the direct simulation runs with
        start_tolerance_rad: fgil_hw::plant::MAX_START_TOLERANCE_RAD,
    };
    let out = run_autonomous(
        &mut plant,
        run,
        &mut log,
        &mut WallClock::default(),
        &AtomicBool::new(false),
    );
    let closed = log.finish().map(|_| ()).map_err(|e| e.to_string());
    drop(plant);
    std::thread::sleep(after.silence);
    stop.store(true, Ordering::Relaxed);
    (out.map_err(|e| e.to_string()), emu.join().unwrap(), closed)
}

/// `ticks` periods of goal torque `tau_nm` on every axis, the loop's way (a write a period).
pub fn write_ticks(plant: &mut DxlPlant<TTYPort>, ticks: u64, tau_nm: f64) {
    use fgil_core::control_loop::{Plant, Tick};
    let tau = vec![tau_nm; x7().n_axes()];
    for k in 0..ticks {
        let tick = Tick {
            k,
            t_ns: k * 2_000_000,
            t_secs: k as f64 * 0.002,
        };
        plant.write(0, tick, &tau).unwrap();
    }
}
