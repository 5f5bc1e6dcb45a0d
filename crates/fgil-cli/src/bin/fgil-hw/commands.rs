//! One function per subcommand of `fgil-hw`.

use crate::args::{Command, EmulateArgs, EncodeArgs, PortArgs, RunArgs};
use crate::models::{shipped_model, Shipped};
use crate::signals::stop_flag;
use anyhow::{bail, Context, Result};
use fgil_core::blocks::pid::NnPidGains;
use fgil_core::robot::{crane_x7, Robot};
use fgil_core::schedule::WallClock;
use fgil_hw::bus::{Bus, CapturePort};
use fgil_hw::emulator::{Emulator, Faults, ServoTable};
use fgil_hw::plant::{check, DriverParams, DxlPlant};
use fgil_hw::run::{run_autonomous, HwRun};
use fgil_hw::sim_servos::SimServos;
use fgil_hw::table::CRANE_X7;
use fgil_sim::autonomous::{setup_plant, AutoSpec, Driver, RunVariation, UpperRecord};
use std::process::ExitCode;
use std::time::Duration;

/// Runs `command`.
pub fn run_command(command: Command) -> Result<ExitCode> {
    match command {
        Command::Check(a) => check_arm(&a),
        Command::Run(a) => run(a).map(|()| ExitCode::SUCCESS),
        Command::Emulate(a) => emulate(&a).map(|()| ExitCode::SUCCESS),
        Command::Encode(a) => encode_op(&a).map(|()| ExitCode::SUCCESS),
    }
}

fn open(a: &PortArgs) -> Result<Bus<serialport::TTYPort>> {
    if !(a.timeout_ms.is_finite() && a.timeout_ms > 0.0 && a.timeout_ms <= 1000.0) {
        bail!("--timeout-ms {}: between 0 and 1000", a.timeout_ms);
    }
    let port = serialport::new(a.port.to_string_lossy(), a.baud)
        .timeout(Duration::from_millis(1))
        .open_native()
        .with_context(|| {
            format!(
                "cannot open the bus at {} (is the arm's USB adapter plugged in, and are you in the `dialout` group? see docs/hardware.md)",
                a.port.display()
            )
        })?;
    Ok(Bus::new(port, Duration::from_secs_f64(a.timeout_ms / 1e3)))
}

fn check_arm(a: &PortArgs) -> Result<ExitCode> {
    let mut bus = open(a)?;
    let reports = check(&mut bus, &CRANE_X7);
    say!("| axis | ID | expected | found | firmware | temperature [°C] | voltage [V] |");
    say!("|---|---:|---|---|---:|---:|---:|");
    let opt = |v: Option<String>| v.unwrap_or_else(|| "–".into());
    for (axis, r) in crane_x7::AXES.iter().zip(&reports) {
        let found = r.answer.map(|(m, _)| {
            fgil_hw::table::Model::of_number(m).map_or(format!("model {m}"), |x| x.name().into())
        });
        say!(
            "| {axis} | {} | {} | {} | {} | {} | {} |",
            r.servo.id,
            r.servo.model.name(),
            opt(found).replace('–', "no answer"),
            opt(r.answer.map(|(_, f)| f.to_string())),
            opt(r.temperature_c.map(|t| t.to_string())),
            opt(r.voltage_v.map(|v| format!("{v:.1}")))
        );
    }
    let bad = reports.iter().filter(|r| !r.ok()).count();
    if bad > 0 {
        eprintln!(
            "{bad} of {} servos missing or not the model expected",
            reports.len()
        );
        return Ok(ExitCode::FAILURE);
    }
    say!(
        "all {} servos answer with the models expected",
        reports.len()
    );
    Ok(ExitCode::SUCCESS)
}

