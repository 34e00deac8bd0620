//! Region graphs, chain designs, SLEM and sequences of SPEC section 2 (issue 3).
//!
//! - [`graph`]: the directed region graph, its JSON format and built-in graphs.
//! - [`chain`]: Metropolis-Hastings, FMRMC, upper bound and modified upper bound; [`design_chain`].
//! - [`slem`]: second largest eigenvalue modulus and the spectral norms.
//! - [`sdp`]: the conic programme form and its solvers.

pub mod chain;
pub mod graph;
pub mod sdp;
pub mod slem;

pub use chain::{
    Chain, ChainError, ChainMethod, CleanupTolerances, DesignOptions, Formulation, SolverChoice,
    SolverUsed, design_chain, formulate, normalise_target,
};
pub use graph::{GraphError, Region, RegionGraph};
pub use slem::{SpectrumError, slem};
