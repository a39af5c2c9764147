//! The batch step: the same results as stepping each task on its own with Gymnasium's
//! `NEXT_STEP` autoreset, independent of the thread count, and nothing half-stepped on bad
//! input.

use ibsr_core::gridworld::GridWorld;
use ibsr_core::{Env, Rng};
use ibsr_sim::{
    MAX_ENVS, Scene, SimError, SonarNoise, StepBuffers, VecTask, WheelsTask, WheelsTaskConfig,
};

/// What one batch step reports, as raw bits: per sub-task (obs, reward, terminated,
/// truncated, heuristic...).
type Frame = Vec<u64>;

/// Flat output buffers for `n` sub-tasks of `k` actions.
struct Buffers {
    obs: Vec<i64>,
    rewards: Vec<f64>,
    term: Vec<bool>,
    trunc: Vec<bool>,
    heuristic: Vec<f64>,
}

impl Buffers {
    fn new(n: usize, k: usize) -> Self {
        Buffers {
            obs: vec![-1; n],
            rewards: vec![f64::NAN; n],
            term: vec![false; n],
            trunc: vec![false; n],
            heuristic: vec![f64::NAN; n * k],
        }
    }

    fn out(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            observations: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.term,
            truncated: &mut self.trunc,
            heuristic: &mut self.heuristic,
        }
    }

    fn frame(&self) -> Frame {
        let k = self.heuristic.len() / self.obs.len();
        let mut f = Vec::new();
        for i in 0..self.obs.len() {
            f.extend([
                self.obs[i] as u64,
                self.rewards[i].to_bits(),
                u64::from(self.term[i]),
                u64::from(self.trunc[i]),
            ]);
            f.extend(
                self.heuristic[i * k..(i + 1) * k]
                    .iter()
                    .map(|h| h.to_bits()),
            );
        }
        f
    }
}

/// A tiny grid world whose goal random actions reach within a few dozen steps.
fn corridor() -> GridWorld {
    GridWorld::parse("S.G").unwrap()
}

/// Wheels tasks with sonar noise loud enough that episodes show their seed within a few
/// steps (at 0.05 m and 10 %, 60 steps from two seeds gave the same frames), short steps.
fn noisy_wheels() -> WheelsTask {
    let config = WheelsTaskConfig {
        step_duration: 0.25,
        noise: SonarNoise {
            range_std: 0.3,
            dropout: 0.3,
            ..SonarNoise::default()
        },
        ..WheelsTaskConfig::default()
    };
    WheelsTask::new(Scene::builtin("maze4x4").unwrap(), config).unwrap()
}

/// The action batches of a run: `steps` rows of `n` uniform actions.
fn action_rows(n: usize, k: usize, steps: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut rng = Rng::new(seed);
    (0..steps)
        .map(|_| (0..n).map(|_| rng.below(k)).collect())
        .collect()
}

/// The batch's frames: the reset frame, then one per action row.
fn batch_frames<T: Env + Send>(
    batch: &mut VecTask<T>,
    seed: u64,
    rows: &[Vec<usize>],
) -> Vec<Frame> {
    let mut b = Buffers::new(batch.len(), batch.n_actions());
    batch.reset(seed, &mut b.obs, &mut b.heuristic).unwrap();
    b.rewards.fill(0.0);
    let mut frames = vec![b.frame()];
    for row in rows {
        batch.step(row, b.out()).unwrap();
        frames.push(b.frame());
    }
    frames
}

