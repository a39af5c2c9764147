"""Steps per second of TOSL-iBSR on the same task, three ways, side by side in one run.

(a) ``rust``: a whole training run executed in Rust through the bindings
    (``ibsr._core.run_experiment``, one run, one thread, the GIL released);
(b) ``python+ibsr``: the Gymnasium env stepped from Python, the agent driven from Python
    through ibsr's learner bindings (``ibsr.Agent.act`` / ``.learn``);
(c) ``python+numpy``: the same env loop with an idiomatic NumPy implementation of TOSL-iBSR
    written below (dense tables, vectorised trace update, vectorised Q-bias and softmax).

It also times the learners alone on one recorded stream of transitions (no simulator), which
isolates what each learner implementation costs per step.

    python benches/bench_python.py                    # maze4x4, grid task, 2 x 3600 steps
    python benches/bench_python.py --steps 1000 --episodes 1 --scene scatter6x6

Speed is measured here, never asserted in tests; the figures go to benches/README.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ENV_IDS = {
    ("maze4x4", "grid"): "ibsr/Maze4x4-v0",
    ("scatter6x6", "grid"): "ibsr/Scatter6x6-v0",
    ("maze4x4", "wheels"): "ibsr/Maze4x4Wheels-v0",
    ("scatter6x6", "wheels"): "ibsr/Scatter6x6Wheels-v0",
}


@dataclass
class NumpyToslIbsr:
    """TOSL-iBSR in idiomatic NumPy: true online Sarsa(λ) with dense dutch traces, the
    Q-bias of DESIGN.md §3.3 by reshaping the table into one axis per input variable, and
    annealed informed-biased Boltzmann sampling. Mirrors ``AgentConfig.tosl_ibsr()``."""

    sizes: tuple[int, ...]
    n_actions: int
    alpha: float = 0.1
    gamma: float = 0.9
    lam: float = 0.9
    heuristic_weight: float = 5.0
    t_max: float = 1.0
    t_min: float = 0.05
    epsilon: float = 0.001
    seed: int = 0

    def __post_init__(self) -> None:
        n_states = math.prod(self.sizes)
        self.q = np.zeros((n_states, self.n_actions))
        self.e = np.zeros_like(self.q)
        # First variable fastest (mixed radix): in C order the table is (k_n, ..., k_1, A).
        self.q_axes = self.q.reshape(*reversed(self.sizes), self.n_actions)
        self.rng = np.random.default_rng(self.seed)
        self.begin_episode()

    def begin_episode(self) -> None:
        self.e[:] = 0.0
        self.q_old = 0.0
        self.t = self.t_max

    def bias(self, s: int) -> np.ndarray:
        idx = np.unravel_index(s, tuple(reversed(self.sizes)))
        n = len(self.sizes)
        total = np.zeros(self.n_actions)
        for axis in range(n):
            sl = list(idx)
            sl[axis] = slice(None)
            total += self.q_axes[tuple(sl)].mean(axis=0)
        return total / n

    def act(self, s: int, heuristic: np.ndarray) -> int:
        z = (self.q[s] + self.bias(s) - self.heuristic_weight * heuristic) / self.t
        p = np.exp(z - z.max())
        p /= p.sum()
        a = int(self.rng.choice(self.n_actions, p=p))
        self.t = max(self.t_min, self.t * (1.0 - self.epsilon))
        return a

    def learn(self, s: int, a: int, r: float, s2: int, a2: int, terminal: bool) -> None:
        q_sa = self.q[s, a]
        q_next = 0.0 if terminal else self.q[s2, a2]
        delta = r + self.gamma * q_next - q_sa
        gl = self.gamma * self.lam
        self.e *= gl
        self.e[s, a] = (1.0 - self.alpha) * self.e[s, a] + 1.0  # already decayed once
        self.q += self.alpha * (delta + q_sa - self.q_old) * self.e
        self.q[s, a] -= self.alpha * (q_sa - self.q_old)
        self.q_old = q_next
