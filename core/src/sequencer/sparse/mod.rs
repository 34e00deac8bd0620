//! Chain designs at ship scale (issue 14): 1,000 to 10,000 regions, matrix-free, memory linear in
//! the edges.
//!
//! - [`design_sparse`]: Metropolis-Hastings, FMRMC, the upper bound, the modified upper bound and
//!   the time-discounted design by the first-order method of [`smoothing`] over the reversible chains
//!   ([`reversible`]: one variable per pair joined both ways), returning a [`SparseDesign`]:
//!   a [`SparseChain`] (checked as the dense designs are), its SLEM, and what was proved
//!   ([`Certificate`]). The chain is never worse than Metropolis-Hastings's by the design's objective
//!   (the SLEM for FMRMC and MUB, `‖P − w1ᵀ‖₂` for the upper bound): if the solver's is, MH's is
//!   returned.
//! - [`design_sparse_warm`]: the same, started from a previous design on the same graph
//!   ([`WarmStart`]) with a share of the evaluations (the ergodic policies' redesigns).
//! - [`krylov`]: extreme eigenpairs of a symmetric operator by a warm-started block Krylov method.
//! - [`chain`]: the compressed-column chain and its checks.
//! - [`metropolis_sparse`]: Metropolis-Hastings in closed form as a compressed-column chain (what
//!   the ergodic policies of `simulate` use on large graphs).

pub mod chain;
pub mod krylov;
mod metropolis;
mod projection;
pub(crate) mod reversible;
pub mod smoothing;

pub use chain::{SparseChain, check_sparse_chain};
pub use metropolis::metropolis_sparse;
pub use smoothing::FirstOrderOptions;

use super::RegionGraph;
use super::chain::fmrmc::require_two_way_connected;
use super::chain::{ChainError, ChainMethod, normalise_target};
use projection::project;
use reversible::ReversibleSpace;
use smoothing::{Krylov, Sides, evaluate, minimise};

/// `--solver auto` takes the first-order solver above this many regions and the dense
/// interior-point solver up to it. Measured (docs/RESULTS.md, "Chain designs at ship scale"), FMRMC
/// on double bottoms, release build: the dense solver is faster at 200 cells (12.8 s against
/// 19.8 s), the first-order one at 300 (30.4 s against 41.5 s; both within 2.5e-4 of the gap
/// `1 − SLEM` of each other); the two growth rates (`n^2.9` and `n^1.1` between them) cross near
/// 250.
pub const FIRST_ORDER_CROSSOVER: usize = 250;

/// The share of Metropolis-Hastings's chain mixed into a reducible design:
/// `(1 − t) P + t P_MH` is irreducible (every edge of MH's chain is positive), still a reversible
/// chain with the target as its stationary distribution on the graph's edges, and by convexity
/// within `t (f(P_MH) − f(P))` of the design's objective `f(P)`, so never worse than MH's; its gap
/// `1 − SLEM` is at least `t` times MH's (the SLEM is convex too, and `P`'s is 1).
pub const CONNECTING_SHARE: f64 = 0.1;

/// What the first-order solver proved about the returned chain.
#[derive(Clone, Debug, PartialEq)]
pub enum Certificate {
    /// No solver: Metropolis-Hastings.
    ClosedForm,
    /// The optimum of the design's programme is at least `bound` (a dual point), so the returned
    /// objective is within `objective − bound` of it.
    LowerBound { bound: f64 },
    /// Nothing proved about the design's own optimum; `why` says why (and `restricted_bound`, where
    /// there is one, bounds the optimum over the reversible chains only).
    NotCertified {
        why: String,
        restricted_bound: Option<f64>,
    },
}

