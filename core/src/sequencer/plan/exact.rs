//! The TV-optimal walk of a given horizon, by branch and bound over the graph (no Markov chain).
//!
//! We search walks `X[0] = from, X[1], …, X[K−1]` along edges (self-loops where the graph has them)
//! minimising `S(c) = Σ_i |c_i − K w_i|` over the final visit counts `c` (`TV = S / 2K`).
//!
//! **Bound.** After a prefix of `L` visits with counts `c` ending at region `a`, the remaining
//! `r = K − L` visits can only go to regions `i` that a walk from `a` reaches within `r` moves
//! (`1 ≤ d⁺(a, i) ≤ r`, `d⁺` = length of the shortest walk of at least one move). Dropping the
//! order of the visits and keeping only that restriction, the best completion adds `r` units to the
//! counts of allowed regions. `S` is separable and convex in each count, so this relaxation is solved
//! exactly by the greedy rule: add the units one at a time where the increase
//! `|c_i + 1 − K w_i| − |c_i − K w_i|` is least. Every real completion is feasible for the
//! relaxation, so its value is a lower bound on the final `S`; at `r = 0` it is `S(c)` itself.
//!
//! **Search.** Depth first, children in increasing region order, starting from the greedy walk
//! (each step to the child with the least bound) as incumbent. A subtree is cut when its bound
//! exceeds the incumbent, or equals it and the subtree can only hold walks that come later in
//! lexicographic order. Two prefixes of the same length that end at the same region with the same
//! counts have the same completions, so only the first (lexicographically smaller) is expanded.
//! The result is the optimal walk that comes first in lexicographic order (values within 1e-12 count
//! as equal).

use super::{Plan, PlanError};
use crate::sequencer::RegionGraph;
use std::cmp::Ordering;
use std::collections::HashSet;

/// Limits of the exact search.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ExactOptions {
    /// The search stops with [`PlanError::TooLarge`] after expanding this many prefixes.
    pub max_nodes: usize,
}

impl Default for ExactOptions {
    fn default() -> Self {
        Self {
            max_nodes: 5_000_000,
        }
    }
}

/// Scores within this are equal (ties are broken by lexicographic order).
const TIE: f64 = 1e-12;

/// Largest horizon (counts are kept as `u16`).
pub const MAX_EXACT_HORIZON: usize = u16::MAX as usize;

/// The TV-optimal walk of `horizon` regions from `from` (see the module documentation), with the
/// default [`ExactOptions`]. `w` is used as given (it should sum to 1); it must have one finite,
/// non-negative weight per region.
pub fn exact_plan(
    graph: &RegionGraph,
    w: &[f64],
    from: usize,
    horizon: usize,
) -> Result<Plan, PlanError> {
    exact_plan_with(graph, w, from, horizon, &ExactOptions::default())
}

/// [`exact_plan`] with explicit limits.
pub fn exact_plan_with(
    graph: &RegionGraph,
    w: &[f64],
    from: usize,
    horizon: usize,
    opts: &ExactOptions,
) -> Result<Plan, PlanError> {
    let n = graph.len();
    if from >= n {
        return Err(PlanError::UnknownRegion { region: from, n });
    }
    if horizon == 0 {
        return Err(PlanError::ZeroHorizon);
    }
    if horizon > MAX_EXACT_HORIZON {
        return Err(PlanError::HorizonTooLong {
            horizon,
            max: MAX_EXACT_HORIZON,
        });
    }
    if w.len() != n {
        return Err(PlanError::TargetLength { got: w.len(), n });
    }
    if let Some((index, &value)) = w
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite() || **v < 0.0)
    {
        return Err(PlanError::TargetWeight { index, value });
    }
    let mut search = Search::new(graph, w, horizon, opts.max_nodes);
    search.run(from)?;
    if search.best_seq.len() != horizon {
        // Only a one-region graph without self-loops has no walk at all.
        return Err(PlanError::NoWalk { from, horizon });
    }
    let sequence = search.best_seq;
    let tv = super::tv_distance(&sequence, w);
    Ok(Plan { sequence, tv })
}

