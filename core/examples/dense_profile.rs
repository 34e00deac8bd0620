use ergoscan_core::sequencer::sdp::dense::{self, DenseOptions};
use ergoscan_core::sequencer::{ChainMethod, RegionGraph, formulate};
fn main() {
    let side: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(3);
    let reps: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(500);
    let frac: f64 = std::env::args()
        .nth(3)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.97);
    let g = if side == 3 {
        RegionGraph::tank_grid(false)
    } else {
        RegionGraph::grid(side, side).unwrap()
    };
    let w: Vec<f64> = (0..g.len())
        .map(|i| 0.1 + ((i * 7919) % 13) as f64 / 13.0)
        .collect();
    let p = formulate(&g, &w, ChainMethod::ModifiedUpperBound)
        .unwrap()
        .unwrap()
        .problem;
    let opts = DenseOptions {
        step_fraction: frac,
        ..DenseOptions::default()
    };
    let t0 = std::time::Instant::now();
    let mut cpu0 = libc_cpu();
    let mut it = 0;
    for _ in 0..reps {
        let s = dense::solve(&p, &opts).unwrap();
        it = s.iterations;
        assert_eq!(s.status, ergoscan_core::sequencer::sdp::SolveStatus::Solved);
    }
    let el = t0.elapsed().as_secs_f64() / reps as f64;
    cpu0 = libc_cpu() - cpu0;
    println!(
        "n={} wall {:.3} ms cpu {:.3} ms iterations {}",
        g.len(),
        el * 1e3,
        cpu0 / reps as f64 * 1e3,
        it
    );
    // iteration statistics over random targets and methods
    let mut seed = 1u64;
    let mut tot = [0usize; 3];
    let mut cnt = 0;
    for _ in 0..60 {
        let w: Vec<f64> = (0..g.len())
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                1e-3 + ((seed >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect();
        for (k, m) in [
            ChainMethod::Fmrmc,
            ChainMethod::UpperBound,
            ChainMethod::ModifiedUpperBound,
        ]
        .into_iter()
        .enumerate()
        {
            let p = formulate(&RegionGraph::tank_grid(true), &w, m);
            if let Ok(Some(f)) = p {
                let s = dense::solve(&f.problem, &opts).unwrap();
                tot[k] += s.iterations;
            }
        }
        cnt += 1;
    }
    println!(
        "mean iterations fmrmc/ub/mub on directed tank grid: {:.2} {:.2} {:.2}",
        tot[0] as f64 / cnt as f64,
        tot[1] as f64 / cnt as f64,
        tot[2] as f64 / cnt as f64
    );
}
fn libc_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
