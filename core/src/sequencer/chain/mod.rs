//! The five chain designs of SPEC 2.3 and [`design_chain`], which builds, solves, cleans up and checks
//! them.
//!
//! Each convex design has its own formulation module ([`fmrmc`], [`upper_bound`],
//! [`modified_upper_bound`], [`discounted_ergodic`]) that writes it as one [`ConicProblem`];
//! [`formulate`] exposes them, so solvers can be cross-checked on exactly the programmes the designs
//! solve.

mod cleanup;
pub mod discounted_ergodic;
pub mod fmrmc;
mod formulation;
pub(crate) mod metropolis;
pub mod modified_upper_bound;
mod solve;
mod target;
pub mod upper_bound;

pub use cleanup::{CleanupTolerances, check_chain};
pub(crate) use formulation::UnionFind;
pub use formulation::{Formulation, MatrixEntry};
pub use solve::{SolverChoice, SolverUsed};
pub use target::normalise_target;

use crate::sequencer::RegionGraph;
use crate::sequencer::sdp::ConicProblem;
use crate::sequencer::slem::{
    SpectrumError, largest_symmetric_eigenvalue, similarity_deflated, slem, spectral_norm,
    wielandt_deflated,
};
use nalgebra::DMatrix;

/// How `P` is designed (SPEC 2.3). Short names (CLI, JSON): `mh`, `fmrmc`, `ub`, `mub`, `demc`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ChainMethod {
    MetropolisHastings,
    Fmrmc,
    UpperBound,
    ModifiedUpperBound,
    /// The time-discounted ergodic chain of the authors' follow-up (SPEC 2.3 method 5).
    DiscountedErgodic,
}

impl ChainMethod {
    /// All five: the paper's four in its order, then the follow-up's DEMC.
    pub const ALL: [ChainMethod; 5] = [
        ChainMethod::MetropolisHastings,
        ChainMethod::Fmrmc,
        ChainMethod::UpperBound,
        ChainMethod::ModifiedUpperBound,
        ChainMethod::DiscountedErgodic,
    ];

    /// The paper's four (SPEC 3.2's SLEM study).
    pub const PAPER: [ChainMethod; 4] = [
        ChainMethod::MetropolisHastings,
        ChainMethod::Fmrmc,
        ChainMethod::UpperBound,
        ChainMethod::ModifiedUpperBound,
    ];

    /// `mh`, `fmrmc`, `ub`, `mub`, `demc`.
    pub fn short_name(self) -> &'static str {
        match self {
            ChainMethod::MetropolisHastings => "mh",
            ChainMethod::Fmrmc => "fmrmc",
            ChainMethod::UpperBound => "ub",
            ChainMethod::ModifiedUpperBound => "mub",
            ChainMethod::DiscountedErgodic => "demc",
        }
    }

    /// The name for people: `Metropolis-Hastings`, `FMRMC`, `upper bound`, `modified upper bound`,
    /// `time-discounted ergodic`.
    pub fn long_name(self) -> &'static str {
        match self {
            ChainMethod::MetropolisHastings => "Metropolis-Hastings",
            ChainMethod::Fmrmc => "FMRMC",
            ChainMethod::UpperBound => "upper bound",
            ChainMethod::ModifiedUpperBound => "modified upper bound",
            ChainMethod::DiscountedErgodic => "time-discounted ergodic",
        }
    }

    /// Whether the design's chain satisfies detailed balance (`P W = W Pᵀ`).
    pub fn is_reversible(self) -> bool {
        matches!(self, ChainMethod::MetropolisHastings | ChainMethod::Fmrmc)
    }
}

impl std::fmt::Display for ChainMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.short_name())
    }
}

impl std::str::FromStr for ChainMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ChainMethod::ALL
            .into_iter()
            .find(|m| m.short_name().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                format!("unknown chain method {s:?} (expected mh, fmrmc, ub, mub or demc)")
            })
    }
}

