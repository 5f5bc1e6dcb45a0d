use fgil_core::blocks::NnPidGains;
use fgil_stability::sweep::*;
fn main() {
    let setup = SweepSetup { model: "assets/models/mlp/mlp.safetensors".into(), upper: "/work/scratch/circle.mcap".into(), height_m: 0.0, seed: 0 };
    let stop = std::sync::atomic::AtomicBool::new(false);
    let lines = [GainLine::new(Varied::Kp, NnPidGains::new(0.0, 0.0, 0.0), &[0.0, 0.8, 1.6, 2.0, 2.4, 2.8, 3.2, 4.0]), GainLine::new(Varied::Kd, NnPidGains::new(1.6, 0.0, 0.0), &[0.0, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0])];
    for l in &lines {
        for g in &l.gains {
            let dir = std::path::PathBuf::from(format!("/work/scratch/sweep/{}_{:.2}", l.varied.name(), l.varied.of(g)));
            let r = run_at(&setup, *g, &dir, &stop).unwrap();
            println!("{:?}: alt cmd {:.2} meas {:.2} | meas {:.2} cmd {:.2} xrmse {:?} iou {:.3} tau0 {:.2} fault {:?}", r.gains, r.alternation_command, r.alternation_measured, r.index_measured, r.index_command, r.x_rmse_mm, r.iou, r.peak_base_tau_nm, r.fault);
        }
    }
}
