//! Small conic programmes (LP + SDP) and the solvers that take them.
//!
//! The chain designs (`fmrmc`, `ub`, `mub`) are written once as a [`ConicProblem`]; every solver takes
//! that one form, so the fast dense interior-point solver and Clarabel (the reference and fallback,
//! native only) can be cross-checked on exactly the same programme.

pub mod dense;
pub mod problem;

#[cfg(feature = "clarabel")]
pub mod clarabel;

pub use problem::{
    ConicProblem, ConicSolution, Equality, Lmi, LmiEntry, ProblemError, SolveStatus,
};