/// Why no chain was designed. Every variant names the method (where there is one) and the cause.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ChainError {
    #[error("the target has {got} weights for {n} regions")]
    TargetLength { got: usize, n: usize },
    #[error("target weight {index} is {value}: weights must be positive and finite")]
    TargetWeight { index: usize, value: f64 },
    #[error("the target weights sum to infinity")]
    TargetSum,
    #[error(
        "{}: uses only edges joined both ways, and they do not connect {detail} to region 0",
        .method.long_name()
    )]
    NotTwoWayConnected {
        method: ChainMethod,
        regions: Vec<usize>,
        detail: String,
    },
    #[error(
        "{}: region {region} would stay put with probability {stay:.3e}, but the graph has no self-loops",
        .method.long_name()
    )]
    NeedsSelfLoops {
        method: ChainMethod,
        region: usize,
        stay: f64,
    },
    #[error("{}: no chain on this graph has the target as stationary distribution: {reason}", .method.long_name())]
    Infeasible { method: ChainMethod, reason: String },
    #[error("{}: {detail}", .method.long_name())]
    Solver { method: ChainMethod, detail: String },
    #[error("{}: the designed matrix fails its check: {what}", .method.long_name())]
    Check { method: ChainMethod, what: String },
    #[error("{}: {source}", .method.long_name())]
    Spectrum {
        method: ChainMethod,
        source: SpectrumError,
    },
}

/// How [`design_chain`] solves the programmes and how strictly it checks the result.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DesignOptions {
    /// Which SDP solver (the default: dense with Clarabel as fallback when Clarabel is built in,
    /// dense only otherwise, e.g. on WASM).
    pub solver: SolverChoice,
    /// Settings of the dense interior-point solver.
    pub dense: crate::sequencer::sdp::dense::DenseOptions,
    /// Settings of Clarabel (reference and fallback solver).
    #[cfg(feature = "clarabel")]
    pub clarabel: crate::sequencer::sdp::clarabel::ClarabelSettings,
    /// Clean-up and check tolerances.
    pub cleanup: CleanupTolerances,
}

/// A designed chain. `p` is column-stochastic, `p[(i, j)]` = probability of moving from `j` to `i`.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub method: ChainMethod,
    pub p: DMatrix<f64>,
    /// Second largest eigenvalue modulus of `p` (general eigenvalues).
    pub slem: f64,
    /// The design's objective evaluated at the returned `p`: `‖P − w1ᵀ‖₂` for the upper bound,
    /// `λ_max(½(P̃ + P̃ᵀ))`, `P̃ = W^{-1/2} P W^{1/2} − 2 q qᵀ`, for DEMC, and
    /// `‖W^{-1/2} P W^{1/2} − q qᵀ‖₂` for the others (for the reversible designs this equals the SLEM).
    pub objective: f64,
    /// The optimal value the solver reported (`None` for Metropolis-Hastings and 1-region graphs).
    pub solver_objective: Option<f64>,
    /// Which solver produced `p`.
    pub solver: SolverUsed,
    /// Interior-point iterations (0 without a solver).
    pub iterations: usize,
    /// Largest change the clean-up made to an entry of the solver's matrix.
    pub cleanup_change: f64,
    /// The normalised target `w` (`p w = w`).
    pub target: Vec<f64>,
}

impl Chain {
    /// Regions the chain cannot reach from region 0, or from which it cannot get back to 0 (empty
    /// when the chain is irreducible). A designed chain always has `w` as a stationary distribution,
    /// but it can be reducible: the upper-bound programme's optimum sometimes makes a region
    /// absorbing (its objective can exceed 1 and then does not force mixing). Visit frequencies of
    /// a reducible chain do not converge to `w`.
    pub fn unreached_regions(&self) -> Vec<usize> {
        let n = self.p.nrows();
        let reach = |forward: bool| {
            let mut seen = vec![false; n];
            let mut stack = vec![0usize];
            seen[0] = true;
            while let Some(a) = stack.pop() {
                for (b, s) in seen.iter_mut().enumerate() {
                    let v = if forward {
                        self.p[(b, a)]
                    } else {
                        self.p[(a, b)]
                    };
                    if v > 0.0 && !*s {
                        *s = true;
                        stack.push(b);
                    }
                }
            }
            seen
        };
        let (f, b) = (reach(true), reach(false));
        (0..n).filter(|&i| !f[i] || !b[i]).collect()
    }

    /// Whether every region reaches every other (see [`Chain::unreached_regions`]).
    pub fn is_irreducible(&self) -> bool {
        self.unreached_regions().is_empty()
    }
}

