//! The named selector readings and controls of `AgentConfig::by_name` (docs/design.md §12):
//! each preset has the parameters its documentation gives, and the ablations behave as
//! their definitions say (α = 0 learns nothing, no annealing keeps the temperature, no
//! Q-bias with argmax on an untrained table is the greedy heuristic choice).

use ibsr_core::gridworld::GridWorld;
use ibsr_core::select::{HeuristicSign, Selection};
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env, LearnerKind, Selector, SelectorKind};

/// `(name, learner, selector, α, (w, sign, selection, q_bias, annealed))`, written from the
/// presets' documentation; the informed tuple is `None` for the other selectors.
type Expected = (
    &'static str,
    LearnerKind,
    SelectorKind,
    f64,
    Option<(f64, HeuristicSign, Selection, bool, bool)>,
);

const EXPECTED: [Expected; 11] = {
    use HeuristicSign::{PaperLiteral, Subtract};
    use LearnerKind::{QLearning as Q, TrueOnlineSarsa as Tosl};
    use Selection::{Argmax, Sample};
    use SelectorKind::{Boltzmann, Informed, QBiased};
    [
        ("q-sr", Q, Boltzmann, 0.1, None),
        ("tosl-qbiassr", Tosl, QBiased, 0.1, None),
        (
            "tosl-ibsr",
            Tosl,
            Informed,
            0.1,
            Some((5.0, Subtract, Sample, true, true)),
        ),
        (
            "tosl-ibsr-paper",
            Tosl,
            Informed,
            0.1,
            Some((1.0, PaperLiteral, Argmax, true, true)),
        ),
        (
            "tosl-ibsr-signfix",
            Tosl,
            Informed,
            0.1,
            Some((1.0, Subtract, Argmax, true, true)),
        ),
        (
            "tosl-ibsr-alpha0",
            Tosl,
            Informed,
            0.0,
            Some((5.0, Subtract, Sample, true, true)),
        ),
        (
            "tosl-ibsr-alpha0-argmax",
            Tosl,
            Informed,
            0.0,
            Some((5.0, Subtract, Argmax, true, true)),
        ),
        (
            "q-ibsr",
            Q,
            Informed,
            0.1,
            Some((5.0, Subtract, Sample, true, true)),
        ),
        ("tosl-sr", Tosl, Boltzmann, 0.1, None),
        (
            "tosl-ibsr-noqbias",
            Tosl,
            Informed,
            0.1,
            Some((5.0, Subtract, Sample, false, true)),
        ),
        (
            "tosl-ibsr-noanneal",
            Tosl,
            Informed,
            0.1,
            Some((5.0, Subtract, Sample, true, false)),
        ),
    ]
};

#[test]
fn every_preset_has_its_documented_parameters() {
    assert_eq!(
        AgentConfig::NAMES.to_vec(),
        EXPECTED.iter().map(|e| e.0).collect::<Vec<_>>()
    );
    for (name, learner, kind, alpha, informed) in EXPECTED {
        let c = AgentConfig::by_name(name).unwrap();
        assert_eq!(c.name, name);
        assert_eq!(
            (c.learner, c.selector.kind(), c.alpha),
            (learner, kind, alpha),
            "{name}"
        );
        assert_eq!(AgentConfig::from_json(&c.to_json()).unwrap(), c, "{name}");
        match (&c.selector, informed) {
            (Selector::Informed(i), Some((w, sign, selection, q_bias, annealed))) => {
                assert_eq!(
                    (i.heuristic_weight, i.heuristic_sign, i.selection, i.q_bias),
                    (w, sign, selection, q_bias),
                    "{name}"
                );
                let a = &i.annealing;
                assert_eq!(a.t_max(), 1.0, "{name}");
                assert_eq!(
                    a.t_min() < a.t_max() && a.epsilon() > 0.0,
                    annealed,
                    "{name}"
                );
            }
            (Selector::Boltzmann { temperature, lrle }, None) => {
                assert_eq!((*temperature, lrle.is_some()), (1.0, false), "{name}");
            }
            (Selector::QBiased { lrle, .. }, None) => assert!(lrle.is_some(), "{name}"),
            (s, i) => panic!("{name}: selector {s:?} against {i:?}"),
        }
    }
}