fn run(a: RunArgs) -> Result<()> {
    // everything that can be refused is, before the bus is opened
    let model = match a.model {
        Some(m) => m,
        None => shipped_model(Shipped::Mlp)?,
    };
    let lower = fgil_study::runs::load_lower(&model)?;
    let gains = NnPidGains::new(a.kp, a.ki, a.kd);
    gains.validate()?;
    let record = UpperRecord::read(&a.upper)?;
    if !(a.start_tolerance.is_finite() && a.start_tolerance > 0.0 && a.start_tolerance <= 0.5) {
        bail!(
            "--start-tolerance {}: between 0 and 0.5 rad",
            a.start_tolerance
        );
    }
    let log_path = a.out.join("run.mcap");
    if a.out.is_file() {
        bail!("--out {}: a file, not a directory", a.out.display());
    }
    fgil_log::staged::check_destination(&log_path, "mcap", &[a.upper.as_path(), model.as_path()])?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let robot = Robot::crane_x7_with_pen()?;
    let bus = open(&a.port)?;
    let mut plant = DxlPlant::connect(bus, DriverParams::crane_x7(&robot), robot)?;
    let staged = fgil_log::staged::Staged::new(&log_path);
    let meta = [
        ("mode", "autonomous"),
        ("plant", "hardware"),
        ("format", "fgil-log/1"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .chain([
        ("upper".to_string(), a.upper.display().to_string()),
        ("model".to_string(), model.display().to_string()),
    ])
    .collect();
    let mut log = fgil_log::TrialLog::create(staged.path(), &meta)?;
    let run = HwRun {
        upper: &record,
        lower,
        pid: Some(gains),
        start_tolerance_rad: a.start_tolerance,
        settle_secs: 0.5,
    };
    let stop = stop_flag()?;
    let outcome = run_autonomous(&mut plant, run, &mut log, &mut WallClock::default(), &stop);
    let closed = log.finish();
    let out = outcome?;
    closed?;
    let path = staged.commit()?;
    let s = &out.stats;
    let (mean, std) = s.period_mean_std_secs().unwrap_or((0.0, 0.0));
    say!(
        "{} ticks, period {:.3} ± {:.3} ms (max {:.3} ms), {} missed, compute p99 {:.0} µs{}{}",
        out.end.ticks,
        mean * 1e3,
        std * 1e3,
        s.max_period_secs * 1e3,
        s.missed,
        s.compute_quantile_secs(0.99).unwrap_or(0.0) * 1e6,
        out.end
            .plant_fault
            .map(|f| format!(" — stopped: {f}"))
            .unwrap_or_default(),
        if out.end.interrupted {
            " — interrupted"
        } else {
            ""
        }
    );
    say!("{}", path.display());
    if let Some(f) = out.end.plant_fault {
        bail!("the run stopped: {f} (the arm braked and its torque is off)");
    }
    Ok(())
}

fn emulate(a: &EmulateArgs) -> Result<()> {
    let record = UpperRecord::read(&a.upper)?;
    let height_m = fgil_sim::units::parse_length(&a.height)?;
    if a.link.exists() || a.link.is_symlink() {
        bail!(
            "{} exists; the emulator makes it, give a new path",
            a.link.display()
        );
    }
    let spec = AutoSpec {
        upper: record,
        height_m,
        driver: Driver::Playback,
        seed: a.seed,
        log_timing: false,
    };
    let (plant, _) = setup_plant(&spec, &RunVariation::from_seed(a.seed))?;
    let (master, slave) = serialport::TTYPort::pair().context("opening a pseudo-terminal pair")?;
    let name = serialport::SerialPort::name(&slave).context("the pseudo-terminal has no name")?;
    std::os::unix::fs::symlink(&name, &a.link)
        .with_context(|| format!("linking {}", a.link.display()))?;
    let mut tables: Vec<ServoTable> = CRANE_X7.iter().copied().map(ServoTable::new).collect();
    let backend = SimServos::new(plant, &mut tables).map_err(anyhow::Error::msg)?;
    let mut emu = Emulator::new(master, &CRANE_X7, backend, Faults::default());
    emu.servos = tables;
    say!(
        "emulating the CRANE-X7's {} servos on {} ({name}); Ctrl-C stops",
        CRANE_X7.len(),
        a.link.display()
    );
    let stop = stop_flag()?;
    let served = emu.run(&stop).map_err(anyhow::Error::msg);
    let _ = std::fs::remove_file(&a.link);
    drop(slave); // held open until here, so that the master never sees a hang-up
    served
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
        ("ping", [id]) => bus.ping(byte(id)?).map(|_| ()),
        ("read", [id, address, len]) => bus.read(
            byte(id)?,
            word(address)?,
            &mut vec![0; usize::from(word(len)?)],
        ),
        ("write", [id, address, data @ ..]) if !data.is_empty() => bus.write(
            byte(id)?,
            word(address)?,
            &data.iter().map(byte).collect::<Result<Vec<_>>>()?,
        ),
        ("sync-read", [address, len, ids @ ..]) if !ids.is_empty() => {
            let ids = ids.iter().map(byte).collect::<Result<Vec<_>>>()?;
            let len = word(len)?;
            bus.sync_read(
                &ids,
                word(address)?,
                len,
                &mut vec![0; ids.len() * usize::from(len)],
            )
        }
        ("sync-write", [address, len, items @ ..]) if !items.is_empty() => {
            let (mut ids, mut data) = (Vec::new(), Vec::new());
            for item in items {
                let (id, hex) = item
                    .split_once(':')
                    .with_context(|| format!("{item:?}: ID:HEX"))?;
                ids.push(byte(&id.to_string())?);
                data.extend(parse_hex(hex)?);
            }
            bus.sync_write(&ids, word(address)?, word(len)?, &data)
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

fn parse_hex(hex: &str) -> Result<Vec<u8>> {
    if hex.len() % 2 != 0 {
        bail!("{hex:?}: an even number of hex digits");
    }
    (0..hex.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&hex[i..i + 2], 16).with_context(|| format!("{hex:?} is not hex"))
        })
        .collect()
}
