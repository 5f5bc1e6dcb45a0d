//! What a run prints.

/// One line of metrics, the out-of-distribution warning and the output paths.
pub fn print_run(o: &fgil_study::runs::RunOutput) {
    let s = &o.summary;
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    say!(
        "{}: IoU {:.3}, Chamfer {} mm, x RMSE {} mm, coverage {:.2}, {:.1} s simulated at {:.0}× real time, tick p99 {:.1} µs{}{}",
        o.driver,
        s.drawing.iou,
        opt(s.drawing.chamfer_mm),
        opt(s.x_rmse_mm),
        s.drawing.ink_coverage,
        s.run.secs,
        s.run.real_time_factor,
        s.run.timing.p99_us,
        s.run.fault.as_deref().map(|f| format!(" — FAULT: {f}")).unwrap_or_default(),
        if s.run.interrupted { " — interrupted, log closed" } else { "" },
    );
    if let Some(ood) = s.run.ood.as_ref().filter(|o| o.nn_steps_flagged > 0) {
        let worst = &ood.channels[0];
        say!(
            "out of distribution: {} of {} NN steps had an input beyond {} σ of training (worst: {} at {:.1} σ)",
            ood.nn_steps_flagged, ood.nn_steps, ood.threshold_sigma, worst.name, worst.max_sigma
        );
    }
    say!(
        "{} {} {}",
        o.mcap.display(),
        o.png.display(),
        o.mcap.with_file_name("summary.json").display()
    );
}
