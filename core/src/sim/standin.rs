//! TEMPORARY stand-ins for the detector (issue 2) and sequencer (issue 3) contracts of
//! docs/ARCHITECTURE.md, so the simulation can be built and tested before those branches land.
//! Removed when they are merged; `sim::backend` is the only module that names these.
#![allow(dead_code)]

pub mod detector {
    use kiddo::{ImmutableKdTree, SquaredEuclidean};
    use std::num::NonZero;
    use std::sync::Arc;

    #[derive(Clone, Debug, Default, PartialEq)]
    pub struct ReferenceModel {
        pub points: Vec<[f64; 3]>,
        pub normals: Vec<[f64; 3]>,
    }

    #[derive(Debug, thiserror::Error)]
    pub enum DetectorError {
        #[error("{0}")]
        Invalid(String),
    }

    pub struct ReferenceIndex {
        model: ReferenceModel,
        tree: ImmutableKdTree<f64, 3>,
    }

    impl ReferenceIndex {
        pub fn new(model: ReferenceModel) -> Result<Self, DetectorError> {
            if model.points.is_empty() || model.points.len() != model.normals.len() {
                return Err(DetectorError::Invalid("empty or mismatched model".into()));
            }
            let tree = ImmutableKdTree::new_from_slice(&model.points)
                .map_err(|e| DetectorError::Invalid(format!("{e:?}")))?;
            Ok(Self { model, tree })
        }
        pub fn model(&self) -> &ReferenceModel {
            &self.model
        }
        fn nearest(&self, p: &[f64; 3]) -> usize {
            self.tree.query(p).nearest_one::<SquaredEuclidean<f64>>().execute().item as usize
        }
    }

    #[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
    pub enum Neighbourhood {
        #[default]
        Scan,
        Reference,
    }

    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct DetectorParams {
        pub epsilon: f64,
        pub k: usize,
        pub smoothing: f64,
        pub dof_per_point: f64,
        pub neighbourhood: Neighbourhood,
    }

    impl Default for DetectorParams {
        fn default() -> Self {
            Self { epsilon: 20.0, k: 5, smoothing: 0.5, dof_per_point: 3.0, neighbourhood: Neighbourhood::Scan }
        }
    }

    #[derive(Clone, Debug, PartialEq)]
    pub enum ScanCovariance {
        Shared([[f64; 3]; 3]),
        PerPoint(Vec<[[f64; 3]; 3]>),
    }

    #[derive(Clone, Debug, PartialEq)]
    pub struct Scan {
        pub points: Vec<[f64; 3]>,
        pub covariance: ScanCovariance,
    }

    #[derive(Clone, Debug, Default, PartialEq)]
    pub struct UpdateReport {
        pub changed: Vec<usize>,
    }

    pub struct Detector {
        index: Arc<ReferenceIndex>,
        beliefs: Vec<f64>,
        params: DetectorParams,
    }

    impl Detector {
        pub fn new(index: Arc<ReferenceIndex>, priors: Vec<f64>, params: DetectorParams) -> Result<Self, DetectorError> {
            if priors.len() != index.model.points.len() {
                return Err(DetectorError::Invalid("priors length".into()));
            }
            Ok(Self { index, beliefs: priors, params })
        }
        pub fn beliefs(&self) -> &[f64] {
            &self.beliefs
        }
        pub fn update(&mut self, scan: &Scan) -> Result<UpdateReport, DetectorError> {
            let ScanCovariance::Shared(cov) = &scan.covariance else {
                return Err(DetectorError::Invalid("per-point covariance".into()));
            };
            let model = &self.index.model;
            let n = scan.points.len();
            let mut nearest = Vec::with_capacity(n);
            let mut d0 = Vec::with_capacity(n);
            let mut d1 = Vec::with_capacity(n);
            for p in &scan.points {
                let m = self.index.nearest(p);
                let (mu, nn) = (model.points[m], model.normals[m]);
                let d = (0..3).map(|i| nn[i] * (p[i] - mu[i])).sum::<f64>();
                let mut s = 0.0;
                for i in 0..3 {
                    for j in 0..3 {
                        s += nn[i] * cov[i][j] * nn[j];
                    }
                }
                nearest.push(m);
                d0.push(d.max(0.0).powi(2) / s);
                d1.push((self.params.epsilon - d).max(0.0).powi(2) / s);
            }
            let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&scan.points)
                .map_err(|e| DetectorError::Invalid(format!("{e:?}")))?;
            let k = self.params.k.min(n).max(1);
            let dof = self.params.dof_per_point * k as f64;
            let c = self.params.smoothing;
            let mut changed = Vec::new();
            for (i, p) in scan.points.iter().enumerate() {
                let nb = tree.query(p).nearest_n::<SquaredEuclidean<f64>>(NonZero::new(k).unwrap()).execute();
                let (s0, s1) = nb.iter().fold((0.0, 0.0), |(a, b), r| (a + d0[r.item as usize], b + d1[r.item as usize]));
                let l0 = chi2_sf(dof, s0);
                let l1 = chi2_sf(dof, s1);
                let b = self.beliefs[nearest[i]];
                let num = (l1 + c) * b;
                let nb_ = num / (num + (l0 + c) * (1.0 - b));
                self.beliefs[nearest[i]] = nb_;
                changed.push(nearest[i]);
            }
            changed.sort_unstable();
            changed.dedup();
            Ok(UpdateReport { changed })
        }
    }

    fn ln_gamma(x: f64) -> f64 {
        let g = [76.18009172947146, -86.50532032941677, 24.01409824083091, -1.231739572450155, 0.1208650973866179e-2, -0.5395239384953e-5];
        let mut y = x;
        let tmp = x + 5.5;
        let tmp = tmp - (x + 0.5) * tmp.ln();
        let mut ser = 1.000000000190015;
        for c in g {
            y += 1.0;
            ser += c / y;
        }
        -tmp + (2.5066282746310005 * ser / x).ln()
    }

    /// P(chi2_dof > x).
    pub fn chi2_sf(dof: f64, x: f64) -> f64 {
        let a = dof / 2.0;
        let x = x / 2.0;
        if x <= 0.0 {
            return 1.0;
        }
        let gln = ln_gamma(a);
        if x < a + 1.0 {
            let (mut ap, mut sum, mut del) = (a, 1.0 / a, 1.0 / a);
            for _ in 0..500 {
                ap += 1.0;
                del *= x / ap;
                sum += del;
                if del.abs() < sum.abs() * 1e-15 {
                    break;
                }
            }
            1.0 - (sum.ln() - x + a * x.ln() - gln).exp()
        } else {
            let mut b = x + 1.0 - a;
            let mut c = 1.0 / 1e-300;
            let mut d = 1.0 / b;
            let mut h = d;
            for i in 1..500 {
                let an = -(i as f64) * (i as f64 - a);
                b += 2.0;
                d = an * d + b;
                if d.abs() < 1e-300 { d = 1e-300; }
                c = b + an / c;
                if c.abs() < 1e-300 { c = 1e-300; }
                d = 1.0 / d;
                let del = d * c;
                h *= del;
                if (del - 1.0).abs() < 1e-15 { break; }
            }
            (h.ln() - x + a * x.ln() - gln).exp()
        }
    }

    pub fn point_entropy(b: f64) -> f64 {
        let mut h = 0.0;
        if b > 0.0 { h -= b * b.ln(); }
        if b < 1.0 { h -= (1.0 - b) * (1.0 - b).ln(); }
        h
    }

    pub fn region_entropy(beliefs: &[f64], members: &[usize]) -> f64 {
        members.iter().map(|&m| point_entropy(beliefs[m])).fold(0.0, f64::max)
    }

    pub fn region_anomaly_probability(beliefs: &[f64], members: &[usize]) -> f64 {
        members.iter().map(|&m| beliefs[m]).fold(0.0, f64::max)
    }

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct AllRegionsKnown;

    pub fn target_distribution(entropies: &[f64], w_min: f64) -> Result<Vec<f64>, AllRegionsKnown> {
        if entropies.iter().all(|&h| h <= 0.0) {
            return Err(AllRegionsKnown);
        }
        let total: f64 = entropies.iter().sum();
        let w: Vec<f64> = entropies.iter().map(|&h| (h / total).max(w_min)).collect();
        let t: f64 = w.iter().sum();
        Ok(w.into_iter().map(|x| x / t).collect())
    }
}