struct Search {
    k: usize,
    /// `K w_i`.
    goal: Vec<f64>,
    /// `children[a]`: where a walk at `a` may go next, increasing.
    children: Vec<Vec<usize>>,
    /// `reach[a][i]`: `d⁺(a, i)`, the fewest moves (at least one) from `a` to `i`.
    reach: Vec<Vec<usize>>,
    counts: Vec<u16>,
    path: Vec<usize>,
    best: f64,
    best_seq: Vec<usize>,
    seen: HashSet<(usize, Vec<u16>)>,
    nodes: usize,
    max_nodes: usize,
}

impl Search {
    fn new(graph: &RegionGraph, w: &[f64], k: usize, max_nodes: usize) -> Self {
        let n = graph.len();
        let children: Vec<Vec<usize>> = (0..n)
            .map(|a| {
                let mut list = graph.out_neighbours(a).to_vec();
                if graph.self_loops() {
                    list.push(a);
                    list.sort_unstable();
                }
                list
            })
            .collect();
        let dist: Vec<Vec<usize>> = (0..n).map(|a| graph.distances_from(a)).collect();
        let reach = (0..n)
            .map(|a| {
                (0..n)
                    .map(|i| {
                        children[a]
                            .iter()
                            .map(|&b| dist[b][i].saturating_add(1))
                            .min()
                            .unwrap_or(usize::MAX)
                    })
                    .collect()
            })
            .collect();
        Self {
            k,
            goal: w.iter().map(|&x| x * k as f64).collect(),
            children,
            reach,
            counts: vec![0; n],
            path: Vec::with_capacity(k),
            best: f64::INFINITY,
            best_seq: Vec::new(),
            seen: HashSet::new(),
            nodes: 0,
            max_nodes,
        }
    }

    /// `S(c)` for the current counts.
    fn score(&self) -> f64 {
        self.counts
            .iter()
            .zip(&self.goal)
            .map(|(&c, &g)| (c as f64 - g).abs())
            .sum()
    }

    /// Lower bound on the final `S` of any completion of the current path (module documentation).
    fn bound(&self) -> f64 {
        let r = self.k - self.path.len();
        let mut s = self.score();
        if r == 0 {
            return s;
        }
        let Some(&at) = self.path.last() else {
            return s;
        };
        let allowed: Vec<usize> = (0..self.goal.len())
            .filter(|&i| self.reach[at][i] <= r)
            .collect();
        let mut extra: Vec<u16> = vec![0; self.goal.len()];
        for _ in 0..r {
            let mut best_i = usize::MAX;
            let mut best_inc = f64::INFINITY;
            for &i in &allowed {
                let c = (self.counts[i] + extra[i]) as f64;
                let inc = (c + 1.0 - self.goal[i]).abs() - (c - self.goal[i]).abs();
                if inc < best_inc {
                    best_inc = inc;
                    best_i = i;
                }
            }
            if best_i == usize::MAX {
                return f64::INFINITY;
            }
            extra[best_i] += 1;
            s += best_inc;
        }
        s
    }

    fn push(&mut self, region: usize) {
        self.path.push(region);
        self.counts[region] += 1;
    }

    fn pop(&mut self) {
        if let Some(r) = self.path.pop() {
            self.counts[r] -= 1;
        }
    }

    /// How the current path compares with the incumbent's prefix of the same length.
    fn prefix_order(&self) -> Ordering {
        self.path
            .iter()
            .cmp(self.best_seq.iter().take(self.path.len()))
    }

    fn run(&mut self, from: usize) -> Result<(), PlanError> {
        // Greedy incumbent: each step to the child with the least bound.
        self.push(from);
        while self.path.len() < self.k {
            let at = self.path[self.path.len() - 1];
            let mut choice = None;
            let mut choice_bound = f64::INFINITY;
            for b in self.children[at].clone() {
                self.push(b);
                let lb = self.bound();
                self.pop();
                if lb < choice_bound - TIE {
                    choice_bound = lb;
                    choice = Some(b);
                }
            }
            match choice {
                Some(b) => self.push(b),
                None => break,
            }
        }
        if self.path.len() == self.k {
            self.best = self.score();
            self.best_seq = self.path.clone();
        }
        while self.path.len() > 1 {
            self.pop();
        }
        self.dfs()?;
        self.pop();
        Ok(())
    }