/// A chain designed by [`design_sparse`].
#[derive(Clone, Debug, PartialEq)]
pub struct SparseDesign {
    pub method: ChainMethod,
    pub chain: SparseChain,
    /// SLEM of the chain (the chains are reversible: `max |λ|` of `W^{-1/2} P W^{1/2} − qqᵀ`), from
    /// a final Krylov evaluation.
    pub slem: f64,
    /// The largest residual `‖A u − θ u‖` of the Ritz pairs behind `slem` (an eigenvalue lies within
    /// it of each Ritz value).
    pub slem_residual: f64,
    /// The design's objective at the chain: the SLEM (FMRMC, MUB), `λ_max` on `q⊥` (DEMC) or
    /// `‖P − w1ᵀ‖₂` (the upper bound: the top singular value, by the Ritz pairs of `BᵀB`).
    pub objective: f64,
    pub certificate: Certificate,
    /// The SLEM of Metropolis-Hastings on the same graph and target (same evaluation).
    pub metropolis_slem: f64,
    /// The design's objective at Metropolis-Hastings's chain (same evaluation as `objective`).
    pub metropolis_objective: f64,
    /// Whether Metropolis-Hastings's chain was returned because the solver's was no better by the
    /// design's objective.
    pub fell_back: bool,
    /// The share `t` of Metropolis-Hastings's chain in the returned one, `(1 − t) P + t P_MH`: 0,
    /// or [`CONNECTING_SHARE`] where the solver's chain `P` was reducible (the upper bound's
    /// optimum can cut regions off: its objective can exceed 1 and then forces no mixing).
    pub metropolis_share: f64,
    pub iterations: usize,
    /// The normalised target.
    pub target: Vec<f64>,
}

impl SparseDesign {
    /// `(objective − bound) / (1 − objective)` when certified.
    pub fn relative_gap(&self) -> Option<f64> {
        match self.certificate {
            Certificate::LowerBound { bound } => {
                Some((self.objective - bound).max(0.0) / (1.0 - self.objective).max(f64::EPSILON))
            }
            _ => None,
        }
    }
}

/// Designs `method`'s chain on `graph` (with self-loops) for the target `weights` by the first-order
/// method. Errors: a bad target, no self-loops, two-way edges that do not connect the regions, or a
/// chain that fails its checks. The upper bound (`‖P − w1ᵀ‖₂`) is minimised over the
/// reversible chains too (docs/DESIGN.md, "First-order solver": certified only for a uniform target
/// on an undirected graph).
pub fn design_sparse(
    graph: &RegionGraph,
    weights: &[f64],
    method: ChainMethod,
    opts: &FirstOrderOptions,
) -> Result<SparseDesign, ChainError> {
    design_sparse_warm(graph, weights, method, opts, None).map(|(design, _)| design)
}

/// What a redesign on the same graph can start from: the last design's variables `s` and the Ritz
/// vectors of its final evaluation and of Metropolis-Hastings's (see [`design_sparse_warm`]).
#[derive(Clone, Debug, PartialEq)]
pub struct WarmStart {
    method: ChainMethod,
    /// The pairs of the graph it was designed on (a redesign on another graph starts cold).
    pairs: Vec<(usize, usize)>,
    s: Vec<f64>,
    vectors: Vec<Vec<f64>>,
    mh_vectors: Vec<Vec<f64>>,
}