pub mod sequencer {
    use nalgebra::DMatrix;
    use rand::{Rng, RngExt};

    #[derive(Debug, thiserror::Error)]
    pub enum GraphError {
        #[error("{0}")]
        Invalid(String),
    }

    #[derive(Clone, Debug)]
    pub struct RegionGraph {
        n: usize,
        out: Vec<Vec<usize>>,
        self_loops: bool,
    }

    impl RegionGraph {
        pub fn new(n: usize, edges: &[(usize, usize)], self_loops: bool) -> Result<Self, GraphError> {
            let mut out = vec![Vec::new(); n];
            for &(a, b) in edges {
                if a >= n || b >= n {
                    return Err(GraphError::Invalid(format!("edge {a}->{b} out of range")));
                }
                if a != b && !out[a].contains(&b) {
                    out[a].push(b);
                }
            }
            for o in &mut out {
                o.sort_unstable();
            }
            Ok(Self { n, out, self_loops })
        }
        pub fn len(&self) -> usize {
            self.n
        }
        pub fn is_empty(&self) -> bool {
            self.n == 0
        }
        pub fn self_loops(&self) -> bool {
            self.self_loops
        }
        pub fn has_edge(&self, from: usize, to: usize) -> bool {
            (from == to && self.self_loops) || self.out[from].contains(&to)
        }
        pub fn out_neighbours(&self, from: usize) -> &[usize] {
            &self.out[from]
        }
    }

    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum ChainMethod {
        MetropolisHastings,
        Fmrmc,
        UpperBound,
        ModifiedUpperBound,
    }

    #[derive(Clone, Debug, Default)]
    pub struct DesignOptions {}

    #[derive(Clone, Debug)]
    pub struct Chain {
        pub method: ChainMethod,
        pub p: DMatrix<f64>,
        pub slem: f64,
        pub objective: f64,
    }

    #[derive(Debug, thiserror::Error)]
    pub enum ChainError {
        #[error("{0}")]
        Failed(String),
    }

    /// Stand-in: Metropolis-Hastings for every method.
    pub fn design_chain(graph: &RegionGraph, w: &[f64], method: ChainMethod, _opts: &DesignOptions) -> Result<Chain, ChainError> {
        let n = graph.len();
        let two_way = |a: usize, b: usize| graph.out_neighbours(a).contains(&b) && graph.out_neighbours(b).contains(&a);
        let deg: Vec<usize> = (0..n).map(|j| (0..n).filter(|&i| i != j && two_way(j, i)).count()).collect();
        let mut p = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut rest = 1.0;
            for i in 0..n {
                if i != j && two_way(j, i) {
                    let v = (1.0 / deg[j] as f64) * (w[i] * deg[j] as f64 / (w[j] * deg[i] as f64)).min(1.0);
                    p[(i, j)] = v;
                    rest -= v;
                }
            }
            p[(j, j)] = rest;
        }
        Ok(Chain { method, p, slem: f64::NAN, objective: f64::NAN })
    }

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
        best.unwrap()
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
            let cur = *seq.last().unwrap();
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
}
