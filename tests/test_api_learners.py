"""QLearning and TrueOnlineSarsa against NumPy references written here, on random streams.

The true online Sarsa(lambda) reference is the *linear* algorithm of van Seijen et al. (2016,
Algorithm 2, dutch traces) with one-hot features, not the tabular shortcut the library uses.
"""

import math

import numpy as np
import pytest

import ibsr


class LinearTrueOnlineSarsa:
    """van Seijen et al. 2016, true online Sarsa(lambda) with features phi(s, a) one-hot."""

    def __init__(self, n_states, n_actions, alpha, gamma, lam, q0):
        self.n_actions, self.alpha, self.gamma, self.lam = n_actions, alpha, gamma, lam
        self.theta = np.array(q0, dtype=float).reshape(-1)
        self.e = np.zeros_like(self.theta)
        self.v_old = 0.0

    def phi(self, s, a):
        x = np.zeros_like(self.theta)
        x[s * self.n_actions + a] = 1.0
        return x

    def update(self, s, a, r, s2, a2, terminal):
        phi = self.phi(s, a)
        phi2 = np.zeros_like(phi) if terminal else self.phi(s2, a2)
        v, v2 = self.theta @ phi, self.theta @ phi2
        delta = r + self.gamma * v2 - v
        gl = self.gamma * self.lam
        self.e = gl * self.e + phi - self.alpha * gl * (self.e @ phi) * phi
        self.theta = (
            self.theta
            + self.alpha * (delta + v - self.v_old) * self.e
            - self.alpha * (v - self.v_old) * phi
        )
        self.v_old = v2

    def end_episode(self):
        self.e[:] = 0.0
        self.v_old = 0.0

    @property
    def q(self):
        return self.theta.reshape(-1, self.n_actions)


class ReferenceQLearning:
    def __init__(self, n_states, n_actions, alpha, gamma, q0):
        self.alpha, self.gamma = alpha, gamma
        self.q = np.array(q0, dtype=float).reshape(n_states, n_actions)

    def update(self, s, a, r, s2, a2, terminal):
        target = r if terminal else r + self.gamma * self.q[s2].max()
        self.q[s, a] += self.alpha * (target - self.q[s, a])


def random_stream(rng, n_states, n_actions, length):
    """(s, a, r, s2, a2, terminal, end_episode) tuples chained like real episodes."""
    s, a = int(rng.integers(n_states)), int(rng.integers(n_actions))
    for _ in range(length):
        s2, a2 = int(rng.integers(n_states)), int(rng.integers(n_actions))
        r = float(rng.choice([-10.0, -2.0, 0.0, 10.0, rng.normal()]))
        terminal = bool(rng.random() < 0.05)
        end = terminal or bool(rng.random() < 0.02)
        yield s, a, r, s2, a2, terminal, end
        if end:
            s, a = int(rng.integers(n_states)), int(rng.integers(n_actions))
        else:
            s, a = s2, a2


@pytest.mark.parametrize("seed", range(8))
def test_true_online_sarsa_equals_linear_reference(seed):
    rng = np.random.default_rng(seed)
    n_states, n_actions = int(rng.integers(2, 12)), int(rng.integers(1, 6))
    alpha, gamma, lam = rng.uniform(0.01, 1.0), rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)
    if seed == 0:
        lam = 0.0
    if seed == 1:
        alpha, gamma, lam = 0.1, 0.9, 0.9
    q0 = rng.normal(size=(n_states, n_actions))
    learner = ibsr.TrueOnlineSarsa(n_states, n_actions, alpha=alpha, gamma=gamma, lam=lam, q0=q0)
    reference = LinearTrueOnlineSarsa(n_states, n_actions, alpha, gamma, lam, q0)
    for s, a, r, s2, a2, terminal, end in random_stream(rng, n_states, n_actions, 600):
        learner.update(s, a, r, s2, a2, terminal)
        reference.update(s, a, r, s2, a2, terminal)
        if end:
            learner.end_episode()
            reference.end_episode()
    np.testing.assert_allclose(learner.q, reference.q, rtol=1e-10, atol=1e-10)


