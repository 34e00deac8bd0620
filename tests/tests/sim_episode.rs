//! The episode format: an exact write/read round trip, the version check, and beliefs at any step;
//! live recording (the trial stepper and the recorder) gives the same bytes as `record`.

use ergoscan_core::detector::region_anomaly_probability;
use ergoscan_core::sim::episode::{self, EPISODE_VERSION, Recorder};
use ergoscan_core::sim::policy::{POLICY_NAMES, PolicyError, PolicySpec};
use ergoscan_core::sim::scenario::{self, Scenario};
use ergoscan_core::sim::{
    Choice, EpisodeError, ErgodicOptions, MethodName, Policy, PolicyView, SimError, StepEvent,
    TrialOptions, TrialRun, run_trial,
};

fn recorded(policy: PolicySpec) -> (Scenario, episode::Episode) {
    let s = Scenario::build(&scenario::paper_tank(true), "builtin", None).unwrap();
    let ep = episode::record(&s, &policy, 7, 3, 12).unwrap();
    (s, ep)
}

fn mh() -> PolicySpec {
    PolicySpec::Ergodic(ErgodicOptions {
        method: MethodName::Mh,
        rollouts: 300,
        ..ErgodicOptions::default()
    })
}

#[test]
fn an_episode_round_trips_exactly() {
    for policy in [mh(), PolicySpec::Greedy] {
        let (_, ep) = recorded(policy);
        let bytes = episode::to_bytes(&ep);
        let back = episode::read(bytes.as_slice()).unwrap();
        // PartialEq on f64: every value, bit for bit (no NaN can be in an episode).
        assert_eq!(back, ep);
        assert_eq!(episode::to_bytes(&back), bytes);
        // One header line and one line per step.
        let text = String::from_utf8(bytes).unwrap();
        assert_eq!(text.lines().count(), 1 + 13);
        assert!(text.starts_with("{\"format\":\"ergoscan-episode\",\"version\":1,"));
    }
}

