"""igmn.rl: the IGMN agent on Gymnasium's interface."""

import copy
import pickle
import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import igmn.rl  # noqa: E402
from gymnasium import spaces  # noqa: E402


class Bandit(gym.Env):
    """One step per episode: action k pays PAY[k]; the observation is a constant."""

    PAY = [0.2, 1.0, 0.5]

    def __init__(self):
        self.observation_space = spaces.Box(0.0, 1.0, (1,), dtype=np.float64)
        self.action_space = spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.array([0.5]), {}

    def step(self, action):
        return np.array([0.5]), self.PAY[int(action)], True, False, {}


class Chain(gym.Env):
    """States 0 … 4 (a Discrete observation); action 1 moves right, 0 left; reaching 4 pays 1
    and ends the episode, every other step costs 0.05; at most 30 steps."""

    def __init__(self):
        self.observation_space = spaces.Discrete(5)
        self.action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s, self.t = 0, 0
        return self.s, {}

    def step(self, action):
        self.s = min(4, self.s + 1) if action == 1 else max(0, self.s - 1)
        self.t += 1
        done = self.s == 4
        return self.s, 1.0 if done else -0.05, done, self.t >= 30, {}


def test_a_bandit_is_learned_to_its_best_arm():
    env = Bandit()
    agent = igmn.rl.agent_for(env, gamma=0.9, q_range=(0.0, 1.2), epsilon=0.3, seed=3,
                              delta=0.05)
    result = igmn.rl.train(env, agent, episodes=300, seed=0, progress=False)
    assert result.lengths.tolist() == [1] * 300
    assert agent.greedy([0.5]) == 1
    q = [agent.q([0.5], k) for k in range(3)]
    assert np.argmax(q) == 1 and abs(q[1] - 1.0) < 0.1, q
    # Later episodes pay more than the first ones: exploration leaves the best arm less often.
    assert result.returns[-100:].mean() > result.returns[:30].mean()


def test_a_chain_is_learned_to_go_right():
    env = Chain()
    agent = igmn.rl.agent_for(env, gamma=0.9, q_range=(-1.0, 1.2), epsilon=0.2, seed=1,
                              delta=0.05, exploration_halflife=20.0)
    result = igmn.rl.train(env, agent, episodes=200, seed=0, progress=False)
    # The optimum takes 4 steps; greedy, every state moves right.
    assert [agent.greedy(s) for s in range(4)] == [1] * 4
    assert np.median(result.lengths[-50:]) <= 5, result.lengths[-50:]


def _pendulum_run(seed, episodes=2):
    env = gym.make("Pendulum-v1")
    agent = igmn.rl.agent_for(env, gamma=0.9, seed=seed, delta=0.05, epsilon=0.3)
    result = igmn.rl.train(env, agent, episodes=episodes, seed=seed, progress=False)
    return agent, result


def test_pendulum_runs_and_is_bit_identical_for_a_seed():
    # The environment takes the agent's actions as they are (ints for a Discrete space).
    env = gym.make("CartPole-v1")
    cart = igmn.rl.agent_for(env, gamma=0.95, warmup_steps=100)
    obs, _ = env.reset(seed=0)
    a = cart.start(obs)
    assert isinstance(a, int)
    obs2, r, term, trunc, _ = env.step(a)
    assert isinstance(cart.observe(obs, a, r, obs2, term, trunc), (int, type(None)))
    a1, r1 = _pendulum_run(5)
    a2, r2 = _pendulum_run(5)
    assert r1.lengths.tolist() == [200, 200]
    assert np.array_equal(r1.returns, r2.returns)
    assert a1.to_bytes() == a2.to_bytes()
    assert a1.units_added > 0 and a1.episodes == 2
    _, r3 = _pendulum_run(6)
    assert not np.array_equal(r1.returns, r3.returns)