/// Reference: each task stepped on its own, written from Gymnasium's description of
/// `NEXT_STEP` autoreset and `TimeLimit` (the step after an episode's end resets instead,
/// reward 0, flags false; `truncated` once `limit` steps have been taken since the reset).
fn reference_frames<T: Env>(
    tasks: &mut [T],
    seed: u64,
    limit: u64,
    rows: &[Vec<usize>],
) -> Vec<Frame> {
    let n = tasks.len();
    let k = tasks[0].n_actions();
    let mut seeds: Vec<Rng> = (0..n as u64).map(|i| Rng::derive(seed, i)).collect();
    let mut b = Buffers::new(n, k);
    let mut elapsed = vec![0u64; n];
    let mut done = vec![false; n];
    for (i, t) in tasks.iter_mut().enumerate() {
        b.obs[i] = t.reset(seeds[i].next_u64()).unwrap() as i64;
        b.rewards[i] = 0.0;
        t.heuristic(&mut b.heuristic[i * k..(i + 1) * k]);
    }
    let mut frames = vec![b.frame()];
    for row in rows {
        for (i, t) in tasks.iter_mut().enumerate() {
            if done[i] {
                b.obs[i] = t.reset(seeds[i].next_u64()).unwrap() as i64;
                (b.rewards[i], b.term[i], b.trunc[i]) = (0.0, false, false);
                elapsed[i] = 0;
                done[i] = false;
            } else {
                let tr = t.step(row[i]).unwrap();
                elapsed[i] += 1;
                b.obs[i] = tr.next_state as i64;
                b.rewards[i] = tr.reward;
                b.term[i] = tr.terminated;
                b.trunc[i] = tr.truncated || elapsed[i] >= limit;
                done[i] = b.term[i] || b.trunc[i];
            }
            t.heuristic(&mut b.heuristic[i * k..(i + 1) * k]);
        }
        frames.push(b.frame());
    }
    frames
}

#[test]
fn batch_equals_tasks_stepped_one_by_one_with_terminations_and_truncations() {
    let (n, limit) = (7, 5);
    let rows = action_rows(n, 9, 400, 3);
    let mut batch = VecTask::build(n, Some(limit), |_| Ok::<_, SimError>(corridor())).unwrap();
    let mut alone: Vec<GridWorld> = (0..n).map(|_| corridor()).collect();
    let got = batch_frames(&mut batch, 11, &rows);
    assert_eq!(got, reference_frames(&mut alone, 11, limit, &rows));
    // Both kinds of episode end happen in this run, each followed by a reset step.
    let flags = |f: &Frame, at: usize| (0..n).filter(|i| f[i * 13 + at] == 1).count();
    assert!(
        got.iter().map(|f| flags(f, 2)).sum::<usize>() > 20,
        "too few terminations"
    );
    assert!(
        got.iter().map(|f| flags(f, 3)).sum::<usize>() > 20,
        "too few truncations"
    );
}

#[test]
fn physical_batch_equals_tasks_alone_and_ignores_the_thread_count() {
    let (n, limit) = (5, 15);
    let rows = action_rows(n, 9, 60, 4);
    let mut alone: Vec<WheelsTask> = (0..n).map(|_| noisy_wheels()).collect();
    let expected = reference_frames(&mut alone, 21, limit, &rows);
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| {
            let mut batch =
                VecTask::build(n, Some(limit), |_| Ok::<_, SimError>(noisy_wheels())).unwrap();
            batch_frames(&mut batch, 21, &rows)
        });
        assert!(
            got == expected,
            "{threads} threads: the batch differs from the tasks alone"
        );
    }
    // The seed shows in these frames (the same actions from another seed give others), so a
    // batch that seeded its sub-tasks differently could not have matched.
    let mut again: Vec<WheelsTask> = (0..n).map(|_| noisy_wheels()).collect();
    assert!(reference_frames(&mut again, 22, limit, &rows) != expected);
    let mut same_rows: Vec<WheelsTask> = (0..n).map(|_| noisy_wheels()).collect();
    let one_row = vec![vec![8; n]; 1];
    let first = &reference_frames(&mut same_rows, 21, limit, &one_row)[1];
    // Sub-tasks taking the same action from the same start see different noise.
    assert!((1..n).any(|i| first[i * 13..i * 13 + 13] != first[..13]));
}