#[test]
fn the_episode_holds_what_the_renderer_draws() {
    let (s, ep) = recorded(mh());
    let h = &ep.header;
    assert_eq!(h.scenario.points.len(), 4500);
    assert_eq!(h.scenario.regions.len(), 9);
    assert_eq!(h.scenario.graph.edges.len(), s.edges.len());
    assert!(h.scenario.graph.edges.contains(&[1, 4]) && !h.scenario.graph.edges.contains(&[4, 1]));
    assert_eq!(ep.steps.len(), 13);
    assert_eq!(ep.steps[0].region, 0);
    for (k, step) in ep.steps.iter().enumerate() {
        assert_eq!(step.step, k);
        assert_eq!(step.scan.len(), 250);
        if k + 1 < ep.steps.len() {
            let next = step.next.expect("a decision after every step but the last");
            assert_eq!(ep.steps[k + 1].region, next);
            let plan = step.plan.as_ref().expect("the ergodic policy's plan");
            assert_eq!(plan.sequence[0], step.region);
            assert_eq!(plan.sequence[1], next);
            let p = plan.chain_p.as_ref().expect("the chain");
            // Rows: p[i][j] from j to i; every column sums to 1.
            for j in 0..9 {
                let col: f64 = p.iter().map(|row| row[j]).sum();
                assert!((col - 1.0).abs() < 1e-9);
            }
            assert!((plan.target_w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        } else {
            assert!(step.next.is_none() && step.plan.is_none());
        }
    }
}

#[test]
fn beliefs_at_a_step_replay_the_changes() {
    let (_, ep) = recorded(mh());
    let mut replay = ep.replay();
    assert_eq!(replay.beliefs(), ep.header.initial_beliefs.as_slice());
    let mut k = 0;
    while let Some((step, beliefs)) = replay.next() {
        assert_eq!(step.step, k);
        let at = ep.beliefs_at(k).unwrap();
        assert_eq!(beliefs, at.as_slice());
        // The region probabilities recorded at the step are the max of the replayed beliefs.
        for (r, reg) in ep.header.scenario.regions.iter().enumerate() {
            assert_eq!(
                region_anomaly_probability(&at, &reg.members),
                step.region_probability[r]
            );
        }
        // Only the changed indices differ from the step before.
        let before = if k == 0 {
            ep.header.initial_beliefs.clone()
        } else {
            ep.beliefs_at(k - 1).unwrap()
        };
        for (i, (a, b)) in before.iter().zip(&at).enumerate() {
            if a != b {
                assert!(step.changed.indices.binary_search(&i).is_ok());
            }
        }
        k += 1;
    }
    assert_eq!(k, ep.steps.len());
    assert!(ep.beliefs_at(ep.steps.len()).is_none());
}

#[test]
fn a_reader_refuses_other_versions_and_formats_clearly() {
    let (_, ep) = recorded(PolicySpec::Random);
    let text = String::from_utf8(episode::to_bytes(&ep)).unwrap();
    let v2 = text.replacen("\"version\":1", "\"version\":2", 1);
    let e = episode::read(v2.as_bytes()).unwrap_err();
    assert!(
        matches!(
            e,
            EpisodeError::Version {
                found: 2,
                supported: EPISODE_VERSION
            }
        ),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "episode: version 2 is not supported (this build reads version 1)"
    );
    let other = text.replacen("ergoscan-episode", "ergoscan-study", 1);
    let e = episode::read(other.as_bytes()).unwrap_err();
    assert!(
        e.to_string().contains("format is \"ergoscan-study\""),
        "{e}"
    );
    assert!(matches!(episode::read(&b""[..]), Err(EpisodeError::Empty)));
    // A damaged step line names its line.
    let mut lines: Vec<&str> = text.lines().collect();
    lines[4] = "{\"step\": 3, \"oops\": true}";
    let e = episode::read(lines.join("\n").as_bytes()).unwrap_err();
    assert!(e.to_string().starts_with("episode line 5: "), "{e}");
    // Steps out of order.
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(2, 3);
    let e = episode::read(lines.join("\n").as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("episode line 3: step 2 where step 1"),
        "{e}"
    );
}

// ---- Live recording: the stepper (`TrialRun`) and the `Recorder` give `record`'s bytes.

fn paper_tank() -> Scenario {
    Scenario::build(&scenario::paper_tank(false), "builtin", None).unwrap()
}

/// Every policy `simulate --record` can run: each `--policy` name, the ergodic ones with each chain
/// method (fewer rollouts than the paper's, for time).
fn every_policy() -> Vec<PolicySpec> {
    let mut out: Vec<PolicySpec> = Vec::new();
    for method in [
        MethodName::Mh,
        MethodName::Fmrmc,
        MethodName::Ub,
        MethodName::Mub,
        MethodName::Demc,
    ] {
        let options = ErgodicOptions {
            method,
            rollouts: 200,
            ..ErgodicOptions::default()
        };
        for p in PolicySpec::parse_list(&POLICY_NAMES.join(","), &options).unwrap() {
            if !out.iter().any(|q| q.label() == p.label()) {
                out.push(p);
            }
        }
    }
    out
}

const SEED: u64 = 7;
const TRIAL: usize = 3;
const MOVES: usize = 8;

/// Steps `recorder` to the end, checking after every step that the episode so far is the recorded
/// episode's first lines (`full`), byte for byte.
fn step_to_the_end(mut recorder: Recorder<'_>, full: &[u8]) -> Vec<u8> {
    let label = recorder.episode().header.policy.clone();
    let prefix = |ep: &episode::Episode| episode::to_bytes(ep);
    // Before any step: the header line alone.
    assert_eq!(recorder.next_step(), 0);
    assert!(recorder.episode().steps.is_empty());
    let header = prefix(recorder.episode());
    assert!(full.starts_with(&header), "{label}: header");
    assert_eq!(header.iter().filter(|&&b| b == b'\n').count(), 1);
    let mut k = 0;
    while let Some(step) = recorder.step().unwrap() {
        assert_eq!(step.step, k, "{label}");
        let step = step.clone();
        k += 1;
        assert_eq!(recorder.next_step(), k);
        assert_eq!(recorder.is_done(), k == MOVES + 1, "{label}");
        // Reading the partial episode between steps.
        let ep = recorder.episode();
        assert_eq!(ep.steps.len(), k);
        assert_eq!(ep.steps.last(), Some(&step));
        let so_far = prefix(ep);
        assert!(full.starts_with(&so_far), "{label}: step {}", k - 1);
        assert_eq!(so_far.iter().filter(|&&b| b == b'\n').count(), 1 + k);
    }
    assert_eq!(k, MOVES + 1, "{label}");
    // After the last step: nothing more, however often asked.
    for _ in 0..3 {
        assert!(recorder.step().unwrap().is_none(), "{label}");
        assert!(recorder.is_done());
        assert_eq!(recorder.next_step(), MOVES + 1);
    }
    let (ep, outcome) = recorder.finish();
    // The outcome is the episode's route and scores.
    assert_eq!(
        outcome.path,
        ep.steps.iter().map(|s| s.region).collect::<Vec<_>>()
    );
    assert_eq!(
        outcome.bce_all,
        ep.steps.iter().map(|s| s.bce_all).collect::<Vec<_>>()
    );
    assert_eq!(
        outcome.bce_anomalous,
        ep.steps.iter().map(|s| s.bce_anomalous).collect::<Vec<_>>()
    );
    assert_eq!(
        outcome.final_probability,
        ep.steps.last().unwrap().region_probability
    );
    episode::to_bytes(&ep)
}

#[test]
fn a_live_episode_equals_the_recorded_one_for_every_policy() {
    let s = paper_tank();
    let policies = every_policy();
    // random, greedy, ergodic-exact(-memory), and per chain design ergodic, ergodic-memory and
    // ergodic-chain.
    assert_eq!(
        policies.len(),
        4 + 3 * 5,
        "{:?}",
        policies.iter().map(|p| p.label()).collect::<Vec<_>>()
    );
    // Each policy also runs on a thread from an owned scenario (what the viewer does natively).
    let threads: Vec<_> = policies
        .iter()
        .map(|p| {
            let (owned, p) = (s.clone(), p.clone());
            std::thread::spawn(move || {
                let full =
                    episode::to_bytes(&episode::record(&owned, &p, SEED, TRIAL, MOVES).unwrap());
                let recorder: Recorder<'static> =
                    Recorder::new(owned, &p, SEED, TRIAL, MOVES).unwrap();
                (full.clone(), step_to_the_end(recorder, &full))
            })
        })
        .collect();
    for (p, thread) in policies.iter().zip(threads) {
        let full = episode::to_bytes(&episode::record(&s, p, SEED, TRIAL, MOVES).unwrap());
        let live = step_to_the_end(Recorder::new(&s, p, SEED, TRIAL, MOVES).unwrap(), &full);
        assert!(live == full, "{}: the live episode differs", p.label());
        let (full_there, live_there) = thread.join().unwrap();
        assert!(
            full_there == full,
            "{}: record on a thread differs",
            p.label()
        );
        assert!(
            live_there == full,
            "{}: the live episode on a thread differs",
            p.label()
        );
    }
}

#[test]
fn the_stepper_gives_run_trials_outcome_and_its_events() {
    let s = paper_tank();
    for p in [PolicySpec::Greedy, mh()] {
        let setup = s.draw_trial(SEED, TRIAL);
        let options = TrialOptions {
            steps: MOVES,
            bce_clamp: 1e-9,
        };
        let mut events = Vec::new();
        let mut observer = |e: &StepEvent<'_>| events.push(episode::step_record(e));
        let mut policy = p.build();
        let expected = run_trial(
            &s,
            &setup,
            SEED,
            policy.as_mut(),
            options,
            Some(&mut observer),
        )
        .unwrap();
        let mut run = TrialRun::new(&s, &setup, SEED, p.build(), options).unwrap();
        assert_eq!(run.setup(), &setup);
        let mut k = 0;
        while let Some(e) = run.step().unwrap() {
            assert_eq!(
                episode::step_record(&e),
                events[k],
                "{}: step {k}",
                p.label()
            );
            assert_eq!(e.choice.is_some(), k < MOVES);
            k += 1;
        }
        assert_eq!(
            (k, run.next_step(), run.is_done()),
            (MOVES + 1, MOVES + 1, true)
        );
        assert!(run.step().unwrap().is_none());
        let outcome = run.finish();
        assert_eq!(outcome, expected, "{}", p.label());
        assert!(outcome.stats == policy.stats());
        // No moves: one observation, no choice.
        let options = TrialOptions {
            steps: 0,
            ..options
        };
        let mut run = TrialRun::new(s.clone(), setup.clone(), SEED, p.build(), options).unwrap();
        let e = run.step().unwrap().unwrap();
        assert_eq!((e.step, e.region, e.choice.is_none()), (0, s.start, true));
        assert!(run.step().unwrap().is_none() && run.is_done());
        assert_eq!(run.finish().path, vec![s.start]);
    }
}

/// A policy that jumps across the tank (not an edge).
struct Teleport;

impl Policy for Teleport {
    fn label(&self) -> String {
        "teleport".into()
    }
    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        _rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        Ok(Choice {
            next: view.graph.len() - 1 - view.current,
            plan: None,
        })
    }
}

#[test]
fn a_failed_step_ends_the_run() {
    let s = paper_tank();
    let setup = s.draw_trial(SEED, TRIAL);
    let options = TrialOptions {
        steps: MOVES,
        bce_clamp: 1e-9,
    };
    let mut run = TrialRun::new(&s, &setup, SEED, Box::new(Teleport), options).unwrap();
    let e = run.step().map(|_| ()).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::IllegalMove {
                step: 0,
                from: 0,
                to: 8,
                ..
            }
        ),
        "{e}"
    );
    assert!(run.is_done());
    assert!(run.step().unwrap().is_none());
    let e2 = run_trial(&s, &setup, SEED, &mut Teleport, options, None).unwrap_err();
    assert_eq!(e.to_string(), e2.to_string());
}

#[test]
fn live_runs_can_move_to_threads() {
    fn send<T: Send>() {}
    fn sync<T: Sync>() {}
    send::<Scenario>();
    sync::<Scenario>();
    send::<TrialRun<'static>>();
    send::<Recorder<'static>>();
    send::<Box<dyn Policy>>();
}
