//! The nonlinear servo model and the sampled control loops (Sections 2.1.1 and 4).
