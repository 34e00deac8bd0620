//! Which SDP solver designs a chain, and the fallback from the dense solver to Clarabel.
//!
//! An attempt succeeds only if the solver reports `Solved` AND the clean-up and checks pass; with
//! [`SolverChoice::DenseWithFallback`] a failed dense attempt is retried with Clarabel, and the error,
//! if both fail, gives both reasons.

use super::cleanup::clean_up;
use super::formulation::Formulation;
use super::{ChainError, DesignOptions};
use crate::sequencer::RegionGraph;
use crate::sequencer::sdp::{ConicSolution, SolveStatus};
use nalgebra::DMatrix;

/// Which solver [`super::design_chain`] uses for the convex designs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverChoice {
    /// The dense interior-point solver, and Clarabel if it fails (needs feature `clarabel`; without
    /// it this is [`SolverChoice::Dense`]).
    DenseWithFallback,
    /// The dense interior-point solver only (pure Rust; the WASM default).
    Dense,
    /// Clarabel only (needs feature `clarabel`).
    Clarabel,
}

impl Default for SolverChoice {
    /// Dense with Clarabel fallback when Clarabel is built in, dense otherwise.
    fn default() -> Self {
        if cfg!(feature = "clarabel") {
            SolverChoice::DenseWithFallback
        } else {
            SolverChoice::Dense
        }
    }
}

/// Which solver produced a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverUsed {
    /// No solver: Metropolis-Hastings or a one-region graph.
    ClosedForm,
    Dense,
    Clarabel,
}

impl SolverUsed {
    pub fn name(self) -> &'static str {
        match self {
            SolverUsed::ClosedForm => "closed form",
            SolverUsed::Dense => "dense",
            SolverUsed::Clarabel => "Clarabel",
        }
    }
}

/// A solved, cleaned-up and checked design.
pub(crate) struct Solved {
    pub p: DMatrix<f64>,
    pub objective: f64,
    pub solver: SolverUsed,
    pub iterations: usize,
    pub change: f64,
}

pub(crate) fn solve_and_clean(
    formulation: &Formulation,
    graph: &RegionGraph,
    w: &[f64],
    opts: &DesignOptions,
) -> Result<Solved, ChainError> {
    let method = formulation.method;
    let order: &[SolverUsed] = match opts.solver {
        SolverChoice::DenseWithFallback if cfg!(feature = "clarabel") => {
            &[SolverUsed::Dense, SolverUsed::Clarabel]
        }
        SolverChoice::DenseWithFallback | SolverChoice::Dense => &[SolverUsed::Dense],
        SolverChoice::Clarabel => &[SolverUsed::Clarabel],
    };
    let mut reasons = Vec::new();
    for &solver in order {
        match attempt(solver, formulation, graph, w, opts) {
            Ok(solved) => return Ok(solved),
            Err(AttemptError::Infeasible(e)) => return Err(e),
            Err(AttemptError::Failed(why)) => reasons.push(format!("{}: {why}", solver.name())),
        }
    }
    Err(ChainError::Solver {
        method,
        detail: reasons.join("; then "),
    })
}

enum AttemptError {
    /// The programme has no feasible point: no other solver can help.
    Infeasible(ChainError),
    Failed(String),
}

fn attempt(
    solver: SolverUsed,
    formulation: &Formulation,
    graph: &RegionGraph,
    w: &[f64],
    opts: &DesignOptions,
) -> Result<Solved, AttemptError> {
    let method = formulation.method;
    let solution = run_solver(solver, formulation, opts).map_err(AttemptError::Failed)?;
    match solution.status {
        SolveStatus::Solved => {}
        SolveStatus::PrimalInfeasible => {
            return Err(AttemptError::Infeasible(ChainError::Infeasible {
                method,
                reason: format!(
                    "the {} solver proved the programme infeasible (without self-loops the graph may leave \
                     no way to balance the flows)",
                    solver.name()
                ),
            }));
        }
        status => {
            return Err(AttemptError::Failed(format!(
                "stopped with status {status:?} after {} iterations (an inaccurate answer is not a chain)",
                solution.iterations
            )));
        }
    }
    let raw = formulation.chain_matrix(&solution.x);
    let (p, change) = clean_up(method, graph, w, &raw, &opts.cleanup).map_err(|e| match e {
        ChainError::Check { what, .. } => AttemptError::Failed(what),
        other => AttemptError::Failed(other.to_string()),
    })?;
    Ok(Solved {
        p,
        objective: solution.x[formulation.t_index()],
        solver,
        iterations: solution.iterations,
        change,
    })
}

fn run_solver(
    solver: SolverUsed,
    formulation: &Formulation,
    opts: &DesignOptions,
) -> Result<ConicSolution, String> {
    match solver {
        SolverUsed::Dense => crate::sequencer::sdp::dense::solve(&formulation.problem, &opts.dense)
            .map_err(|e| e.to_string()),
        #[cfg(feature = "clarabel")]
        SolverUsed::Clarabel => {
            crate::sequencer::sdp::clarabel::solve(&formulation.problem, &opts.clarabel)
                .map_err(|e| e.to_string())
        }
        #[cfg(not(feature = "clarabel"))]
        SolverUsed::Clarabel => Err("Clarabel is not built in (core feature `clarabel`)".into()),
        SolverUsed::ClosedForm => Err("no solver for a convex design".into()),
    }
}
