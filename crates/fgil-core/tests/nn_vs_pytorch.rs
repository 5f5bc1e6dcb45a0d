#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! MLP and LSTM kernels against PyTorch on the same weights and inputs
//! (fixtures from `python/tools/make_nn_fixtures.py`).

use fgil_core::nn::Network;
use fgil_core::nn::{KernelChoice, KernelOptions, Lstm, Mlp, WeightFile, WeightPrecision};
use safetensors::SafeTensors;
use std::path::PathBuf;

const TOL: f32 = 2e-6;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

struct Io {
    x: Vec<f32>,
    x_n: Vec<f32>,
    y_n: Vec<f32>,
    y: Vec<f32>,
}

fn io(name: &str) -> Io {
    let bytes = std::fs::read(fixture(name)).unwrap();
    let st = SafeTensors::deserialize(&bytes).unwrap();
    let get = |k: &str| -> Vec<f32> {
        st.tensor(k)
            .unwrap()
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    };
    Io {
        x: get("x"),
        x_n: get("x_n"),
        y_n: get("y_n"),
        y: get("y"),
    }
}

fn worst(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

fn options() -> [KernelOptions; 2] {
    [KernelChoice::Auto, KernelChoice::Portable].map(|choice| KernelOptions {
        choice,
        precision: WeightPrecision::F32,
    })
}

#[test]
fn mlp_equals_pytorch() {
    let io = io("nn_mlp_io.safetensors");
    for opts in options() {
        let mut mlp = Mlp::from_file(
            WeightFile::read(fixture("nn_mlp.safetensors")).unwrap(),
            opts,
        )
        .unwrap();
        let (din, dout) = (mlp.input_dim(), mlp.output_dim());
        let steps = io.x.len() / din;
        let (mut y_n, mut y) = (vec![0.0; steps * dout], vec![0.0; steps * dout]);
        for k in 0..steps {
            mlp.forward_normalized(
                &io.x_n[k * din..(k + 1) * din],
                &mut y_n[k * dout..(k + 1) * dout],
            )
            .unwrap();
            mlp.forward(
                &io.x[k * din..(k + 1) * din],
                &mut y[k * dout..(k + 1) * dout],
            )
            .unwrap();
        }
        let (e_n, e) = (worst(&y_n, &io.y_n), worst(&y, &io.y));
        eprintln!("{opts:?}: MLP max |Δ| normalized {e_n:.2e}, physical {e:.2e}");
        assert!(e_n <= TOL, "normalized {e_n}");
        // Physical outputs are μ + σ·ỹ with σ ≤ 2: the same bound scaled.
        assert!(e <= 2.0 * TOL + 1e-6, "physical {e}");
        let mut batched = vec![0.0; steps * dout];
        mlp.forward_batch(&io.x, &mut batched).unwrap();
        assert!(
            worst(&batched, &io.y) <= 2.0 * TOL + 1e-6,
            "batched {}",
            worst(&batched, &io.y)
        );
    }
}

#[test]
fn lstm_equals_pytorch_step_by_step_with_state() {
    let io = io("nn_lstm_io.safetensors");
    for opts in options() {
        let mut lstm = Lstm::from_file(
            WeightFile::read(fixture("nn_lstm.safetensors")).unwrap(),
            opts,
        )
        .unwrap();
        let (din, dout) = (lstm.input_dim(), lstm.output_dim());
        let steps = io.x.len() / din;
        let mut y_n = vec![0.0; steps * dout];
        for k in 0..steps {
            lstm.step_normalized(
                &io.x_n[k * din..(k + 1) * din],
                &mut y_n[k * dout..(k + 1) * dout],
            )
            .unwrap();
        }
        let e_n = worst(&y_n, &io.y_n);
        lstm.reset();
        let mut y = vec![0.0; steps * dout];
        lstm.forward_sequence(&io.x, &mut y).unwrap();
        let e = worst(&y, &io.y);
        eprintln!(
            "{opts:?}: LSTM over {steps} steps max |Δ| normalized {e_n:.2e}, physical {e:.2e}"
        );
        assert!(e_n <= TOL, "normalized {e_n}");
        assert!(e <= 2.0 * TOL + 1e-6, "physical {e}");
        // Without the carried state the outputs differ: the test sees the memory.
        lstm.reset();
        let mut first = vec![0.0; dout];
        lstm.step_normalized(&io.x_n[din..2 * din], &mut first)
            .unwrap();
        assert!(worst(&first, &io.y_n[dout..2 * dout]) > 1e-3);
    }
}

#[test]
fn f16_weights_stay_close() {
    let io = io("nn_mlp_io.safetensors");
    let opts = KernelOptions {
        choice: KernelChoice::Auto,
        precision: WeightPrecision::F16,
    };
    let mut mlp = Mlp::from_file(
        WeightFile::read(fixture("nn_mlp.safetensors")).unwrap(),
        opts,
    )
    .unwrap();
    let (din, dout) = (mlp.input_dim(), mlp.output_dim());
    let mut y_n = vec![0.0; dout];
    let mut e = 0.0f32;
    for k in 0..io.x.len() / din {
        mlp.forward_normalized(&io.x_n[k * din..(k + 1) * din], &mut y_n)
            .unwrap();
        e = e.max(worst(&y_n, &io.y_n[k * dout..(k + 1) * dout]));
    }
    eprintln!("f16 weights: MLP max |Δ| normalized {e:.2e}");
    assert!(e < 5e-3, "{e}");
}
