//! The episode format: an exact write/read round trip, the version check, and beliefs at any step.

use ergoscan_core::detector::region_anomaly_probability;
use ergoscan_core::sim::episode::{self, EPISODE_VERSION};
use ergoscan_core::sim::policy::PolicySpec;
use ergoscan_core::sim::scenario::{self, Scenario};
use ergoscan_core::sim::{EpisodeError, ErgodicOptions, MethodName};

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