    fn dfs(&mut self) -> Result<(), PlanError> {
        self.nodes += 1;
        if self.nodes > self.max_nodes {
            return Err(PlanError::TooLarge {
                horizon: self.k,
                limit: self.max_nodes,
            });
        }
        if self.path.len() == self.k {
            let s = self.score();
            let better = s < self.best - TIE
                || (s <= self.best + TIE && self.path.iter().cmp(self.best_seq.iter()).is_lt());
            if better {
                self.best = s;
                self.best_seq = self.path.clone();
            }
            return Ok(());
        }
        let at = self.path[self.path.len() - 1];
        if !self.seen.insert((at, self.counts.clone())) {
            return Ok(());
        }
        for b in self.children[at].clone() {
            self.push(b);
            let lb = self.bound();
            let cut = lb > self.best + TIE
                || (lb >= self.best - TIE && self.prefix_order() == Ordering::Greater);
            if !cut {
                self.dfs()?;
            }
            self.pop();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_is_exact_at_the_leaves_and_below_completions() {
        let g = RegionGraph::path(3).unwrap();
        let w = [0.2, 0.5, 0.3];
        let mut s = Search::new(&g, &w, 4, 1000);
        for r in [0, 1, 1, 2] {
            s.push(r);
        }
        assert!((s.bound() - s.score()).abs() < 1e-15);
        // Every prefix's bound is at most the best of its completions (brute force).
        fn best_completion(s: &mut Search) -> f64 {
            if s.path.len() == s.k {
                return s.score();
            }
            let at = *s.path.last().unwrap();
            let mut best = f64::INFINITY;
            for b in s.children[at].clone() {
                s.push(b);
                best = best.min(best_completion(s));
                s.pop();
            }
            best
        }
        let g = RegionGraph::tank_grid(true);
        let w = [0.3, 0.02, 0.1, 0.05, 0.2, 0.03, 0.1, 0.15, 0.05];
        for prefix in [
            vec![0],
            vec![0, 1],
            vec![0, 1, 4],
            vec![0, 3, 6, 7],
            vec![2, 2],
        ] {
            let mut t = Search::new(&g, &w, 6, 1000);
            for &r in &prefix {
                t.push(r);
            }
            let lb = t.bound();
            let best = best_completion(&mut t);
            assert!(lb <= best + 1e-12, "{prefix:?}: bound {lb} > best {best}");
        }
    }

    #[test]
    fn argument_errors() {
        let g = RegionGraph::path(3).unwrap();
        let w = [0.2, 0.5, 0.3];
        assert_eq!(
            exact_plan(&g, &w, 3, 2),
            Err(PlanError::UnknownRegion { region: 3, n: 3 })
        );
        assert_eq!(exact_plan(&g, &w, 0, 0), Err(PlanError::ZeroHorizon));
        assert_eq!(
            exact_plan(&g, &w[..2], 0, 2),
            Err(PlanError::TargetLength { got: 2, n: 3 })
        );
        assert!(matches!(
            exact_plan(&g, &[0.2, f64::NAN, 0.3], 0, 2),
            Err(PlanError::TargetWeight { index: 1, .. })
        ));
        let stuck = RegionGraph::new(1, &[], false).unwrap();
        assert_eq!(
            exact_plan(&stuck, &[1.0], 0, 2),
            Err(PlanError::NoWalk {
                from: 0,
                horizon: 2
            })
        );
        assert_eq!(exact_plan(&stuck, &[1.0], 0, 1).unwrap().sequence, vec![0]);
        assert!(matches!(
            exact_plan_with(
                &RegionGraph::tank_grid(true),
                &[0.3, 0.02, 0.1, 0.05, 0.2, 0.03, 0.1, 0.15, 0.05],
                8,
                30,
                &ExactOptions { max_nodes: 20 }
            ),
            Err(PlanError::TooLarge { .. })
        ));
    }
}
