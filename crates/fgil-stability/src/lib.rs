//! # fgil-stability
//!
//! The stability map of the learned loop (the paper's open question): the closed loop of an
//! autonomous run — the MLP, the PID around it (eq. 1 with the pseudo-derivative), the hybrid
//! controller, the observers and the arm — linearized along the run and lifted from the 2 ms
//! tick to the 20 ms network step; the spectral radius of that map over a grid of PID gains,
//! where it predicts oscillation, and the simulated gain sweep that checks the prediction.
//! See [docs/stability.md](../../docs/stability.md).
//!
//! Layers, bottom up: [`plant_model`] (the arm and the nib's contact), [`tick_model`] (one
//! tick: observers, controller, plant), [`lifted`] (ten ticks, the network, the PID),
//! [`operating`] (the points of a run to linearize at), [`map`] (the grid and the onset).
//!
//! ## Limitations
//! - A linearization: contact switching (the nib lifting off or touching down), torque
//!   saturation and the command's joint-limit clamp are taken as they were at each operating
//!   point (a saturated axis has zero gain), not as the switches they are.
//! - Frozen time: the spectral radius of each step's map says whether that step's loop, held
//!   forever, would grow; a slowly varying loop with every frozen radius below 1 is stable,
//!   a fast-varying one need not be.
//! - Encoder quantization and Coulomb friction (zero slope while moving, sticking when not)
//!   are left out.

pub mod analyze;
pub mod error;
pub mod figure;
pub mod lifted;
pub mod linearizer;
pub mod map;
pub mod operating;
pub mod outdir;
pub mod plant_model;
pub mod report;
pub mod sweep;
pub mod tick_model;