/// [`design_sparse`], started from `warm` (the [`WarmStart`] a previous call returned) when that
/// was the same design on a graph with the same pairs: the previous `s` projected onto the new
/// target's `F` is the first point, its Ritz vectors the first Krylov space's start (and the
/// previous Metropolis-Hastings evaluation's those of MH's), and the solve gets
/// `opts.warm_budget` of the evaluations. Otherwise exactly [`design_sparse`]. Returns the design
/// and what the next redesign can start from (`None` for Metropolis-Hastings). Deterministic: the
/// same inputs and `warm` give the same chain on any thread count.
pub fn design_sparse_warm(
    graph: &RegionGraph,
    weights: &[f64],
    method: ChainMethod,
    opts: &FirstOrderOptions,
    warm: Option<&WarmStart>,
) -> Result<(SparseDesign, Option<WarmStart>), ChainError> {
    let n = graph.len();
    let w = normalise_target(weights, n)?;
    let unsupported = |detail: &str| ChainError::Solver {
        method,
        detail: format!("first-order solver: {detail}"),
    };
    if !graph.self_loops() {
        return Err(unsupported(
            "it needs self-loops (the diagonal takes what the edges leave)",
        ));
    }
    require_two_way_connected(graph, method)?;
    let space = ReversibleSpace::new(graph, &w);
    let warm = warm.filter(|ws| ws.method == method && ws.pairs == space.pairs);
    let sides = match method {
        ChainMethod::DiscountedErgodic => Sides::Top,
        ChainMethod::UpperBound => Sides::Norm,
        _ => Sides::Both,
    };
    // The upper bound's objective `‖P − w1ᵀ‖₂` is evaluated on its own operator; the others' from
    // both ends of `M(s)` (which also give the SLEM).
    let evaluated = if sides == Sides::Norm {
        Sides::Norm
    } else {
        Sides::Both
    };
    let mh = space.metropolis();
    let mh_warm = warm.map_or(&[][..], |ws| &ws.mh_vectors[..]);
    let mh_ev = accurate_evaluation(&space, &mh, mh_warm, evaluated, opts);
    let objective_of = |ev: &smoothing::Evaluation| match sides {
        Sides::Both | Sides::Norm => ev.value,
        Sides::Top => ev.ritz.values.last().copied().unwrap_or(f64::INFINITY),
    };
    let (s, ev, iterations, bound) = if method == ChainMethod::MetropolisHastings || n <= 2 {
        (mh.clone(), mh_ev.clone(), 0, None)
    } else {
        let sol = match warm {
            Some(ws) => {
                let mut lambda = vec![0.0; n];
                let start = project(&space, &ws.s, &mut lambda);
                let share = |k: usize| (k as f64 * opts.warm_budget).ceil() as usize;
                let budget = opts.max_iterations.min((opts.work / n.max(1)).max(300));
                let warm_opts = FirstOrderOptions {
                    max_iterations: share(budget).max(1),
                    work: usize::MAX,
                    ..opts.clone()
                };
                minimise(&space, start, &ws.vectors, sides, &warm_opts)
            }
            None => minimise(&space, mh.clone(), &mh_ev.ritz.vectors, sides, opts),
        };
        // The solver's two candidates, evaluated alike; the better one by the objective.
        let ev = accurate_evaluation(&space, &sol.s, &sol.vectors, evaluated, opts);
        let (s, ev) = if sol.last.is_empty() || sol.last == sol.s {
            (sol.s, ev)
        } else {
            let ev_last =
                accurate_evaluation(&space, &sol.last, &sol.last_vectors, evaluated, opts);
            if objective_of(&ev_last) < objective_of(&ev) {
                (sol.last, ev_last)
            } else {
                (sol.s, ev)
            }
        };
        (s, ev, sol.iterations, Some(sol.bound))
    };
    // Never worse than Metropolis-Hastings by the design's own objective (the SLEM for FMRMC and
    // MUB, `‖P − w1ᵀ‖₂` for the upper bound), compared by the same evaluation.
    let fell_back =
        method != ChainMethod::MetropolisHastings && objective_of(&ev) > objective_of(&mh_ev);
    let (s, ev) = if fell_back {
        (mh.clone(), mh_ev.clone())
    } else {
        (s, ev)
    };
    let (s, ev, metropolis_share) = connected(&space, s, ev, &mh, evaluated, opts);
    let ev = &ev;
    let objective = objective_of(ev);
    let mh_objective = objective_of(&mh_ev);
    // The SLEM (both ends of `M(s)`): the evaluation above, or for the upper bound one more.
    let slem_of = |s: &[f64], warm: &[Vec<f64>]| {
        if evaluated == Sides::Both {
            None
        } else {
            Some(accurate_evaluation(&space, s, warm, Sides::Both, opts))
        }
    };
    let slem_ev = slem_of(&s, &[]);
    let slem_ev = slem_ev.as_ref().unwrap_or(ev);
    let slem = slem_ev.value;
    let residual = slem_ev.ritz.residuals.iter().copied().fold(0.0, f64::max);
    let mh_slem = if fell_back {
        slem
    } else {
        slem_of(&space.metropolis(), &[]).map_or(mh_ev.value, |e| e.value)
    };
    let uniform = w.iter().all(|&v| (v * n as f64 - 1.0).abs() <= 1e-12);
    let certificate = certificate(method, graph, uniform, bound);
    let chain = space.chain(&s);
    check_sparse_chain(method, graph, &w, &chain, 1e-9)?;
    let next = (method != ChainMethod::MetropolisHastings).then(|| WarmStart {
        method,
        pairs: space.pairs.clone(),
        s: s.clone(),
        vectors: ev.ritz.vectors.clone(),
        mh_vectors: mh_ev.ritz.vectors.clone(),
    });
    let design = SparseDesign {
        method,
        chain,
        slem,
        slem_residual: residual,
        objective,
        certificate,
        metropolis_slem: mh_slem,
        metropolis_objective: mh_objective,
        fell_back,
        metropolis_share,
        iterations,
        target: w,
    };
    Ok((design, next))
}

