//! The web page's URL query: what to open and how (read at start), and the query that describes
//! what is shown now (written back with `history.replaceState` as the view changes). Plain string
//! functions, tested natively.
//!
//! Keys (all optional):
//! - `scenario=NAME`: a built-in scenario run live (default `paper-tank`);
//! - `policy`, `method`, `seed`, `trial`, `steps`: the live run's settings, with the meaning of
//!   `ergoscan simulate`'s flags (`steps`: moves after the first observation);
//! - `step=N`: the step to show (with `play=1`: play until it);
//! - `play=1|0`: play (default: on unless `step` is given);
//! - `speed=S`: steps per second; `panels=0`: hide the panels; `backend=webgpu|webgl2`;
//! - `budget=N`: points drawn at most while the camera moves (`0`: all);
//! - `edl=S`: eye-dome lighting strength (`0`: off); `moving_ms=T`: the frame time moving frames
//!   are kept under by the point budget (`0`: a fixed budget);
//! - `open=URL[,URL...]`: files on the page's host (e.g. `open=data/beliefs.ply`, or a mesh with
//!   its scans) fetched and opened together instead of the scenario;
//! - `bench=N`: orbit the camera N frames, then write the frame times (`median X ms, p95 Y ms`,
//!   as `ergoscan view --bench-frames`) in the canvas's `data-bench` attribute;
//! - `sigma=VX,VY,VZ`, `points=N`, `epsilon=E`: the detector's settings for a mesh and scans
//!   dropped on the page (as `ergoscan detect`'s flags);
//! - `screenshot=1`: once the view settles (the step reached, playing done), write a PNG of it as
//!   a data URL in the canvas's `data-screenshot` attribute (for tests); `shot=WxH`: its size.
//!
//! A bad value is reported (one line naming the key) and its default used.

use crate::options::{OpenRequest, RunSettings, ViewOptions};
use crate::state::{AppState, Content};
use ergoscan_core::sim::MethodName;

/// The key/value pairs of a query string (`?a=1&b=x`), percent-decoded, in order.
pub fn parse_pairs(query: &str) -> Vec<(String, String)> {
    let query = query.strip_prefix('?').unwrap_or(query);
    query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| match p.split_once('=') {
            Some((k, v)) => (decode(k), decode(v)),
            None => (decode(p), String::new()),
        })
        .collect()
}

/// Percent-decoding with `+` as a space; bad escapes are kept as they are.
pub fn decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < b.len() => {
                let hex = std::str::from_utf8(&b[i + 1..i + 3])
                    .ok()
                    .and_then(|h| u8::from_str_radix(h, 16).ok());
                match hex {
                    Some(v) => {
                        out.push(v);
                        i += 2;
                    }
                    None => out.push(b'%'),
                }
            }
            c => out.push(c),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Percent-encoding of everything but unreserved characters.
pub fn encode(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.bytes() {
        if c.is_ascii_alphanumeric() || b"-_.~".contains(&c) {
            out.push(c as char);
        } else {
            out.push_str(&format!("%{c:02X}"));
        }
    }
    out
}

/// The name of the scenario shown by default.
pub const DEFAULT_SCENARIO: &str = "paper-tank";

/// Keys the page reads and keeps in the URL as they were given (not part of the view's state).
const KEPT: [&str; 11] = [
    "open",
    "backend",
    "panels",
    "speed",
    "budget",
    "edl",
    "canvas",
    "moving_ms",
    "sigma",
    "points",
    "epsilon",
];

/// What the query asks for, before the scenario is built.
#[derive(Clone, Debug)]
pub struct PageQuery {
    pub scenario: String,
    pub options: ViewOptions,
    /// One line per bad key.
    pub errors: Vec<String>,
}

fn flag(v: &str) -> Option<bool> {
    match v {
        "1" | "true" | "yes" | "on" | "" => Some(true),
        "0" | "false" | "no" | "off" => Some(false),
        _ => None,
    }
}

fn size(v: &str) -> Option<[u32; 2]> {
    let (w, h) = v.split_once(['x', 'X'])?;
    let (w, h) = (w.parse::<u32>().ok()?, h.parse::<u32>().ok()?);
    (w > 0 && h > 0 && w <= 8192 && h <= 8192).then_some([w, h])
}