def test_true_online_sarsa_with_lambda_zero_is_one_step_sarsa():
    rng = np.random.default_rng(42)
    n_states, n_actions, alpha, gamma = 6, 3, 0.3, 0.8
    learner = ibsr.TrueOnlineSarsa(n_states, n_actions, alpha=alpha, gamma=gamma, lam=0.0)
    q = np.zeros((n_states, n_actions))
    for s, a, r, s2, a2, terminal, end in random_stream(rng, n_states, n_actions, 400):
        learner.update(s, a, r, s2, a2, terminal)
        target = r if terminal else r + gamma * q[s2, a2]
        q[s, a] += alpha * (target - q[s, a])
        if end:
            learner.end_episode()
    np.testing.assert_allclose(learner.q, q, rtol=1e-12, atol=1e-12)


def test_true_online_sarsa_traces_follow_the_dutch_rule():
    alpha, gamma, lam = 0.5, 0.9, 0.8
    learner = ibsr.TrueOnlineSarsa(3, 2, alpha=alpha, gamma=gamma, lam=lam)
    learner.update(0, 1, 0.0, 1, 0, False)
    assert learner.trace(0, 1) == pytest.approx(1.0)
    learner.update(1, 0, 0.0, 0, 1, False)
    assert learner.trace(0, 1) == pytest.approx(gamma * lam)
    assert learner.trace(1, 0) == pytest.approx(1.0)
    learner.update(0, 1, 0.0, 2, 0, False)
    assert learner.trace(0, 1) == pytest.approx((1 - alpha) * (gamma * lam) ** 2 + 1)
    assert learner.n_active_traces == 2
    learner.end_episode()
    assert learner.n_active_traces == 0
    assert learner.trace(0, 1) == 0.0


@pytest.mark.parametrize("seed", range(4))
def test_q_learning_equals_reference(seed):
    rng = np.random.default_rng(100 + seed)
    n_states, n_actions = int(rng.integers(2, 10)), int(rng.integers(1, 6))
    alpha, gamma = rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)
    q0 = rng.normal(size=(n_states, n_actions)) if seed % 2 else np.zeros((n_states, n_actions))
    learner = ibsr.QLearning(n_states, n_actions, alpha=alpha, gamma=gamma, q0=q0)
    reference = ReferenceQLearning(n_states, n_actions, alpha, gamma, q0)
    for s, a, r, s2, a2, terminal, end in random_stream(rng, n_states, n_actions, 500):
        learner.update(s, a, r, s2, a2, terminal)
        reference.update(s, a, r, s2, a2, terminal)
        if end:
            learner.end_episode()
    np.testing.assert_allclose(learner.q, reference.q, rtol=1e-12, atol=1e-12)


def test_q_learning_converges_to_the_optimal_values_of_a_chain():
    # Chain 0 -> 1 -> 2 (terminal) moving right (action 1), reward 1 at the end; action 0
    # stays with reward 0. Q*(s, right) = gamma^(1 - s), Q*(s, stay) = gamma * Q*(s, right).
    gamma = 0.9
    learner = ibsr.QLearning(3, 2, alpha=0.5, gamma=gamma)
    for _ in range(200):
        for s in (0, 1):
            terminal = s == 1
            learner.update(s, 1, 1.0 if terminal else 0.0, s + 1, 0, terminal)
            learner.update(s, 0, 0.0, s, 0, False)
    right = np.array([gamma, 1.0])
    np.testing.assert_allclose(learner.q[:2, 1], right, rtol=1e-9)
    np.testing.assert_allclose(learner.q[:2, 0], gamma * right, rtol=1e-9)


def test_defaults_are_the_papers():
    q = ibsr.QLearning(4, 3)
    t = ibsr.TrueOnlineSarsa(4, 3)
    assert (q.alpha, q.gamma) == (0.1, 0.9)
    assert (t.alpha, t.gamma, t.lam, t.trace_mode) == (0.1, 0.9, 0.9, "exact")
    for learner in (q, t):
        assert learner.q.shape == (4, 3)
        assert learner.q.dtype == np.float64
        assert not learner.q.any()
        assert (learner.n_states, learner.n_actions) == (4, 3)