/// `s` and its evaluation if its chain is irreducible, else `s` mixed with Metropolis-Hastings's
/// `mh` ([`CONNECTING_SHARE`]) and evaluated again; with the share of `mh` in the result.
fn connected(
    space: &ReversibleSpace,
    s: Vec<f64>,
    ev: smoothing::Evaluation,
    mh: &[f64],
    sides: Sides,
    opts: &FirstOrderOptions,
) -> (Vec<f64>, smoothing::Evaluation, f64) {
    if space.chain(&s).unreached_regions().is_empty() {
        return (s, ev, 0.0);
    }
    let t = CONNECTING_SHARE;
    let mixed: Vec<f64> = s
        .iter()
        .zip(mh)
        .map(|(a, b)| (1.0 - t) * a + t * b)
        .collect();
    let ev = accurate_evaluation(space, &mixed, &ev.ritz.vectors, sides, opts);
    (mixed, ev, t)
}

/// Rounds of the final evaluation at most: each a Krylov space of `final_steps` block products,
/// warm-started from the last; they stop when the value moves by less than 1e-12.
const FINAL_ROUNDS: usize = 8;

/// Both ends of the spectrum of `M(s)` on `q⊥` (`sides` = [`Sides::Both`]), or the top singular
/// values of `P − w1ᵀ` ([`Sides::Norm`]), evaluated until the Ritz values settle.
fn accurate_evaluation(
    space: &ReversibleSpace,
    s: &[f64],
    warm: &[Vec<f64>],
    sides: Sides,
    opts: &FirstOrderOptions,
) -> smoothing::Evaluation {
    let krylov = Krylov::of(opts, opts.final_steps, space.n());
    let mut ev = evaluate(space, s, sides, 1.0, warm, krylov);
    for _ in 1..FINAL_ROUNDS {
        let next = evaluate(space, s, sides, 1.0, &ev.ritz.vectors, krylov);
        let settled = (next.value - ev.value).abs() <= 1e-12;
        ev = next;
        if settled {
            break;
        }
    }
    ev
}

fn certificate(
    method: ChainMethod,
    graph: &RegionGraph,
    uniform: bool,
    bound: Option<f64>,
) -> Certificate {
    let Some(bound) = bound.filter(|b| b.is_finite()) else {
        return match method {
            ChainMethod::MetropolisHastings => Certificate::ClosedForm,
            _ => Certificate::NotCertified {
                why: "no bound was found".into(),
                restricted_bound: None,
            },
        };
    };
    match method {
        ChainMethod::Fmrmc => Certificate::LowerBound { bound },
        // On an undirected graph MUB's optimum equals FMRMC's (docs/DESIGN.md), so the bound holds.
        ChainMethod::ModifiedUpperBound if graph.is_undirected() => {
            Certificate::LowerBound { bound }
        }
        ChainMethod::ModifiedUpperBound => Certificate::NotCertified {
            why: "the one-way edges are not used: the chain is the best reversible one".into(),
            restricted_bound: Some(bound),
        },
        // With a uniform target on an undirected graph, `P ↦ Pᵀ` keeps the upper bound's feasible
        // set and its objective, so by convexity a symmetric (reversible) chain is optimal and the
        // bound over the reversible chains bounds the whole problem (docs/DESIGN.md).
        ChainMethod::UpperBound if graph.is_undirected() && uniform => {
            Certificate::LowerBound { bound }
        }
        ChainMethod::UpperBound => Certificate::NotCertified {
            why: "the upper bound is solved over the reversible chains only".into(),
            restricted_bound: Some(bound),
        },
        _ => Certificate::NotCertified {
            why: "the time-discounted design is solved over the reversible chains only".into(),
            restricted_bound: Some(bound),
        },
    }
}
