//! The ergodic policies' chains on large graphs (issue 14): above
//! [`FIRST_ORDER_CROSSOVER`] regions a chain is a [`SparseChain`] (memory linear in the edges) and
//! is designed as `ergoscan chain --solver auto` designs it: Metropolis-Hastings in closed form,
//! FMRMC, the upper bound, the modified upper bound and the time-discounted design by the
//! first-order solver ([`design_sparse`]; the upper bound over the reversible chains only). The
//! first-order solver needs self-loops: a graph without them is refused before the study starts
//! ([`check_scale`]) rather than left to the dense interior-point solver for hours a design. Up to
//! the crossover nothing changes (the dense designs, bit for bit).

use super::ergodic::MethodName;
use crate::sequencer::sparse::{
    FIRST_ORDER_CROSSOVER, FirstOrderOptions, SparseChain, WarmStart, design_sparse_warm,
    metropolis_sparse,
};
use crate::sequencer::{ChainError, ChainMethod, CleanupTolerances, RegionGraph};
use crate::sim::error::ScenarioError;

/// Whether the ergodic policies design sparse chains on `graph`.
pub fn is_large(graph: &RegionGraph) -> bool {
    graph.len() > FIRST_ORDER_CROSSOVER
}

/// Why `method` cannot design chains on `graph` at this size (`None`: it can, or the graph is
/// small).
fn refusal(method: MethodName, graph: &RegionGraph) -> Option<String> {
    // Every design has a large-graph path; all but Metropolis-Hastings's need self-loops.
    if !is_large(graph) || method.method() == ChainMethod::MetropolisHastings || graph.self_loops()
    {
        return None;
    }
    Some(format!(
        "{} on {} regions: the first-order solver needs self-loops and the graph has none; the \
         dense interior-point solver takes graphs of up to {FIRST_ORDER_CROSSOVER} regions (above, \
         hours a design); use mh",
        method.name(),
        graph.len()
    ))
}

/// Checks that the policy `label`'s chain design `method` (and its `fallback`) can run on `graph`.
pub fn check_scale(
    label: &str,
    method: MethodName,
    fallback: Option<MethodName>,
    graph: &RegionGraph,
) -> Result<(), ScenarioError> {
    for m in std::iter::once(method).chain(fallback) {
        if let Some(reason) = refusal(m, graph) {
            return Err(ScenarioError::invalid("policy", label, reason));
        }
    }
    Ok(())
}

/// `method`'s chain for `w` on a large graph, its SLEM (`NaN` for Metropolis-Hastings, whose
/// SLEM is not computed here: that would cost an eigenvalue solve per design), and whether the
/// solver's chain was reducible and mixed with Metropolis-Hastings's. A first-order design starts
/// from `warm` where that is the same design on the same graph, and leaves its own there (see
/// [`super::ergodic`]'s notes).
pub(super) fn design_large(
    graph: &RegionGraph,
    w: &[f64],
    method: MethodName,
    warm: &mut Option<WarmStart>,
) -> Result<(SparseChain, f64, bool), ChainError> {
    match method.method() {
        ChainMethod::MetropolisHastings => Ok((
            metropolis_sparse(graph, w, CleanupTolerances::default().tolerance)?,
            f64::NAN,
            false,
        )),
        other => {
            let (design, next) = design_sparse_warm(
                graph,
                w,
                other,
                &FirstOrderOptions::default(),
                warm.as_ref(),
            )?;
            *warm = next;
            let mixed = design.metropolis_share > 0.0;
            Ok((design.chain, design.slem, mixed))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequencer::graph::DoubleBottom;

    /// A reducible upper-bound optimum (a 12-cell double bottom, a target far from uniform; the
    /// same case as the first-order tests') comes back mixed and irreducible, and says so; FMRMC's
    /// never needs it.
    #[test]
    fn a_reducible_design_is_reported_mixed() {
        let graph = DoubleBottom {
            bays: 2,
            frames: 3,
            sides: 2,
            seed: 1,
            ..DoubleBottom::default()
        }
        .generate()
        .unwrap();
        let w: Vec<f64> = (0..graph.len())
            .map(|i| [0.05, 6.0, 0.3, 1.0][i % 4] * (1.0 + 0.1 * i as f64))
            .collect();
        let mut warm = None;
        let (chain, slem, mixed) = design_large(&graph, &w, MethodName::Ub, &mut warm).unwrap();
        assert!(mixed && chain.unreached_regions().is_empty() && slem < 1.0);
        assert!(warm.is_some());
        let (_, _, mixed) = design_large(&graph, &w, MethodName::Fmrmc, &mut None).unwrap();
        assert!(!mixed);
    }

    #[test]
    fn refuses_only_what_has_no_large_graph_path() {
        let small = RegionGraph::grid(10, 25).unwrap();
        let large = RegionGraph::grid(10, 26).unwrap();
        assert!(!is_large(&small) && is_large(&large));
        for m in [MethodName::Ub, MethodName::Fmrmc] {
            assert!(check_scale("p", m, None, &small).is_ok());
        }
        for m in [
            MethodName::Mh,
            MethodName::Fmrmc,
            MethodName::Ub,
            MethodName::Mub,
            MethodName::Demc,
        ] {
            assert!(check_scale("p", m, Some(MethodName::Mh), &large).is_ok());
        }
        let no_loops = large.clone().with_self_loops(false);
        let err = check_scale("ergodic-ub", MethodName::Ub, None, &no_loops)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ergodic-ub") && err.contains("ub on 260 regions") && err.contains("250"),
            "{err}"
        );
        // A fallback is checked too.
        assert!(check_scale("p", MethodName::Mh, Some(MethodName::Ub), &no_loops).is_err());
        let err = check_scale("p", MethodName::Mub, None, &no_loops)
            .unwrap_err()
            .to_string();
        assert!(err.contains("needs self-loops"), "{err}");
        assert!(check_scale("p", MethodName::Mh, None, &no_loops).is_ok());
    }
}