def test_save_load_and_pickle_resume_bit_for_bit(tmp_path):
    env = gym.make("Pendulum-v1")
    agent, _ = _pendulum_run(7, episodes=1)
    path = tmp_path / "agent.bin"
    agent.save(path)
    raw = tmp_path / "raw.bin"
    agent.agent.save(raw)
    copies = [igmn.rl.GymAgent.load(path), pickle.loads(pickle.dumps(agent)), copy.deepcopy(agent),
              igmn.rl.GymAgent(igmn.rl.Agent.load(raw), env.observation_space, env.action_space)]
    base = igmn.rl.train(env, agent, episodes=1, seed=100, progress=False)
    for c in copies:
        again = igmn.rl.train(env, c, episodes=1, seed=100, progress=False)
        assert np.array_equal(again.returns, base.returns)
        assert c.to_bytes() == agent.to_bytes()
    with pytest.raises(igmn.CorruptModelError):
        igmn.rl.Agent.from_bytes(b"not an agent")
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    with pytest.raises(igmn.CorruptModelError, match="x.csv"):
        igmn.rl.Agent.load(tmp_path / "x.csv")
    with pytest.raises(ValueError, match="x.csv"):
        igmn.rl.GymAgent.load(tmp_path / "x.csv")


def test_bad_input_raises_and_leaves_the_agent_unchanged():
    env = gym.make("Pendulum-v1")
    agent, _ = _pendulum_run(8, episodes=1)
    s = np.array([1.0, 0.0, 0.5])
    a = agent.start(s)
    before = agent.to_bytes()
    bad_calls = [
        (lambda: agent.observe([1.0, 0.0], a, -1.0, s, False, False), "expected 3 values"),
        (lambda: agent.observe(["a", "b", "c"], a, -1.0, s, False, False), "must be numbers"),
        (lambda: agent.observe(s, a, float("nan"), s, False, False), "reward"),
        (lambda: agent.observe(s, [9.0], -1.0, s, False, False), "outside its bounds"),
        (lambda: agent.observe(s, a, -1.0, [np.inf, 0, 0], False, False), "not finite"),
        (lambda: agent.act(np.zeros((2, 3))), "expected 3 values"),
    ]
    for call, message in bad_calls:
        with pytest.raises(ValueError, match=message):
            call()
        assert agent.to_bytes() == before
    chain = igmn.rl.agent_for(Chain(), gamma=0.9, q_range=(-1.0, 1.2))
    first = chain.start(0)
    assert isinstance(first, int) and first in (0, 1)
    before = chain.to_bytes()
    for bad in (5, 0.5, [0, 1], "a"):
        with pytest.raises(ValueError, match="action"):
            chain.observe(0, bad, 0.0, 1, False, False)
    with pytest.raises(ValueError, match="observation"):
        chain.observe(7, 1, 0.0, 1, False, False)
    assert chain.to_bytes() == before
    with pytest.raises(ValueError, match="not one of the agent's discrete actions"):
        chain.agent.observe([0.0], [0.5], 0.0, [1.0], False, False)
    with pytest.raises(ValueError, match="actions must be one of"):
        igmn.rl.Agent([(0, 1)], [(0, 1)], (0, 1), 0.9, actions="fast")
    with pytest.raises(ValueError, match="finite range"):
        igmn.rl.Agent([(0, np.inf)], [(0, 1)], (0, 1), 0.9)


def test_unbounded_observations_take_their_bounds_from_a_warmup():
    env = gym.make("CartPole-v1")  # velocities are unbounded in its space
    agent = igmn.rl.agent_for(env, gamma=0.9, warmup_steps=300, seed=2)
    assert agent.bounds_from_warmup == [1, 3]
    lo, hi = zip(*agent.state_bounds)
    assert all(np.isfinite(lo)) and all(np.isfinite(hi))
    result = igmn.rl.train(env, agent, episodes=3, seed=0, progress=False)
    assert (result.lengths > 0).all()


def test_importing_without_gymnasium_says_what_to_install():
    code = "import sys; sys.modules['gymnasium'] = None\nimport igmn.rl"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode != 0 and "igmn[rl]" in out.stderr, out.stderr


def test_a_state_values_own_delta_and_the_preference_for_known_actions_are_checked():
    agent = igmn.rl.Agent([(0, 1), (-3, 3)], [(-1, 1)], (-1, 1), 0.9, actions="search",
                          levels=3, epsilon=0.0, state_deltas=[0.2, 0.01], support=0.1)
    a = agent.start([0.5, 0.0])
    assert a.shape == (1,) and -1.0 <= a[0] <= 1.0
    for bad, message in [({"state_deltas": [0.1]}, "one value per state value"),
                         ({"support": -1.0}, "known actions")]:
        with pytest.raises(ValueError, match=message):
            igmn.rl.Agent([(0, 1), (-3, 3)], [(-1, 1)], (-1, 1), 0.9, actions="search",
                          levels=3, **bad)