/// Reads the query into the page's options (the scenario is named, not built yet).
pub fn parse_query(query: &str) -> PageQuery {
    let mut o = ViewOptions::default();
    let mut scenario = DEFAULT_SCENARIO.to_string();
    let mut errors = Vec::new();
    let mut play = None;
    fn expected(errors: &mut Vec<String>, key: &str, value: &str, what: &str) {
        errors.push(format!("URL: {key}={value:?}: expected {what}"));
    }
    for (k, v) in parse_pairs(query) {
        match k.as_str() {
            "scenario" => scenario = v,
            "policy" => o.run.policy = v,
            "method" => match MethodName::parse(&v) {
                Some(m) => o.run.method = m,
                None => expected(&mut errors, &k, &v, "mh, fmrmc, ub or mub"),
            },
            "seed" => match v.parse() {
                Ok(s) => o.run.seed = s,
                Err(_) => expected(&mut errors, &k, &v, "a whole number"),
            },
            "trial" => match v.parse() {
                Ok(t) => o.run.trial = t,
                Err(_) => expected(&mut errors, &k, &v, "a whole number"),
            },
            "steps" | "moves" => match v.parse::<usize>() {
                Ok(n) if n > 0 => o.run.steps = Some(n),
                _ => expected(&mut errors, &k, &v, "a whole number of moves, at least 1"),
            },
            "step" => match v.parse() {
                Ok(n) => o.steps = Some(n),
                Err(_) => expected(&mut errors, &k, &v, "a step number"),
            },
            "play" => match flag(&v) {
                Some(p) => play = Some(p),
                None => expected(&mut errors, &k, &v, "1 or 0"),
            },
            "speed" => match v.parse::<f64>() {
                Ok(s) if s.is_finite() && s > 0.0 => o.speed = s,
                _ => expected(&mut errors, &k, &v, "a positive number of steps per second"),
            },
            "panels" => match flag(&v) {
                Some(p) => o.hide_panels = !p,
                None => expected(&mut errors, &k, &v, "1 or 0"),
            },
            "backend" => match v.as_str() {
                "webgpu" | "webgl2" => o.backend = Some(v),
                _ => expected(&mut errors, &k, &v, "webgpu or webgl2"),
            },
            "budget" => match v.parse::<u64>() {
                Ok(n) => o.point_budget = (n > 0).then_some(n),
                Err(_) => expected(&mut errors, &k, &v, "a number of points"),
            },
            "sigma" => {
                let parts: Vec<Option<f64>> = v.split(',').map(|x| x.parse().ok()).collect();
                match parts.as_slice() {
                    [Some(a)] => o.detect.sigma = Some([*a; 3]),
                    [Some(a), Some(b), Some(c)] => o.detect.sigma = Some([*a, *b, *c]),
                    _ => expected(&mut errors, &k, &v, "the scans' noise variances VX,VY,VZ or one V"),
                }
            }
            "points" => match v.parse::<usize>() {
                Ok(n) if n > 0 => o.detect.points = n,
                _ => expected(&mut errors, &k, &v, "reference points to sample from a mesh (>= 1)"),
            },
            "epsilon" => match v.parse::<f64>() {
                Ok(e) if e.is_finite() && e > 0.0 => o.detect.params.epsilon = e,
                _ => expected(&mut errors, &k, &v, "the anomaly height ε in model units (> 0)"),
            },
            "bench" => match v.parse::<usize>() {
                Ok(n) if n > 0 => o.bench_frames = Some(n),
                _ => expected(&mut errors, &k, &v, "a number of frames to orbit (>= 1)"),
            },
            "moving_ms" => match v.parse::<f64>() {
                Ok(t) if t.is_finite() && t >= 0.0 => o.moving_frame_ms = (t > 0.0).then_some(t),
                _ => expected(&mut errors, &k, &v, "a frame time in ms (0: a fixed budget)"),
            },
            "edl" => match v.parse::<f32>() {
                Ok(e) if e.is_finite() && e >= 0.0 => o.edl = Some(e),
                _ => expected(&mut errors, &k, &v, "an eye-dome lighting strength >= 0"),
            },
            "screenshot" => match flag(&v) {
                Some(true) => o.screenshot = Some("ergoscan-screenshot.png".into()),
                Some(false) => o.screenshot = None,
                None => expected(&mut errors, &k, &v, "1 or 0"),
            },
            "shot" => match size(&v) {
                Some(s) => o.screenshot_size = Some(s),
                None => expected(&mut errors, &k, &v, "WIDTHxHEIGHT"),
            },
            "canvas" => o.canvas_id = v,
            "open" => o.fetch = v.split(',').filter(|u| !u.is_empty()).map(String::from).collect(),
            _ => errors.push(format!(
                "URL: unknown key {k:?} (expected scenario, policy, method, seed, trial, steps, step, play, speed, panels, backend, budget, moving_ms, edl, screenshot, shot, open, bench, sigma, points, epsilon)"
            )),
        }
    }
    o.play = play.unwrap_or(o.steps.is_none());
    PageQuery {
        scenario,
        options: o,
        errors,
    }
}