#[test]
fn q_bias_off_is_rejected_outside_the_informed_selector() {
    let err = AgentConfig::q_sr()
        .with_overrides_json(r#"{"q_bias": false}"#)
        .unwrap_err();
    assert!(err.to_string().contains("q_bias"), "{err}");
}

#[test]
fn configurations_saved_without_q_bias_keep_the_bias() {
    let mut value = AgentConfig::tosl_ibsr().to_value();
    value.as_object_mut().unwrap().remove("q_bias");
    assert_eq!(
        AgentConfig::from_value(value).unwrap(),
        AgentConfig::tosl_ibsr()
    );
}

const OPEN: &str = "\
.......G
........
........
S.......";

fn config(steps: usize) -> TrainConfig {
    TrainConfig {
        measure_time: false,
        ..TrainConfig::new(2, steps, GoalMode::Latch { steps: 5 }).unwrap()
    }
}

#[test]
fn alpha0_learns_nothing() {
    for name in ["tosl-ibsr-alpha0", "tosl-ibsr-alpha0-argmax"] {
        let mut env = GridWorld::parse(OPEN).unwrap();
        let c = AgentConfig::by_name(name).unwrap();
        let mut agent = Agent::new(&c, env.state_space(), env.n_actions(), 3).unwrap();
        let record = train(&mut env, &mut agent, &config(200), 9).unwrap();
        assert!(record.episode_stats.iter().any(|s| s.learning_steps > 0));
        assert!(agent.q().iter().all(|&q| q == 0.0), "{name} changed Q");
    }
}

#[test]
fn noanneal_keeps_the_temperature() {
    let mut env = GridWorld::parse(OPEN).unwrap();
    let c = AgentConfig::by_name("tosl-ibsr-noanneal").unwrap();
    let mut agent = Agent::new(&c, env.state_space(), env.n_actions(), 3).unwrap();
    let mut h = vec![0.0; env.n_actions()];
    let s = env.reset(0).unwrap();
    env.heuristic(&mut h);
    for _ in 0..500 {
        agent.act(s, &h).unwrap();
        assert_eq!(agent.temperature(), 1.0);
    }
}

/// With α = 0, no Q-bias and argmax, the scores are `0 − w · I`: every choice is the move
/// whose target is nearest the goal. Checked against the minimum of the heuristic itself
/// along a whole walk (on this open grid the minimum is unique in every cell off the goal).
#[test]
fn noqbias_argmax_on_an_untrained_table_follows_the_heuristic() {
    let c = AgentConfig::by_name("tosl-ibsr-noqbias")
        .unwrap()
        .with_overrides_json(r#"{"alpha": 0.0, "selection": "argmax"}"#)
        .unwrap();
    let mut env = GridWorld::parse(OPEN).unwrap();
    let mut agent = Agent::new(&c, env.state_space(), env.n_actions(), 5).unwrap();
    let mut h = vec![0.0; env.n_actions()];
    let mut s = env.reset(0).unwrap();
    for _ in 0..7 {
        env.heuristic(&mut h);
        let best = (0..h.len()).min_by(|&a, &b| h[a].total_cmp(&h[b])).unwrap();
        assert_eq!(h.iter().filter(|&&v| v == h[best]).count(), 1);
        let a = agent.act(s, &h).unwrap();
        assert_eq!(a, best);
        let t = env.step(a).unwrap();
        s = t.next_state;
        if t.terminated {
            return;
        }
    }
    panic!("the greedy walk did not reach the goal in 7 moves");
}
