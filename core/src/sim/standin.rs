//! TEMPORARY stand-ins for the sequencer's planning contract (issue 3: `Plan`, `rollout_plan`,
//! `exact_plan`, `tv_distance` of docs/ARCHITECTURE.md), until that branch has them.
//! `sim::backend` is the only module that names these.

use crate::sequencer::RegionGraph;
use nalgebra::DMatrix;
use rand::{Rng, RngExt};

#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub sequence: Vec<usize>,
    pub tv: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("{0}")]
    Failed(String),
}

pub fn tv_distance(sequence: &[usize], w: &[f64]) -> f64 {
    let mut f = vec![0.0; w.len()];
    for &s in sequence {
        f[s] += 1.0 / sequence.len() as f64;
    }
    0.5 * f.iter().zip(w).map(|(a, b)| (a - b).abs()).sum::<f64>()
}

pub fn rollout_plan(p: &DMatrix<f64>, w: &[f64], from: usize, horizon: usize, rollouts: usize, rng: &mut impl Rng) -> Plan {
    let n = p.nrows();
    let mut best: Option<Plan> = None;
    for _ in 0..rollouts {
        let mut seq = vec![from];
        let mut cur = from;
        for _ in 1..horizon {
            let r: f64 = rng.random();
            let mut acc = 0.0;
            let mut next = n - 1;
            for i in 0..n {
                acc += p[(i, cur)];
                if r < acc {
                    next = i;
                    break;
                }
            }
            seq.push(next);
            cur = next;
        }
        let tv = tv_distance(&seq, w);
        if best.as_ref().is_none_or(|b| tv < b.tv) {
            best = Some(Plan { sequence: seq, tv });
        }
    }
    best.unwrap_or(Plan { sequence: vec![from], tv: 1.0 })
}

pub fn exact_plan(graph: &RegionGraph, w: &[f64], from: usize, horizon: usize) -> Result<Plan, PlanError> {
    fn rec(g: &RegionGraph, w: &[f64], seq: &mut Vec<usize>, h: usize, best: &mut Option<Plan>) {
        if seq.len() == h {
            let tv = tv_distance(seq, w);
            if best.as_ref().is_none_or(|b| tv < b.tv) {
                *best = Some(Plan { sequence: seq.clone(), tv });
            }
            return;
        }
        let cur = seq[seq.len() - 1];
        let mut next: Vec<usize> = g.out_neighbours(cur).to_vec();
        if g.self_loops() {
            next.push(cur);
        }
        next.sort_unstable();
        for nx in next {
            seq.push(nx);
            rec(g, w, seq, h, best);
            seq.pop();
        }
    }
    let mut best = None;
    rec(graph, w, &mut vec![from], horizon, &mut best);
    best.ok_or_else(|| PlanError::Failed("no plan".into()))
}