/// The conic programme of a convex design (FMRMC, upper bound, modified upper bound, DEMC) on `graph` for
/// the target `weights` (normalised here). `None` for Metropolis-Hastings, which is in closed form.
pub fn formulate(
    graph: &RegionGraph,
    weights: &[f64],
    method: ChainMethod,
) -> Result<Option<Formulation>, ChainError> {
    let w = normalise_target(weights, graph.len())?;
    Ok(match method {
        ChainMethod::MetropolisHastings => None,
        ChainMethod::Fmrmc => Some(fmrmc::formulate(graph, &w)?),
        ChainMethod::UpperBound => Some(upper_bound::formulate(graph, &w)?),
        ChainMethod::ModifiedUpperBound => Some(modified_upper_bound::formulate(graph, &w)?),
        ChainMethod::DiscountedErgodic => Some(discounted_ergodic::formulate(graph, &w)?),
    })
}

/// Designs a chain on `graph` with stationary distribution `weights` (positive, finite; normalised
/// here) by `method`. The matrix is cleaned up and checked (see [`CleanupTolerances`]); a solver that
/// fails or is inaccurate, or a matrix that fails a check, is an error, never a matrix.
pub fn design_chain(
    graph: &RegionGraph,
    weights: &[f64],
    method: ChainMethod,
    opts: &DesignOptions,
) -> Result<Chain, ChainError> {
    let n = graph.len();
    let w = normalise_target(weights, n)?;
    let (raw, solver_objective, solver, iterations) = if n == 1 {
        if !graph.self_loops() {
            return Err(ChainError::Infeasible {
                method,
                reason: "the only region has no edges and no self-loop, so the chain cannot move"
                    .into(),
            });
        }
        (
            DMatrix::from_element(1, 1, 1.0),
            None,
            SolverUsed::ClosedForm,
            0,
        )
    } else if method == ChainMethod::MetropolisHastings {
        let p = metropolis::design(graph, &w, opts.cleanup.tolerance)?;
        (p, None, SolverUsed::ClosedForm, 0)
    } else {
        let formulation = formulate(graph, &w, method)?.expect("convex methods have a programme");
        let solved = solve::solve_and_clean(&formulation, graph, &w, opts)?;
        return finish(
            method,
            w,
            solved.p,
            Some(solved.objective),
            solved.solver,
            solved.iterations,
            solved.change,
        );
    };
    let (p, change) = cleanup::clean_up(method, graph, &w, &raw, &opts.cleanup)?;
    finish(method, w, p, solver_objective, solver, iterations, change)
}

fn finish(
    method: ChainMethod,
    w: Vec<f64>,
    p: DMatrix<f64>,
    solver_objective: Option<f64>,
    solver: SolverUsed,
    iterations: usize,
    cleanup_change: f64,
) -> Result<Chain, ChainError> {
    let spectrum = |source| ChainError::Spectrum { method, source };
    let slem = slem(&p).map_err(spectrum)?;
    let objective = design_objective(method, &p, &w).map_err(spectrum)?;
    Ok(Chain {
        method,
        p,
        slem,
        objective,
        solver_objective,
        solver,
        iterations,
        cleanup_change,
        target: w,
    })
}

/// The quantity `method` minimises, at `p`: `‖P − w1ᵀ‖₂` (upper bound),
/// `λ_max(½(P̃ + P̃ᵀ))` (DEMC, see [`discounted_ergodic::discounted_matrix`]) or
/// `‖W^{-1/2}PW^{1/2} − qqᵀ‖₂` (the others).
pub fn design_objective(
    method: ChainMethod,
    p: &DMatrix<f64>,
    w: &[f64],
) -> Result<f64, SpectrumError> {
    match method {
        ChainMethod::UpperBound => spectral_norm(&wielandt_deflated(p, w)),
        ChainMethod::DiscountedErgodic => {
            largest_symmetric_eigenvalue(&discounted_ergodic::discounted_matrix(p, w))
        }
        _ => spectral_norm(&similarity_deflated(p, w)),
    }
}

/// The programme of a formulation, for callers that only need the [`ConicProblem`].
impl AsRef<ConicProblem> for Formulation {
    fn as_ref(&self) -> &ConicProblem {
        &self.problem
    }
}