/// The page's options from its URL query: the built-in scenario built and opened live; a bad key
/// or scenario shows as the app's first error.
pub fn options_from_query(query: &str) -> ViewOptions {
    let PageQuery {
        scenario,
        mut options,
        mut errors,
    } = parse_query(query);
    if !options.fetch.is_empty() {
        // Files from the page's host instead of the built-in scenario.
        options.initial_error = errors.into_iter().next();
        return options;
    }
    match crate::state::open::builtin_scenario(&scenario) {
        Some(Ok(s)) => options.open = Some(OpenRequest::Scenario(s)),
        Some(Err(e)) => errors.push(e.to_string()),
        None => errors.push(format!(
            "URL: scenario={scenario:?}: no such built-in scenario (expected paper-tank or paper-tank-directed)"
        )),
    }
    options.initial_error = errors.into_iter().next();
    options
}

/// The query that describes the view now: the built-in scenario and run settings of a live run
/// (nothing for a file, which a reload cannot reopen), the step shown, and the page's own keys
/// (`backend`, `panels`, ...) as they were in `original`.
pub fn query_of(state: &AppState, original: &str) -> String {
    let mut pairs: Vec<(String, String)> = Vec::new();
    let source = match &state.content {
        Content::Episode(e) => Some(e.source.as_str()),
        Content::Starting { source, .. } => Some(source.as_str()),
        _ => None,
    };
    if let Some(name) = source.and_then(|s| s.strip_prefix("builtin:")) {
        let RunSettings {
            policy,
            method,
            seed,
            trial,
            steps,
        } = &state.run;
        pairs.push(("scenario".into(), name.into()));
        pairs.push(("policy".into(), policy.clone()));
        pairs.push(("method".into(), method.name().into()));
        pairs.push(("seed".into(), seed.to_string()));
        pairs.push(("trial".into(), trial.to_string()));
        if let Some(n) = steps {
            pairs.push(("steps".into(), n.to_string()));
        }
    }
    if !matches!(state.content, Content::Empty) {
        pairs.push(("step".into(), state.timeline.step.to_string()));
    }
    for (k, v) in parse_pairs(original) {
        if KEPT.contains(&k.as_str()) {
            pairs.push((k, v));
        }
    }
    let body: Vec<String> = pairs
        .iter()
        .map(|(k, v)| format!("{}={}", encode(k), encode(v)))
        .collect();
    if body.is_empty() {
        String::new()
    } else {
        format!("?{}", body.join("&"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::AppState;

    #[test]
    fn no_query_is_the_paper_tank_live_and_playing() {
        let q = parse_query("");
        assert_eq!(q.scenario, "paper-tank");
        assert!(q.options.play);
        assert_eq!(q.options.run, RunSettings::default());
        assert!(q.errors.is_empty());
        let o = options_from_query("");
        assert!(matches!(o.open, Some(OpenRequest::Scenario(_))));
        assert_eq!(o.initial_error, None);
    }

    #[test]
    fn every_key_is_read() {
        let q = parse_query(
            "?scenario=paper-tank-directed&policy=greedy&method=mh&seed=7&trial=2&steps=5&step=3&play=1&speed=30&panels=0&backend=webgl2&budget=0&screenshot=1&shot=320x200",
        );
        assert!(q.errors.is_empty(), "{:?}", q.errors);
        assert_eq!(q.scenario, "paper-tank-directed");
        let o = q.options;
        assert_eq!(
            o.run,
            RunSettings {
                policy: "greedy".into(),
                method: MethodName::Mh,
                seed: 7,
                trial: 2,
                steps: Some(5),
            }
        );
        assert_eq!(o.steps, Some(3));
        assert!(o.play);
        assert_eq!(o.speed, 30.0);
        assert!(o.hide_panels);
        assert_eq!(o.backend.as_deref(), Some("webgl2"));
        assert_eq!(o.point_budget, None);
        assert!(o.screenshot.is_some());
        assert_eq!(o.screenshot_size, Some([320, 200]));
    }

    #[test]
    fn the_detector_settings_come_from_the_url() {
        let o = parse_query("sigma=40&points=6000&epsilon=0.02&moving_ms=0").options;
        assert_eq!(o.detect.sigma, Some([40.0; 3]));
        assert_eq!(o.detect.points, 6000);
        assert_eq!(o.detect.params.epsilon, 0.02);
        assert_eq!(o.moving_frame_ms, None);
        let o = parse_query("sigma=1,2,3").options;
        assert_eq!(o.detect.sigma, Some([1.0, 2.0, 3.0]));
        let q = parse_query("sigma=1,2&points=0&epsilon=-1");
        assert_eq!(q.errors.len(), 3, "{:?}", q.errors);
        assert_eq!(q.options.detect, crate::options::DetectSettings::default());
    }

    #[test]
    fn a_step_without_play_shows_that_step_still() {
        let o = parse_query("step=4").options;
        assert_eq!(o.steps, Some(4));
        assert!(!o.play);
        assert!(!parse_query("play=0").options.play);
    }

    #[test]
    fn bad_values_name_their_key_and_keep_the_default() {
        let q = parse_query("seed=x&method=abc&steps=0&shot=10&backend=metal&what=1");
        assert_eq!(q.options.run, RunSettings::default());
        assert_eq!(q.options.screenshot_size, None);
        assert_eq!(q.options.backend, None);
        assert_eq!(q.errors.len(), 6, "{:?}", q.errors);
        for (e, key) in q
            .errors
            .iter()
            .zip(["seed", "method", "steps", "shot", "backend", "what"])
        {
            assert!(e.starts_with("URL: ") && e.contains(key), "{e}");
            assert!(!e.contains('\n'));
        }
        let o = options_from_query("scenario=nope");
        assert!(o.open.is_none());
        assert!(o.initial_error.unwrap().contains("nope"));
    }

    #[test]
    fn percent_escapes_decode_and_encode() {
        assert_eq!(decode("a%20b+c%2Fd"), "a b c/d");
        assert_eq!(decode("100%"), "100%");
        assert_eq!(decode("%zz%4"), "%zz%4");
        assert_eq!(encode("ergodic-memory a/b"), "ergodic-memory%20a%2Fb");
        assert_eq!(
            parse_pairs("?x=1&&y&z=%3D"),
            vec![
                ("x".into(), "1".into()),
                ("y".into(), String::new()),
                ("z".into(), "=".into())
            ]
        );
    }

    #[test]
    fn the_query_follows_the_live_run_and_keeps_the_page_keys() {
        let options = options_from_query("?seed=3&steps=4&backend=webgl2&panels=0&screenshot=1");
        let mut state = AppState::new(&options);
        assert_eq!(query_of(&state, "?backend=webgl2"), "?backend=webgl2");
        state.open(options.open.clone().unwrap(), &|_| Err("none".into()));
        state.timeline.step = 2;
        let q = query_of(
            &state,
            "?seed=3&steps=4&backend=webgl2&panels=0&screenshot=1",
        );
        assert_eq!(
            q,
            "?scenario=paper-tank&policy=ergodic&method=mub&seed=3&trial=0&steps=4&step=2&backend=webgl2&panels=0"
        );
        // Reading it back gives the same run, at that step, still.
        let back = parse_query(&q);
        assert!(back.errors.is_empty());
        assert_eq!(back.options.run, options.run);
        assert_eq!(back.options.steps, Some(2));
        assert!(!back.options.play);
    }
}