#[test]
fn explicit_reset_seeds_are_the_ones_used() {
    let mut batch = VecTask::build(2, Some(1), |_| Ok::<_, SimError>(noisy_wheels())).unwrap();
    let mut b = Buffers::new(2, 9);
    batch
        .reset_with_seeds(&[5, 6], &mut b.obs, &mut b.heuristic)
        .unwrap();
    batch.step(&[8, 8], b.out()).unwrap(); // truncated by the limit of one step
    assert!(b.trunc.iter().all(|&t| t) && batch.pending_reset(0) && batch.pending_reset(1));
    batch
        .step_with_reset_seeds(&[0, 0], &[40, 41], b.out())
        .unwrap();
    let mut lone = noisy_wheels();
    assert_eq!(b.obs[1], lone.reset(41).unwrap() as i64);
    assert_eq!(batch.task(1).position(), lone.position());
    assert_eq!((b.rewards[1], b.term[1], b.trunc[1]), (0.0, false, false));
}

#[test]
fn a_bad_action_anywhere_leaves_every_task_unmoved() {
    let mut batch = VecTask::build(3, None, |_| Ok::<_, SimError>(noisy_wheels())).unwrap();
    let mut b = Buffers::new(3, 9);
    batch.reset(1, &mut b.obs, &mut b.heuristic).unwrap();
    batch.step(&[8, 8, 8], b.out()).unwrap();
    let before: Vec<[f64; 2]> = (0..3).map(|i| batch.task(i).position()).collect();
    let snapshot = b.frame();
    let err = batch.step(&[8, 8, 9], b.out()).unwrap_err();
    assert!(matches!(
        err,
        SimError::Core(ibsr_core::Error::ActionOutOfRange {
            action: 9,
            n_actions: 9
        })
    ));
    assert_eq!(b.frame(), snapshot, "buffers written by a rejected batch");
    let after: Vec<[f64; 2]> = (0..3).map(|i| batch.task(i).position()).collect();
    assert_eq!(before, after, "a sub-task moved in a rejected batch");
    // Wrong buffer or batch lengths are named errors too, also before anything moves.
    let err = batch.step(&[8, 8], b.out()).unwrap_err();
    assert!(err.to_string().contains("`actions`"), "{err}");
    let mut short = Buffers::new(3, 8);
    let err = batch.step(&[8, 8, 8], short.out()).unwrap_err();
    assert!(err.to_string().contains("`heuristic`"), "{err}");
    let after: Vec<[f64; 2]> = (0..3).map(|i| batch.task(i).position()).collect();
    assert_eq!(before, after);
}

#[test]
fn batch_sizes_are_checked_before_any_task_is_made() {
    for n in [0, MAX_ENVS + 1, usize::MAX] {
        let mut made = 0;
        let err = VecTask::build(n, None, |_| {
            made += 1;
            Ok::<_, SimError>(corridor())
        })
        .unwrap_err();
        assert!(err.to_string().contains("`num_envs`"), "{err}");
        assert_eq!(made, 0);
    }
    assert!(VecTask::<GridWorld>::new(Vec::new(), None).is_err());
    let err = VecTask::new(vec![corridor()], Some(0)).unwrap_err();
    assert!(err.to_string().contains("`max_episode_steps`"), "{err}");
}

/// A do-nothing task with `n` actions, to mix action counts in one batch.
#[derive(Debug)]
struct Idle(usize, ibsr_core::StateSpace);

impl Env for Idle {
    fn state_space(&self) -> &ibsr_core::StateSpace {
        &self.1
    }
    fn n_actions(&self) -> usize {
        self.0
    }
    fn reset(&mut self, _: u64) -> ibsr_core::Result<usize> {
        Ok(0)
    }
    fn step(&mut self, _: usize) -> ibsr_core::Result<ibsr_core::Transition> {
        Ok(ibsr_core::Transition {
            next_state: 0,
            reward: 0.0,
            terminated: false,
            truncated: false,
            collision: false,
        })
    }
    fn heuristic(&self, out: &mut [f64]) {
        out.fill(0.0)
    }
    fn position(&self) -> [f64; 2] {
        [0.0; 2]
    }
}

#[test]
fn sub_tasks_must_agree_on_the_number_of_actions() {
    let idle = |n| Idle(n, ibsr_core::StateSpace::new(vec![1]).unwrap());
    let err = VecTask::new(vec![idle(9), idle(9), idle(2)], None).unwrap_err();
    assert!(err.to_string().contains("tasks[2].n_actions"), "{err}");
}
