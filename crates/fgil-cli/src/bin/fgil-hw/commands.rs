//! One function per subcommand of `fgil-hw`.

use crate::args::{
    BusArgs, CheckArgs, CollectArgs, Command, EmulateArgs, EncodeArgs, IdentifyArgs, OnStopArg,
    PlaybackArgs, PortArgs, RebootArgs, RunArgs, TeachArgs,
};
use anyhow::{bail, Context, Result};
use fgil_cli::models::{shipped_model, Shipped};
use fgil_cli::signals::stop_flag;
use fgil_core::robot::Profile;
use fgil_core::schedule::WallClock;
use fgil_emu::emulator::{Emulator, Faults, ServoTable};
use fgil_emu::sim_servos::SimServos;
use fgil_hw::arms::Arms;
use fgil_hw::bus::{Bus, CapturePort};
use fgil_hw::identify::calibration::Calibration;
use fgil_hw::plant::{check, describe_fault, DriverParams, DxlPlant};
use fgil_hw::run::{run_autonomous, HwOutcome, HwRun};
use fgil_hw::session::{run_session, Session};
use fgil_hw::table::hardware_error_names;
use fgil_log::record::UpperRecord;
use fgil_sim::autonomous::{setup_plant, RunVariation};
use fgil_study::session::Drawing;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Runs the command of `cli` on the arm its `--robot` names (read and checked first).
pub fn run_command(cli: crate::args::Cli) -> Result<ExitCode> {
    let p = &fgil_cli::models::robot_profile(&cli.robot)?;
    match cli.command {
        Command::Check(a) => check_arm(p, &a),
        Command::Run(a) => run(p, a).map(|()| ExitCode::SUCCESS),
        Command::Teach(a) => teach(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Playback(a) => playback(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Collect(a) => collect(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Identify(a) => identify(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Park(a) => park(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Limp(a) => limp(p, &a),
        Command::Reboot(a) => reboot(p, &a),
        Command::Emulate(a) => emulate(p, &a).map(|()| ExitCode::SUCCESS),
        Command::Encode(a) => encode_op(&a).map(|()| ExitCode::SUCCESS),
    }
}

/// Baud rates the X-series servos take (e-Manual, Baud Rate (8)).
const BAUDS: [u32; 8] = [
    9_600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000,
];

fn open(a: &BusArgs) -> Result<Bus<serialport::TTYPort>> {
    // a status waited for longer than a few periods leaves the arm on stale angles too long
    if !(a.timeout_ms.is_finite() && a.timeout_ms > 0.0 && a.timeout_ms <= 20.0) {
        bail!("--timeout-ms {}: above 0 and at most 20", a.timeout_ms);
    }
    if !BAUDS.contains(&a.baud) {
        bail!("--baud {}: one of {BAUDS:?}", a.baud);
    }
    let port = serialport::new(a.port.to_string_lossy(), a.baud)
        .timeout(Duration::from_millis(1))
        .open_native()
        .map_err(|e| {
            let hint = open_hint(&a.port, &e);
            anyhow::anyhow!(
                "cannot open the bus at {}: {e} ({hint}; see docs/hardware.md)",
                a.port.display()
            )
        })?;
    Ok(Bus::new(port, Duration::from_secs_f64(a.timeout_ms / 1e3)))
}

/// What to look at when the serial device at `path` does not open with `e`.
fn open_hint(path: &Path, e: &serialport::Error) -> &'static str {
    let not_a_tty = std::fs::metadata(path).is_ok_and(|m| m.is_file() || m.is_dir());
    match e.kind() {
        _ if not_a_tty => "it is a file or a directory, not a serial device",
        _ if e.description.contains("exclusive") => {
            "another program holds it: a run, ROBOTIS's Wizard, or this command twice"
        }
        serialport::ErrorKind::NoDevice => "is the arm's USB adapter plugged in?",
        serialport::ErrorKind::Io(std::io::ErrorKind::PermissionDenied) => {
            "are you in the `dialout` group?"
        }
        _ => "is the arm's USB adapter plugged in, and are you in the `dialout` group?",
    }
}

fn check_arm(p: &Profile, a: &CheckArgs) -> Result<ExitCode> {
    let cal = calibration(p, a.calibration.as_deref())?; // a bad file: said before the bus
    let mut bus = open(&a.bus)?;
    let reports = check(&mut bus, &fgil_hw::table::servo_map(p));
    say!(
        "| axis | ID | expected | found | firmware | temperature [°C] | voltage [V] | shut down |"
    );
    say!("|---|---:|---|---|---:|---:|---:|---|");
    let opt = |v: Option<String>| v.unwrap_or_else(|| "–".into());
    for (axis, r) in p.joint_names().iter().zip(&reports) {
        let found = r.answer.map(|(m, _)| {
            fgil_hw::table::Model::of_number(m).map_or(format!("model {m}"), |x| x.name().into())
        });
        say!(
            "| {axis} | {} | {} | {} | {} | {} | {} | {} |",
            r.servo.id,
            r.servo.model.name(),
            opt(found).replace('–', "no answer"),
            opt(r.answer.map(|(_, f)| f.to_string())),
            opt(r.temperature_c.map(|t| t.to_string())),
            opt(r.voltage_v.map(|v| format!("{v:.1}"))),
            opt(r.hardware_error.map(hardware_error_names))
        );
    }
    let bad = reports.iter().filter(|r| !r.ok()).count();
    let shut = reports
        .iter()
        .filter(|r| r.hardware_error.is_some())
        .count();
    let n = reports.len();
    if bad > 0 {
        eprintln!("{bad} of {n} servos missing or not the model expected");
    }
    if shut > 0 {
        eprintln!("{shut} of {n} servos shut down: `fgil-hw reboot --port …` restarts them");
    }
    if bad + shut > 0 {
        return Ok(ExitCode::FAILURE);
    }
    say!(
        "all {} servos answer with the models expected",
        reports.len()
    );
    say!("{}", calibration_summary(p, a.calibration.as_deref(), &cal));
    Ok(ExitCode::SUCCESS)
}

/// The calibration of `path`, or the nominal arm's.
/// The calibration of `path` (checked to be of an arm with the profile's axes), or the
/// nominal arm's.
fn calibration(p: &Profile, path: Option<&Path>) -> Result<Calibration> {
    let Some(file) = path else {
        return Ok(Calibration::nominal(p));
    };
    let cal = Calibration::read(file)?;
    cal.validate(p.n_axes()).with_context(|| {
        format!(
            "{}: not a calibration of the {} profile's arm",
            file.display(),
            p.name
        )
    })?;
    Ok(cal)
}

/// One line on the calibration a run would load.
fn calibration_summary(p: &Profile, path: Option<&Path>, cal: &Calibration) -> String {
    let Some(file) = path else {
        return "no calibration: the nominal torque constants, friction and pen (`fgil-hw identify` writes one; `--calibration FILE` loads it)".into();
    };
    let scales: Vec<String> = (p.joint_names().iter().zip(&cal.torque_scale))
        .filter(|(_, s)| **s != 1.0)
        .map(|(a, s)| format!("{a} ×{s:.3}"))
        .collect();
    format!(
        "calibration {}: torque constants {}, pen {:.0} g",
        file.display(),
        if scales.is_empty() {
            "nominal".into()
        } else {
            scales.join(", ")
        },
        cal.pen_mass_kg * 1e3
    )
}

/// `fgil-hw identify`: excitation, fit, file.
fn identify(p: &Profile, a: &IdentifyArgs) -> Result<()> {
    use fgil_hw::identify::{excite, fit::fit, Excitation};
    let pen_mass = a.pen_mass.unwrap_or(p.pen_mass_kg);
    if !(pen_mass.is_finite() && (0.0..=0.2).contains(&pen_mass)) {
        bail!("--pen-mass {pen_mass}: within 0–0.2 kg");
    }
    fgil_log::staged::check_destination(&a.out, "json", &[])?;
    let _rt = real_time(&a.port)?;
    let mut plant = arm(p, &a.port)?;
    let stop = stop_flag()?;
    // the lowest board of the setup (h = 0): the excitation stays clear of any
    let board_z_m = fgil_sim::board::BoardParams::at_height(&p.board, 0.0)?.surface_z_m();
    let rec = excite(&mut plant, &Excitation::from_profile(p), board_z_m, &stop)?;
    let cal = Calibration::from_fits(p, fit(p, &rec, pen_mass)?, pen_mass);
    cal.write(&a.out)?;
    for f in &cal.fits {
        let taken = cal.torque_scale[f.axis] == f.torque_scale;
        say!(
            "{}: torque constant ×{:.3} ± {:.3}, Coulomb {:.3} N·m, viscous {:.3} N·m·s/rad{}",
            p.joint_names()[f.axis],
            f.torque_scale,
            f.torque_scale_std,
            f.coulomb_nm,
            f.viscous_nms_per_rad,
            if taken {
                ""
            } else {
                " (not tight enough, or outside 0.7–1.3: nominal kept)"
            }
        );
    }
    let fitted: Vec<usize> = cal.fits.iter().map(|f| f.axis).collect();
    for &axis in p.nib_axes().iter().filter(|a| !fitted.contains(a)) {
        say!(
            "{}: no fit (a number was not finite): nominal kept",
            p.joint_names()[axis]
        );
    }
    say!("{}", a.out.display());
    Ok(())
}

fn reboot(p: &Profile, a: &RebootArgs) -> Result<ExitCode> {
    let known: Vec<u8> = fgil_hw::table::servo_map(p).iter().map(|s| s.id).collect();
    if let Some(id) = a.ids.iter().find(|id| !known.contains(id)) {
        bail!("--id {id}: not one of the arm's servos {known:?}");
    }
    let mut bus = open(&a.bus)?;
    let mut ids = a.ids.clone();
    ids.sort_unstable();
    ids.dedup();
    if ids.is_empty() {
        ids = shut_down(p, &mut bus)?;
    }
    if ids.is_empty() {
        say!("no servo reports a shutdown: nothing to reboot");
        return Ok(ExitCode::SUCCESS);
    }
    // every servo asked is rebooted, whatever another one answers
    let sent: Vec<_> = ids.iter().map(|&id| (id, bus.reboot(id))).collect();
    let mut clear = true;
    for (id, sent) in sent {
        let state = match sent {
            Err(e) => format!("the reboot was not acknowledged: {e}"),
            Ok(()) => restarted(&mut bus, id),
        };
        clear &= state.starts_with("restarted");
        say!("servo ID {id}: {state}");
    }
    Ok(if clear {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The arm's servos that report a shutdown; an error if one does not answer at all.
fn shut_down(p: &Profile, bus: &mut Bus<serialport::TTYPort>) -> Result<Vec<u8>> {
    let reports = check(bus, &fgil_hw::table::servo_map(p));
    let id = |r: &fgil_hw::plant::ServoReport| r.servo.id;
    let silent: Vec<u8> = reports
        .iter()
        .filter(|r| r.answer.is_none())
        .map(id)
        .collect();
    if !silent.is_empty() {
        bail!("servo IDs {silent:?} do not answer (is the arm's 12 V on?); `--id N` reboots one by its ID");
    }
    Ok(reports
        .iter()
        .filter(|r| r.hardware_error.is_some())
        .map(id)
        .collect())
}

/// How long a rebooted servo is given to answer again, and how often it is asked.
const REBOOT_WAIT: Duration = Duration::from_secs(3);
const REBOOT_POLL: Duration = Duration::from_millis(50);

/// Servo `id`'s state after its reboot, once it answers again (or the wait is over).
fn restarted(bus: &mut Bus<serialport::TTYPort>, id: u8) -> String {
    let t0 = std::time::Instant::now();
    loop {
        match bus.ping_alerted(id) {
            Ok((_, false)) => return "restarted, torque off, no error".into(),
            Ok((_, true)) => {
                let bits = bus.read_hardware_error(id).unwrap_or(0);
                return format!("still shut down: {}", hardware_error_names(bits));
            }
            Err(_) if t0.elapsed() < REBOOT_WAIT => std::thread::sleep(REBOOT_POLL),
            Err(e) => {
                let secs = REBOOT_WAIT.as_secs();
                return format!("does not answer {secs} s after its reboot: {e}");
            }
        }
    }
}

fn run(p: &Profile, a: RunArgs) -> Result<()> {
    // everything that can be refused is, before the bus is opened
    let _rt = real_time(&a.port)?;
    let model = match a.model {
        Some(m) => m,
        None => shipped_model(p, Shipped::Mlp, "--model")?,
    };
    let settings = a.settings.settings()?;
    let lower = fgil_study::runs::load_lower(p, &model)?;
    let record = UpperRecord::read(&a.upper, p)?;
    check_tolerance(a.start_tolerance)?;
    let log_path = run_log(&a.out, &[a.upper.as_path(), model.as_path()])?;
    let mut plant = arm(p, &a.port)?;
    let mut meta = record_metadata(p, "autonomous", &record, &a.upper)?;
    meta.insert("model".into(), model.display().to_string());
    let run = HwRun {
        upper: &record,
        lower: Some(lower),
        settings,
        start_tolerance_rad: a.start_tolerance,
    };
    let stopped = ("run", stopped_as(a.port.on_stop));
    logged((&log_path, p), &meta, stopped, |log, stop| {
        run_autonomous(&mut plant, run, log, &mut WallClock::default(), stop)
    })
}

/// The loop's thread real time if `--rt-priority` asks (held until the command returns).
fn real_time(port: &PortArgs) -> Result<Option<fgil_hw::realtime::RealTime>> {
    Ok(port
        .rt_priority
        .map(fgil_hw::realtime::RealTime::enter)
        .transpose()?)
}

/// What the arm was left as, in words, after a stop with `on_stop`.
fn stopped_as(on_stop: OnStopArg) -> &'static str {
    match on_stop {
        OnStopArg::Hold => "the arm braked; its servos hold it, the pen lifted",
        OnStopArg::Park => "the arm braked; its servos hold it at the rest pose",
        OnStopArg::Limp => "the arm braked and its torque is off",
    }
}

/// `fgil-hw park`: the rest pose, held by the servos.
fn park(p: &Profile, a: &BusArgs) -> Result<()> {
    let robot = p.robot()?;
    let params = DriverParams::from_profile(p, &robot);
    let mut plant = DxlPlant::connect(open(a)?, params, robot)?;
    let stop = stop_flag()?;
    let moved = plant.park(&stop)?;
    say!(
        "parked in {:.1} s ({:.3} rad off at most): the servos hold the arm, torque on; `fgil-hw limp` lets it go",
        moved.secs,
        moved.error_rad
    );
    Ok(())
}

/// `fgil-hw limp`: torque off, servo by servo on the bare bus, each write acknowledged: no
/// check of the driver's may stand between the user and a limp arm (a servo that shut down,
/// a slow adapter, a setting the driver refuses would otherwise leave it held).
fn limp(p: &Profile, a: &BusArgs) -> Result<ExitCode> {
    use fgil_hw::table::addr;
    let mut bus = open(a)?;
    let mut all = true;
    for s in fgil_hw::table::servo_map(p).iter() {
        let mut off = bus.patiently(|b| b.write(s.id, addr::TORQUE_ENABLE, &[0]));
        for _ in 0..2 {
            if off.is_err() {
                off = bus.patiently(|b| b.write(s.id, addr::TORQUE_ENABLE, &[0]));
            }
        }
        all &= off.is_ok();
        if let Err(e) = off {
            say!("servo ID {}: torque off not acknowledged: {e}", s.id);
        }
    }
    match all {
        true => say!("torque off: the arm is limp"),
        false => say!("the servos above may still hold their joints"),
    }
    Ok(if all {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// A run's log metadata: `mode`, the drawing and board of `record`, read from `upper`.
fn record_metadata(
    p: &Profile,
    mode: &str,
    record: &UpperRecord,
    upper: &Path,
) -> Result<BTreeMap<String, String>> {
    let height = format!("{}m", record.height_m);
    let mut meta = demo_metadata(p, mode, &record.drawing, &height)?;
    meta.insert("upper".into(), upper.display().to_string());
    Ok(meta)
}

fn check_tolerance(tol: f64) -> Result<()> {
    let max = fgil_hw::plant::MAX_START_TOLERANCE_RAD;
    if !(tol.is_finite() && tol > 0.0 && tol <= max) {
        bail!(
            "--start-tolerance {tol}: between 0 and {max} rad (half the supervisor's tracking \
             bound: an arm that stood farther off would be stopped at the first tick)"
        );
    }
    Ok(())
}

/// `out/run.mcap`, checked (a directory, none of `inputs`) and its directory made.
fn run_log(out: &Path, inputs: &[&Path]) -> Result<std::path::PathBuf> {
    if out.is_file() {
        bail!("--out {}: a file, not a directory", out.display());
    }
    let log_path = out.join("run.mcap");
    fgil_log::staged::check_destination(&log_path, "mcap", inputs)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    Ok(log_path)
}

/// The simulated arm `emulate` serves: at a record's start, or one arm of a demonstration.
fn emulated_arm(p: &Profile, a: &EmulateArgs) -> Result<fgil_sim::sim_plant::SimArmPlant> {
    let height_m = fgil_sim::units::parse_length(&a.height)?;
    let drawing = match (&a.upper, &a.shape, &a.text) {
        (Some(upper), None, None) => {
            let record = UpperRecord::read(upper, p)?;
            let var = RunVariation::from_seed(a.seed, p);
            return Ok(setup_plant(p, &record, height_m, &var)?.0);
        }
        (None, Some(shape), None) => Drawing::Shape(shape.clone()),
        (None, None, Some(text)) => Drawing::Text {
            text: text.clone(),
            char_height_m: fgil_sim::units::parse_length(&a.char_height)?,
        },
        _ => bail!("give one of --upper, --shape or --text"),
    };
    let job = fgil_study::session::TrialJob {
        profile: p.clone(),
        mode: fgil_sim::scene::Mode::Bilateral,
        drawing,
        height_m,
        seed: a.seed,
        out: PathBuf::new(), // nothing is logged
        log_timing: false,
    };
    let spec = fgil_study::session::spec_of(&job)?;
    let prepared = fgil_sim::scene::prepare(&spec)?;
    say!(
        "the {} of the demonstration: {:.2} s of the operator's plan",
        if a.operator { "leader" } else { "follower" },
        prepared.plan_secs()
    );
    Ok(fgil_sim::scene::bus_demonstration_arm(
        &spec, &prepared, a.operator,
    )?)
}

fn emulate(p: &Profile, a: &EmulateArgs) -> Result<()> {
    if a.link.exists() || a.link.is_symlink() {
        bail!(
            "{} exists; the emulator makes it, give a new path",
            a.link.display()
        );
    }
    if let Some(truth) = &a.truth {
        fgil_log::staged::check_destination(truth, "mcap", &[])?;
    }
    let plant = emulated_arm(p, a)?;
    let (master, slave) = serialport::TTYPort::pair().context("opening a pseudo-terminal pair")?;
    let name = serialport::SerialPort::name(&slave).context("the pseudo-terminal has no name")?;
    std::os::unix::fs::symlink(&name, &a.link)
        .with_context(|| format!("linking {}", a.link.display()))?;
    let mut tables = ServoTable::of_arm(p);
    let mut backend = SimServos::new(plant, &mut tables).map_err(anyhow::Error::msg)?;
    if a.truth.is_some() {
        backend.truth = Some(Vec::new());
    }
    let mut emu = Emulator::new(
        master,
        &fgil_hw::table::servo_map(p),
        backend,
        Faults::default(),
    );
    emu.servos = tables;
    say!(
        "emulating the {} profile's {} servos on {} ({name}); Ctrl-C stops",
        p.name,
        p.n_axes(),
        a.link.display()
    );
    let stop = stop_flag()?;
    let served = emu.run(&stop).map_err(anyhow::Error::msg);
    let _ = std::fs::remove_file(&a.link);
    drop(slave); // held open until here, so that the master never sees a hang-up
    if let Some(truth) = &a.truth {
        write_truth(p, truth, emu.backend())?;
    }
    served
}

/// The ground truth `servos` kept, as the simulator logs a run (its board in the metadata),
/// written to a temporary name and moved into place.
fn write_truth(p: &Profile, path: &Path, servos: &SimServos) -> Result<()> {
    use fgil_log::write::Topic;
    let mut meta: BTreeMap<String, String> = servos.board().log_metadata().into_iter().collect();
    meta.insert("format".into(), "fgil-log/1".into());
    meta.insert("plant".into(), "emulated".into());
    meta.insert("axes".into(), p.joint_names().join(","));
    let staged = fgil_log::staged::Staged::new(path);
    let mut log = fgil_log::TrialLog::create(staged.path(), &meta)?;
    log.show_arm(p)?;
    let (mut ink, mut periods) = (servos.ink_world_m.iter().peekable(), 0);
    for (t_ns, [theta, omega, tau]) in servos.truth.iter().flatten() {
        // no RFOB here: the torque each joint got goes on the applied-torque topic
        log.joints(
            Topic::FollowerJoints,
            *t_ns,
            &p.joint_names(),
            theta,
            omega,
            &[],
        )?;
        log.joints(
            Topic::FollowerTauRef,
            *t_ns,
            &p.joint_names(),
            &[],
            &[],
            tau,
        )?;
        while let Some((_, p)) = ink.next_if(|(t, _)| t <= t_ns) {
            log.ink(*t_ns, *p)?;
        }
        log.maybe_flush(*t_ns)?;
        periods += 1;
    }
    log.finish()?;
    staged.commit()?;
    say!(
        "{}: {periods} periods, {} ink points",
        path.display(),
        servos.ink_world_m.len()
    );
    Ok(())
}

fn encode_op(a: &EncodeArgs) -> Result<()> {
    let num = |s: &String| -> Result<u32> {
        s.parse::<u32>()
            .with_context(|| format!("{s:?} is not a number"))
    };
    let byte = |s: &String| -> Result<u8> {
        u8::try_from(num(s)?).with_context(|| format!("{s} is not a byte"))
    };
    let word = |s: &String| -> Result<u16> {
        u16::try_from(num(s)?).with_context(|| format!("{s} is not 16-bit"))
    };
    // the driver's own calls on a port that records them and never answers
    let mut bus = Bus::new(CapturePort::default(), Duration::ZERO);
    let (op, rest) = a.op.split_first().context("no operation")?;
    let sent = match (op.as_str(), rest) {
        ("ping", [id]) => bus.ping(servo_id(id)?).map(|_| ()),
        ("read", [id, address, len]) => bus.read(
            servo_id(id)?,
            word(address)?,
            &mut vec![0; usize::from(word(len)?)],
        ),
        ("write", [id, address, data @ ..]) if !data.is_empty() => bus.write(
            servo_id(id)?,
            word(address)?,
            &data.iter().map(byte).collect::<Result<Vec<_>>>()?,
        ),
        ("sync-read", [address, len, ids @ ..]) if !ids.is_empty() => {
            let ids = ids.iter().map(servo_id).collect::<Result<Vec<_>>>()?;
            let len = word(len)?;
            bus.sync_read(
                &ids,
                word(address)?,
                len,
                &mut vec![0; ids.len() * usize::from(len)],
            )
        }
        ("reboot", [id]) => bus.reboot(servo_id(id)?),
        ("sync-write", [address, len, items @ ..]) if !items.is_empty() => {
            let len = word(len)?;
            let (ids, data) = sync_write_items(items, len)?;
            bus.sync_write(&ids, word(address)?, len, &data)
        }
        _ => bail!("unknown operation {:?}; see --help", a.op.join(" ")),
    };
    match sent {
        Ok(()) | Err(fgil_hw::bus::BusError::Timeout { .. }) => {}
        Err(e) => bail!(e),
    }
    say!(
        "{}",
        bus.last_sent()
            .iter()
            .map(|b| format!("{b:02X}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}

/// `ID:HEX` items of a sync write, each `len` bytes: the IDs and their data in order.
fn sync_write_items(items: &[String], len: u16) -> Result<(Vec<u8>, Vec<u8>)> {
    let (mut ids, mut data) = (Vec::new(), Vec::new());
    for item in items {
        let (id, hex) = item
            .split_once(':')
            .with_context(|| format!("{item:?}: ID:HEX"))?;
        let bytes = parse_hex(hex)?;
        if bytes.len() != usize::from(len) {
            bail!("{item:?}: {} bytes, the length is {len}", bytes.len());
        }
        ids.push(servo_id(&id.to_string())?);
        data.extend(bytes);
    }
    Ok((ids, data))
}

fn parse_hex(hex: &str) -> Result<Vec<u8>> {
    if hex.len() % 2 != 0 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        bail!("{hex:?}: an even number of hex digits");
    }
    (0..hex.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&hex[i..i + 2], 16).with_context(|| format!("{hex:?} is not hex"))
        })
        .collect()
}

/// The metadata of a demonstration log, as the simulator writes it (so that `run` reads a
/// teaching from the real arm like a simulated one).
fn demo_metadata(
    p: &Profile,
    mode: &str,
    drawing: &str,
    height: &str,
) -> Result<BTreeMap<String, String>> {
    let height_m = fgil_sim::units::parse_length(height)?;
    let board = fgil_sim::board::BoardParams::at_height(&p.board, height_m)?;
    let mut meta: BTreeMap<String, String> = board.log_metadata().into_iter().collect();
    for (k, v) in [
        ("format", "fgil-log/1"),
        ("mode", mode),
        ("plant", "hardware"),
        ("drawing", drawing),
    ] {
        meta.insert(k.into(), v.into());
    }
    Ok(meta)
}

/// Connects an arm (after the checks that need no bus).
fn arm(p: &Profile, a: &PortArgs) -> Result<DxlPlant<serialport::TTYPort>> {
    if !(a.ramp_secs.is_finite() && (0.0..=10.0).contains(&a.ramp_secs)) {
        bail!("--ramp-secs {}: between 0 and 10", a.ramp_secs);
    }
    let cal = calibration(p, a.calibration.as_deref())?;
    let robot = cal.robot(p)?;
    let mut params = DriverParams::from_profile(p, &robot);
    params.ramp_secs = a.ramp_secs;
    params.on_stop = a.on_stop.into();
    params.calibration = cal;
    params.set_max_gap_secs(a.max_gap_ms / 1e3); // DriverParams::validate refuses a bad value
    Ok(DxlPlant::connect(open(&a.bus)?, params, robot)?)
}

/// Runs `session` on `arms` into the staged log `out`; prints the loop's timing.
fn logged_session(
    mut arms: Arms<serialport::TTYPort>,
    session: Session,
    (out, p): (&Path, &Profile),
    meta: &BTreeMap<String, String>,
    on_stop: OnStopArg,
) -> Result<()> {
    let stopped = ("session", stopped_as(on_stop));
    logged((out, p), meta, stopped, |log, stop| {
        run_session(&mut arms, session, log, &mut WallClock::default(), stop)
    })
}

/// `work` into a log at `out` (staged: committed once closed, kept whatever happened), its
/// account printed; a plant fault that ended it is an error, `(what, braked)` in its words.
fn logged(
    (out, p): (&Path, &Profile),
    meta: &BTreeMap<String, String>,
    (what, braked): (&str, &str),
    work: impl FnOnce(
        &mut fgil_log::TrialLog,
        &std::sync::atomic::AtomicBool,
    ) -> Result<HwOutcome, fgil_hw::error::HwError>,
) -> Result<()> {
    let staged = fgil_log::staged::Staged::new(out);
    let mut log = fgil_log::TrialLog::create(staged.path(), meta)?;
    log.show_arm(p)?;
    let stop = stop_flag()?;
    let outcome = work(&mut log, &stop);
    // the log is the record of what the arm did: kept under its name whatever ended the run
    // (a faulted run's stayed under its partial name, unprinted), unless it holds no tick (an
    // interrupt during set-up replaced the previous log with an unreadable one)
    let closed = log.finish().map_err(anyhow::Error::from);
    let has_ticks = match &outcome {
        Ok(o) => o.end.ticks > 0,
        Err(_) => fgil_log::read::read_trial(staged.path(), Default::default()).is_ok(),
    };
    let kept = match (closed, has_ticks) {
        (Ok(_), false) => {
            staged.discard();
            Ok(None)
        }
        (Ok(_), true) => staged.commit().map(Some).map_err(anyhow::Error::from),
        (Err(e), _) => Err(e),
    };
    match (&outcome, &kept) {
        (_, Ok(Some(path))) => say!("{}", path.display()),
        (_, Ok(None)) => eprintln!("no tick ran: no log written (a previous one stays)"),
        (Err(_), Err(e)) => eprintln!("the log was not kept: {e:#}"),
        (Ok(_), Err(_)) => {}
    }
    let out = outcome?; // the run's error first: it is the cause
    kept?;
    print_outcome(&out);
    match (out.end.plant_fault, out.end.fault) {
        (Some(f), _) => bail!("the {what} stopped: {} ({braked})", describe_fault(&f)),
        // the runtime's or the supervisor's fault: the arm braked for the brake time
        (None, Some(f)) => bail!("the {what} stopped on a fault: {f} ({braked})"),
        (None, None) => Ok(()),
    }
}

fn print_outcome(out: &HwOutcome) {
    let s = &out.stats;
    let (mean, std) = s.period_mean_std_secs().unwrap_or((0.0, 0.0));
    say!(
        "{} ticks, period {:.3} ± {:.3} ms (max {:.3} ms), {} missed, compute p99 {:.0} µs{}{}",
        out.end.ticks,
        mean * 1e3,
        std * 1e3,
        s.max_period_secs * 1e3,
        s.missed,
        s.compute_quantile_secs(0.99)
            .filter(|c| c.is_finite())
            .unwrap_or(s.max_compute_secs)
            * 1e6,
        match (out.end.plant_fault, out.end.fault) {
            (Some(f), _) => format!(" — stopped: {}", describe_fault(&f)),
            (None, Some(f)) => format!(" — stopped on a fault: {f}"),
            (None, None) => String::new(),
        },
        if out.end.interrupted {
            " — interrupted"
        } else {
            ""
        }
    );
    if out.log_dropped > 0 {
        say!(
            "the disk fell behind: {} log entries dropped (an event in the log says so)",
            out.log_dropped
        );
    }
}

fn teach(p: &Profile, a: &TeachArgs) -> Result<()> {
    let _rt = real_time(&a.port)?;
    let meta = demo_metadata(p, "direct_teaching", &a.drawing, &a.height)?;
    fgil_log::staged::check_destination(&a.out, "mcap", &[])?;
    if !(a.secs.is_finite() && a.secs > 0.0 && a.secs <= 3600.0) {
        bail!("--secs {}: between 0 and 3600", a.secs);
    }
    let arms = Arms {
        follower: arm(p, &a.port)?,
        leader: None,
    };
    let on_stop = a.port.on_stop;
    logged_session(
        arms,
        Session::Teach { secs: a.secs },
        (&a.out, p),
        &meta,
        on_stop,
    )
}

fn playback(p: &Profile, a: &PlaybackArgs) -> Result<()> {
    let _rt = real_time(&a.port)?;
    let settings = a.end.settings()?;
    let record = UpperRecord::read(&a.upper, p)?;
    check_tolerance(a.start_tolerance)?;
    let out = run_log(&a.out, &[a.upper.as_path()])?;
    let mut plant = arm(p, &a.port)?;
    let meta = record_metadata(p, "playback", &record, &a.upper)?;
    let run = HwRun {
        upper: &record,
        lower: None,
        settings,
        start_tolerance_rad: a.start_tolerance,
    };
    let stopped = ("playback", stopped_as(a.port.on_stop));
    logged((&out, p), &meta, stopped, |log, stop| {
        run_autonomous(&mut plant, run, log, &mut WallClock::default(), stop)
    })
}

fn collect(p: &Profile, a: &CollectArgs) -> Result<()> {
    let _rt = real_time(&a.port)?;
    let meta = demo_metadata(p, "bilateral", "hardware", &a.height)?;
    fgil_log::staged::check_destination(&a.out, "mcap", &[])?;
    let same = match (a.leader_port.canonicalize(), a.port.bus.port.canonicalize()) {
        (Ok(l), Ok(f)) => l == f,
        _ => a.leader_port == a.port.bus.port,
    };
    if same {
        bail!("--leader-port is the follower's --port; each arm has its own bus");
    }
    let follower = arm(p, &a.port)?;
    // the leader is another arm: `--calibration` is the follower's, the leader nominal
    let leader = arm(
        p,
        &PortArgs {
            bus: BusArgs {
                port: a.leader_port.clone(),
                ..a.port.bus.clone()
            },
            calibration: None,
            ..a.port
        },
    )?;
    logged_session(
        Arms {
            follower,
            leader: Some(leader),
        },
        Session::Bilateral { secs: a.secs },
        (&a.out, p),
        &meta,
        a.port.on_stop,
    )
}

/// A servo ID (0–252: 253–255 are the header's and the broadcast's).
fn servo_id(s: &String) -> Result<u8> {
    let id: u8 = s.parse().with_context(|| format!("{s:?} is not an ID"))?;
    if id > 252 {
        bail!("ID {id}: servo IDs are 0–252");
    }
    Ok(id)
}