def test_q_is_a_copy_and_can_be_assigned():
    learner = ibsr.TrueOnlineSarsa(2, 2)
    view = learner.q
    view[0, 0] = 5.0
    assert learner.q[0, 0] == 0.0
    learner.q = [[1.0, 2.0], [3.0, 4.0]]
    np.testing.assert_array_equal(learner.q, [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(ibsr.ShapeMismatchError, match="`q`"):
        learner.q = np.zeros((3, 2))


def test_truncated_trace_mode_keeps_only_recent_states():
    learner = ibsr.TrueOnlineSarsa(
        10, 1, alpha=0.1, gamma=1.0, lam=1.0, trace_mode="truncated", max_states=2, min_trace=0.0
    )
    for s in range(4):
        learner.update(s, 0, 0.0, s + 1, 0, False)
    assert learner.trace_mode == "truncated"
    assert learner.n_active_traces <= 2
    assert learner.trace(0, 0) == 0.0


LEARNERS = [ibsr.QLearning, ibsr.TrueOnlineSarsa]


@pytest.mark.parametrize("cls", LEARNERS)
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"alpha": 1.5}, "alpha"),
        ({"alpha": -0.1}, "alpha"),
        ({"alpha": math.nan}, "alpha"),
        ({"gamma": 1.01}, "gamma"),
        ({"gamma": math.inf}, "gamma"),
    ],
)
def test_bad_parameters_are_rejected_by_name(cls, kwargs, name):
    with pytest.raises(ibsr.InvalidParameterError, match=f"`{name}`"):
        cls(4, 2, **kwargs)


@pytest.mark.parametrize("lam", [1.5, -1.0, math.nan])
def test_bad_lambda_is_rejected(lam):
    with pytest.raises(ibsr.InvalidParameterError, match="lambda"):
        ibsr.TrueOnlineSarsa(4, 2, lam=lam)


def test_bad_trace_mode_is_rejected():
    with pytest.raises(ibsr.InvalidParameterError, match="trace_mode"):
        ibsr.TrueOnlineSarsa(4, 2, trace_mode="approximate")
    with pytest.raises(ibsr.InvalidParameterError, match="max_states"):
        ibsr.TrueOnlineSarsa(4, 2, trace_mode="truncated", max_states=0)
    with pytest.raises(ibsr.InvalidParameterError, match="min_trace"):
        ibsr.TrueOnlineSarsa(4, 2, trace_mode="truncated", min_trace=-1.0)


@pytest.mark.parametrize("cls", LEARNERS)
def test_bad_shapes_and_sizes(cls):
    with pytest.raises(ibsr.ShapeMismatchError, match="q0"):
        cls(4, 2, q0=np.zeros((2, 4)))
    with pytest.raises(ibsr.ShapeMismatchError, match="q0"):
        cls(4, 2, q0=np.zeros(8))
    with pytest.raises(ibsr.InvalidParameterError, match="q0"):
        cls(2, 2, q0=[[0.0, math.nan], [0.0, 0.0]])
    with pytest.raises(ibsr.InvalidParameterError, match="n_states"):
        cls(-1, 2)
    with pytest.raises(ibsr.InvalidParameterError, match="n_actions"):
        cls(4, -2)
    with pytest.raises(ibsr.StateSpaceSizeError):
        cls(1 << 40, 1 << 20)
    with pytest.raises(TypeError):
        cls(4, 2, q0="not an array")


@pytest.mark.parametrize("cls", LEARNERS)
def test_bad_transitions_are_rejected_and_change_nothing(cls):
    learner = cls(4, 2)
    learner.update(0, 1, 1.0, 1, 0, False)
    before = learner.q
    cases = [
        ((4, 0, 0.0, 0, 0, False), ibsr.StateOutOfRangeError, "state 4"),
        ((-1, 0, 0.0, 0, 0, False), ibsr.StateOutOfRangeError, "state -1"),
        ((0, 2, 0.0, 0, 0, False), ibsr.ActionOutOfRangeError, "action 2"),
        ((0, -1, 0.0, 0, 0, False), ibsr.ActionOutOfRangeError, "action -1"),
        ((0, 0, 0.0, 9, 0, False), ibsr.StateOutOfRangeError, "next_state 9"),
        ((0, 0, 0.0, 0, 5, False), ibsr.ActionOutOfRangeError, "next_action 5"),
        ((0, 0, math.nan, 0, 0, False), ibsr.InvalidParameterError, "reward"),
        ((0, 0, math.inf, 0, 0, False), ibsr.InvalidParameterError, "reward"),
    ]
    for args, error, match in cases:
        with pytest.raises(error, match=match):
            learner.update(*args)
        assert issubclass(error, ValueError)
    np.testing.assert_array_equal(learner.q, before)
