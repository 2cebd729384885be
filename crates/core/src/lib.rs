//! The core of Robust Servo Lab: the numerics of "Identification and robust control of an
//! experimental servo motor" (ISA Transactions, 2002), as plain data in and plain data out.
//!
//! This crate owns the maths: the model, the analysis, the simulator, identification and the
//! lessons' schema and checks. It may not depend on any GUI or command-line crate (eframe,
//! egui, wgpu, rfd, clap; `scripts/check.sh` checks its dependency tree with `cargo tree`),
//! so it builds for wasm32 and its tests link none of them. The app (`robust-servo-app`) and
//! the binary (`robust-servo`, the CLI) read what it returns and compute nothing themselves.
//!
//! * [`model`]: the plant family p(s, q) = K e^{-theta s} / (s (tau s + 1)) (Eq. 1, 7-11),
//!   its nominal and uncertainty box, the IMC-PD controller (Eqs. 18-20) and any PD, PI or
//!   PID controller.
//! * [`analysis`]: exact Nyquist value sets of the box, the multiplicative uncertainty
//!   disk (Section 2.2.2.1, Eq. 21), the critical direction theory (Section 2.2.2.2,
//!   Eq. 22 and the Appendix, Eqs. 23-33) and the design search for lambda_min.
//! * [`sim`]: the nonlinear servo model and the sampled loops (Sections 2.1.1 and 4).
//! * [`ident`]: closed-loop identification by Levenberg-Marquardt (Section 2.1.3,
//!   Eqs. 2-5) and the paper's identification campaign (Tables 1 and 2).
//! * [`lesson`]: lessons as data (the built-in path through the paper, teachers' files) and
//!   their tasks' checks.
//! * [`numerics`]: general numerics apart from the domain (bisection, golden sections and
//!   Brent's search, log grids, complex Newton, winding numbers), one copy of each.
//! * [`seeded`]: the generator of every seeded random stream (stable across releases).
//! * [`cancel`]: the token that stops a long computation (identification, campaign, the
//!   servo's lambda limit) between its units of work.

pub mod analysis;
pub mod cancel;
mod csv_out;
pub mod ident;
pub mod lesson;
pub mod model;
pub mod numerics;
pub mod seeded;
pub mod sim;
