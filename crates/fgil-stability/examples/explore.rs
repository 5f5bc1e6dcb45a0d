use fgil_core::nn::WeightFile;
use fgil_core::robot::{crane_x7, Robot};
use fgil_core::runtime::RuntimeParams;
use fgil_core::blocks::NnPidGains;
use fgil_sim::board::BoardParams;
use fgil_sim::autonomous::RunVariation;
use fgil_stability::linearizer::Linearizer;
use fgil_stability::operating::{operating_points, LogLayout};
use fgil_stability::map::trace;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let log = &args[1];
    let every: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(5);
    let trial = fgil_log::read::read_trial(std::path::Path::new(log), Default::default()).unwrap();
    let h: f64 = trial.metadata["board_height_m"].parse().unwrap();
    let seed: u64 = trial.metadata["seed"].parse().unwrap();
    let off = RunVariation::from_seed(seed).board_offset_m;
    let board = BoardParams::at_height((h + off).clamp(0.0, 0.05)).unwrap();
    let limits = Robot::crane_x7_with_pen().unwrap().joints().iter().map(|j| (j.lower, j.upper)).collect();
    let rt = RuntimeParams::crane_x7(limits);
    let wf = WeightFile::read("assets/models/mlp/mlp.safetensors").unwrap();
    let lin = Linearizer::crane_x7(&wf, board.clone(), rt.clone()).unwrap();
    let layout = LogLayout { learned: &crane_x7::LEARNED_AXES, tau_max_nm: &crane_x7::TAU_MAX_NM, surface_z_m: board.surface_z_m(), ticks_per_step: 10 };
    let ops = operating_points(&trial, &layout, every).unwrap();
    let t0 = std::time::Instant::now();
    let steps: Vec<_> = ops.iter().map(|o| lin.step(o).unwrap()).collect();
    eprintln!("{} steps linearized in {:.2} s", steps.len(), t0.elapsed().as_secs_f64());
    {
        let s = &steps[steps.len() / 2];
        let d = 7;
        let diag: Vec<String> = (0..d).map(|j| format!("{:.3}", s.net_upper[(j, j)])).collect();
        println!("dθ̂_j/dθ^u_j at mid run: {:?}", diag);
        let diagw: Vec<String> = (0..d).map(|j| format!("{:.3}", s.net_upper[(d + j, j)])).collect();
        println!("dθ̂̇_j/dθ^u_j: {:?}", diagw);
    }
    let contact: Vec<bool> = ops.iter().map(|o| o.normal_n > 0.0).collect();
    let dt = lin.nn_period_secs();
    let tr = trace(&steps, None, dt);
    let c = tr.cell();
    println!("no PID: max {:.3} median {:.3} unstable {:.2} f {:.2}", c.rho_max, c.rho_median, c.unstable_share, c.freq_hz);
    for (kp, kd) in [(0.0,0.0),(0.4,0.0),(0.8,0.0),(1.2,0.0),(1.6,0.0),(2.0,0.0),(2.4,0.0),(3.2,0.0),(4.0,0.0),(6.0,0.0),(8.0, 0.0),(1.6,0.2),(1.6,0.4),(1.6,0.6),(1.6,0.8),(1.6,1.0),(1.6,1.5),(1.6,2.0),(2.0,0.2)] {
        let pid = lin.pid(NnPidGains::new(kp, 0.0, kd)).unwrap();
        let t0 = std::time::Instant::now();
        let tr = trace(&steps, Some(&pid), dt);
        let c = tr.cell();
        let rc: Vec<f64> = tr.rho.iter().zip(&contact).filter(|(_, c)| **c).map(|(r, _)| *r).collect();
        let rf: Vec<f64> = tr.rho.iter().zip(&contact).filter(|(_, c)| !**c).map(|(r, _)| *r).collect();
        let cut: Vec<_> = steps.iter().map(|s| { let mut s = s.clone(); s.observe.fill(0.0); s.from_command.fill(0.0); s }).collect();
        let tc = trace(&cut, Some(&pid), dt).cell();
        print!("[pred-loop only: median {:.3} f {:.1}] ", tc.rho_median, tc.freq_hz);
        println!("kp {kp:.1} kd {kd:.1}: max {:.3} median {:.3} unstable {:.2} f {:.2} Hz | contact median {:.3} free median {:.3} ({:.2}s)", c.rho_max, c.rho_median, c.unstable_share, c.freq_hz, fgil_stability::map::median(&rc), fgil_stability::map::median(&rf), t0.elapsed().as_secs_f64());
    }
}
#[allow(dead_code)]
fn unused() {}
