"""Tests of torchrl_prorl.data: the Latin-hypercube, random-rollout and visited-state transition
sources."""
from __future__ import annotations

import importlib.util
import json
import os

import pytest
import torch
from tensordict import MemoryMappedTensor, TensorDict, TensorDictBase

from torchrl_prorl.data import (
    FORMAT_VERSION,
    TRANSITION_KEYS,
    DatasetError,
    LatinHypercubeSource,
    RandomRolloutSource,
    VisitedStateSource,
    load_buffer,
    load_dataset,
    read_metadata,
    save_dataset,
    storage,
)
from torchrl_prorl.data.__main__ import main
from torchrl_prorl.evaluation import run_episodes
from torchrl_prorl.policy import make_actor_critic
from torchrl_prorl.tasks import Acrobot, CartPole, Pendulum, make_task
from torchrl_prorl.uncertainty import Fixed, Uncertainty

TASKS = [CartPole(), Pendulum(), Acrobot()]
IDS = [t.name for t in TASKS]
_NO_MUJOCO = pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                                reason="the MuJoCo tasks need the [mujoco] extra")
# the visited-state source on every task family: the torch physics and MuJoCo's
VISITED_TASKS = [*IDS, pytest.param("inverted_pendulum", marks=_NO_MUJOCO)]


def _is_permutation(index: torch.Tensor, n: int) -> bool:
    return torch.equal(index.sort().values, torch.arange(n))


def _strata(values: torch.Tensor, bounds: torch.Tensor) -> torch.Tensor:
    """The stratum of each value between consecutive ``bounds`` (``n + 1`` increasing edges)."""
    return torch.searchsorted(bounds, values.contiguous(), right=True) - 1


def _layout(td: TensorDictBase) -> dict:
    return {k: (v.shape[1:], v.dtype) for k, v in td.items(True, True)}


@pytest.mark.parametrize("task", TASKS, ids=IDS)
@pytest.mark.parametrize("n", [1, 2, 7, 64, 500])
@pytest.mark.parametrize("scramble", [True, False])
def test_unit_cube_marginals_are_stratified(task, n, scramble):
    source = LatinHypercubeSource(task, seed=n, scramble=scramble)
    u = source.points(n)
    assert u.shape == (n, len(source.columns)) and u.dtype == torch.float64
    for column in u.unbind(-1):
        assert _is_permutation((column * n).floor().long(), n)


@pytest.mark.parametrize("task", TASKS, ids=IDS)
@pytest.mark.parametrize("n", [3, 50, 400])
def test_mapped_marginals_fill_equal_probability_strata(task, n):
    source = LatinHypercubeSource(task, seed=1, dtype=torch.float64)
    td = source.transitions(source.points(n))
    levels = torch.arange(n + 1, dtype=torch.float64) / n
    low, high = task.state_box(torch.float64)
    for i in range(task.state_dim):
        bounds = low[i] + levels * (high[i] - low[i])
        assert _is_permutation(_strata(td["state"][:, i], bounds), n), task.state_names[i]
    _assert_action_phi_noise_stratified(td, task)


def _assert_action_phi_noise_stratified(td: TensorDictBase, task) -> None:
    """Each of the action, φ and control-noise marginals puts one of the n points a stratum."""
    n = td.shape[0]
    levels = torch.arange(n + 1, dtype=torch.float64) / n
    phi = task.default_uncertainty()
    for name in task.physics_parameters:
        bounds = phi[name].distribution.icdf(levels)
        assert _is_permutation(_strata(td["params", name], bounds), n), name
    if task.discrete:
        choices = td["action"].argmax(-1)
        assert td["action"].sum(-1).eq(1).all()
        # each choice is an interval of 1/k of the action's column: n / k strata, give or take
        # the two it shares with its neighbours
        k = td["action"].shape[-1]
        counts = torch.bincount(choices, minlength=k)
        assert ((counts >= n // k - 1) & (counts <= -(-n // k) + 1)).all(), counts
        noise = td["control"][:, 0] - task.control(td["action"], torch.zeros(n, 1, dtype=td["control"].dtype))[:, 0]
    else:
        bounds = task.control_low[0] + levels * (task.control_high[0] - task.control_low[0])
        assert _is_permutation(_strata(td["action"][:, 0], bounds), n)
        noise = td["control"][:, 0] - td["action"][:, 0]
    bounds = phi[task.control_noise].distribution.icdf(levels)
    assert _is_permutation(_strata(noise, bounds), n), task.control_noise


@pytest.mark.parametrize("task", TASKS, ids=IDS)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_transitions_follow_the_exact_physics(task, dtype):
    source = LatinHypercubeSource(task, seed=0, dtype=dtype, chunk_size=128)
    td = source.sample(1000)
    assert td.batch_size == (1000,)
    for key in TRANSITION_KEYS:
        assert key in td.keys(True)
    assert sorted(td["params"].keys()) == sorted(task.physics_parameters)
    assert td["state"].shape == td["next", "state"].shape == (1000, task.state_dim)
    assert td["control"].shape == td["next", "reward"].shape == (1000, 1)
    assert td["next", "terminated"].dtype == torch.bool
    assert td["action"].dtype == (torch.int64 if task.discrete else dtype)
    assert td["action"].shape[1:] == task.action_spec().shape
    for key in ("state", "control", ("params", task.physics_parameters[0]), ("next", "state")):
        assert td[key].dtype == dtype
    next_state = task.step(td["state"], td["control"], td["params"])
    assert torch.equal(td["next", "state"], next_state)
    assert torch.equal(td["next", "reward"], task.reward(next_state, td["control"]))
    assert torch.equal(td["next", "terminated"], task.terminated(next_state))
    low, high = task.state_box(dtype)
    assert ((td["state"] >= low) & (td["state"] <= high)).all()


@pytest.mark.parametrize("cls", [LatinHypercubeSource, RandomRolloutSource])
def test_same_seed_reproduces_other_seed_differs(cls):
    first = cls(CartPole(), seed=3).sample(300)
    again = cls(CartPole(), seed=3)
    assert (again.sample(300) == first).all()
    assert not torch.equal(again.sample(300)["state"], first["state"])  # the stream goes on
    assert not torch.equal(cls(CartPole(), seed=4).sample(300)["state"], first["state"])


def test_unseeded_sources_record_their_seed():
    source = LatinHypercubeSource(Pendulum())
    td = source.sample(20)
    assert (LatinHypercubeSource(Pendulum(), seed=source.seed).sample(20) == td).all()


@pytest.mark.parametrize("task", TASKS, ids=IDS)
def test_random_rollouts_match_the_format(task):
    lhs = LatinHypercubeSource(task, seed=0).sample(50)
    rollouts = RandomRolloutSource(task, seed=0, num_envs=8).sample(50)
    assert rollouts.batch_size == (50,)
    assert _layout(rollouts) == _layout(lhs)
    next_state = task.step(rollouts["state"], rollouts["control"], rollouts["params"])
    assert torch.equal(rollouts["next", "state"], next_state)


def test_random_rollouts_are_episodes_that_restart():
    task, B = CartPole(), 16
    td = RandomRolloutSource(task, seed=0, num_envs=B).sample(B * 60).reshape(60, B)
    assert (td[0]["state"].abs() <= 0.05).all()  # p0
    done = td["next", "terminated"][:-1, :, 0]
    assert done.any() and not done.all()
    carried = td[1:]["state"] == td[:-1]["next", "state"]
    assert carried.all(-1)[~done].all()
    assert (td[1:][done]["state"].abs() <= 0.05).all()
    same_phi = td[1:]["params", "masscart"] == td[:-1]["params", "masscart"]
    assert same_phi[~done].all() and not same_phi[done].any()


def test_random_rollouts_restart_at_the_horizon():
    task, B = Pendulum(), 4
    td = RandomRolloutSource(task, seed=0, num_envs=B).sample(B * (task.horizon + 1))
    td = td.reshape(task.horizon + 1, B)
    g = td["params", "g"]
    assert (g[: task.horizon] == g[0]).all() and (g[task.horizon] != g[0]).all()


def test_save_load_round_trip(tmp_path):
    source = LatinHypercubeSource(CartPole(), seed=5)
    td = source.sample(777)
    path = save_dataset(td, tmp_path / "lhs", metadata=source.metadata())
    loaded = load_dataset(path)
    assert all(isinstance(v, MemoryMappedTensor) for v in loaded.values(True, True))
    assert _layout(loaded) == _layout(td) and (loaded == td).all()
    meta = read_metadata(path)
    assert (meta["n"], meta["task"], meta["seed"], meta["draw"], meta["format_version"]) == (
        777, "cartpole", 5, 0, FORMAT_VERSION)
    loaded["state"].zero_()  # copy-on-write: the dataset on disk is unchanged
    assert (load_dataset(path) == td).all()
    buffer = load_buffer(path, batch_size=32)
    assert len(buffer) == 777 and buffer.sample().batch_size == (32,)
    assert sorted(os.listdir(tmp_path)) == ["lhs"]


def test_make_buffer_in_memory_and_on_disk(tmp_path):
    in_memory = LatinHypercubeSource(Pendulum(), seed=0).make_buffer(100)
    on_disk = LatinHypercubeSource(Pendulum(), seed=0).make_buffer(100, tmp_path / "ds")
    assert len(in_memory) == len(on_disk) == 100
    assert (in_memory[:] == on_disk[:]).all()
    assert (load_dataset(tmp_path / "ds") == in_memory[:]).all()


def _fail_after_partial_write(monkeypatch):
    original = TensorDictBase.memmap

    def partial(self, prefix=None, *args, **kwargs):
        original(self.select("state", "action"), prefix, *args, **kwargs)
        raise KeyboardInterrupt("interrupted mid-write")

    monkeypatch.setattr(TensorDictBase, "memmap", partial)


def test_interrupted_save_leaves_nothing_loadable(tmp_path, monkeypatch):
    td = LatinHypercubeSource(CartPole(), seed=0).sample(64)
    _fail_after_partial_write(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        save_dataset(td, tmp_path / "ds")
    assert os.listdir(tmp_path) == []
    with pytest.raises(FileNotFoundError):
        load_dataset(tmp_path / "ds")


def test_interrupted_overwrite_keeps_the_old_dataset(tmp_path, monkeypatch):
    old = LatinHypercubeSource(CartPole(), seed=0).sample(64)
    save_dataset(old, tmp_path / "ds")
    def disk_full(*args):
        raise OSError("disk full")

    monkeypatch.setattr(storage, "_write_metadata", disk_full)
    with pytest.raises(OSError, match="disk full"):
        save_dataset(LatinHypercubeSource(CartPole(), seed=1).sample(64), tmp_path / "ds",
                     overwrite=True)
    assert os.listdir(tmp_path) == ["ds"]
    assert (load_dataset(tmp_path / "ds") == old).all()


def test_data_without_metadata_does_not_load(tmp_path):
    # what a killed save leaves behind: the data written, the completeness record not
    LatinHypercubeSource(CartPole(), seed=0).sample(64).memmap(tmp_path / "ds" / "data")
    with pytest.raises(DatasetError, match="did not complete"):
        load_dataset(tmp_path / "ds")


@pytest.mark.parametrize("damage", ["flip", "truncate", "metadata", "version", "entries"])
def test_corrupt_dataset_raises(tmp_path, damage):
    path = save_dataset(LatinHypercubeSource(CartPole(), seed=0).sample(64), tmp_path / "ds")
    data_file = path / "data" / "state.memmap"
    meta_file = path / "metadata.json"
    meta = json.loads(meta_file.read_text())
    if damage == "flip":
        raw = bytearray(data_file.read_bytes())
        raw[17] ^= 0xFF
        data_file.write_bytes(bytes(raw))
    elif damage == "truncate":
        data_file.write_bytes(data_file.read_bytes()[:100])
    elif damage == "metadata":
        meta_file.write_text('{"format": "torchrl_pro')
    elif damage == "version":
        meta_file.write_text(json.dumps({**meta, "format_version": FORMAT_VERSION + 1}))
    else:
        meta_file.write_text(json.dumps({**meta, "n": 65}))
    with pytest.raises(DatasetError):
        load_dataset(path)


def test_overwrite_rules(tmp_path):
    first = LatinHypercubeSource(Pendulum(), seed=0).sample(10)
    second = LatinHypercubeSource(Pendulum(), seed=1).sample(12)
    save_dataset(first, tmp_path / "ds")
    with pytest.raises(FileExistsError, match="overwrite"):
        save_dataset(second, tmp_path / "ds")
    save_dataset(second, tmp_path / "ds", overwrite=True)
    assert (load_dataset(tmp_path / "ds") == second).all()
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("keep me")
    with pytest.raises(FileExistsError, match="holds no dataset"):
        save_dataset(first, tmp_path / "other", overwrite=True)
    assert (tmp_path / "other" / "notes.txt").read_text() == "keep me"


def test_save_rejects_bad_datasets(tmp_path):
    td = LatinHypercubeSource(Pendulum(), seed=0).sample(10)
    with pytest.raises(ValueError, match="control"):
        save_dataset(td.exclude("control"), tmp_path / "a")
    with pytest.raises(ValueError, match="reserved"):
        save_dataset(td, tmp_path / "b", metadata={"n": 3})
    with pytest.raises(ValueError, match="batch size"):
        save_dataset(TensorDict(state=torch.zeros(2, 3, 2), batch_size=[2, 3]), tmp_path / "c")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("cls", [LatinHypercubeSource, RandomRolloutSource])
@pytest.mark.parametrize("n", [0, -3, 2.5, "10", True, None])
def test_bad_n_raises(cls, n):
    with pytest.raises(ValueError, match="n .*must be an int >= 1"):
        cls(CartPole(), seed=0).sample(n)


@pytest.mark.parametrize("cls", [LatinHypercubeSource, RandomRolloutSource])
def test_bad_arguments_raise(cls):
    task = CartPole()
    phi = task.default_uncertainty()
    lacking = Uncertainty(p for n, p in phi.parameters.items() if n != "masspole")
    with pytest.raises(ValueError, match="masspole"):
        cls(task, lacking)
    pendulum = Pendulum()
    no_noise = pendulum.default_uncertainty().parameters
    with pytest.raises(ValueError, match="noise_torque"):
        cls(pendulum, Uncertainty(p for n, p in no_noise.items() if n != "noise_torque"))
    with pytest.raises(TypeError, match="Task"):
        cls("cartpole")
    with pytest.raises(ValueError, match="dtype"):
        cls(task, dtype=torch.float16)
    with pytest.raises(ValueError, match="seed"):
        cls(task, seed=-1)


def test_bad_unit_cube_raises():
    source = LatinHypercubeSource(CartPole(), seed=0)
    with pytest.raises(ValueError, match=r"\[n, 10\]"):
        source.transitions(torch.rand(5, 9))


def test_command_line(tmp_path, capsys):
    out = tmp_path / "pendulum_lhs"
    assert main(["--task", "pendulum", "--n", "500", "--out", str(out), "--seed", "2"]) == 0
    printed = capsys.readouterr().out
    assert "500 transitions" in printed and "theta_dot" in printed and "terminated" in printed
    assert (load_dataset(out) == LatinHypercubeSource(Pendulum(), seed=2).sample(500)).all()
    with pytest.raises(SystemExit):
        main(["--task", "pendulum", "--n", "500", "--out", str(out)])
    assert main(["--task", "pendulum", "--n", "40", "--out", str(out), "--overwrite",
                 "--source", "random"]) == 0
    assert read_metadata(out)["source"] == "random_rollout"
    assert load_dataset(out).batch_size == (40,)


def test_a_dataset_of_another_task_is_refused(tmp_path):
    LatinHypercubeSource(CartPole(), seed=0).make_buffer(20, tmp_path / "lhs")
    assert len(load_buffer(tmp_path / "lhs", task="cartpole")) == 20
    with pytest.raises(DatasetError, match=r"lhs holds transitions of task 'cartpole', not of 'pendulum'"):
        load_buffer(tmp_path / "lhs", task="pendulum")


def test_a_disk_without_room_refuses_the_dataset_before_writing(tmp_path, monkeypatch):
    td = LatinHypercubeSource(CartPole(), seed=0).sample(1000)
    usage = storage.shutil.disk_usage(tmp_path)
    monkeypatch.setattr(storage.shutil, "disk_usage", lambda p: usage._replace(free=4096))
    with pytest.raises(
        OSError,
        match=(
            r"no space left on device for the dataset '.*data': "
            r"it needs [\d,]+ bytes, 4,096 are free"
        ),
    ):
        save_dataset(td, tmp_path / "data")
    assert list(tmp_path.iterdir()) == []  # nothing written, no temporary directory left


def test_a_failed_write_names_the_dataset_not_its_temporary_file(tmp_path, monkeypatch):
    td = LatinHypercubeSource(CartPole(), seed=0).sample(100)

    def full(self, *args, **kwargs):
        raise RuntimeError(
            "unable to write to file <.../.data.tmp-x/new/data/state.memmap>: "
            "No space left on device (28)"
        )

    monkeypatch.setattr(TensorDict, "memmap", full)
    with pytest.raises(OSError, match=rf"could not write the dataset '{tmp_path / 'data'}': .*No space left"):
        save_dataset(td, tmp_path / "data")
    assert list(tmp_path.iterdir()) == []


def test_the_checksum_covers_the_metadata(tmp_path):
    """Today the checksum covers the data alone: a metadata.json whose seed or N was edited loads."""
    LatinHypercubeSource(CartPole(), seed=0).make_buffer(20, tmp_path / "ds")
    meta_file = tmp_path / "ds" / "metadata.json"
    meta = json.loads(meta_file.read_text())
    meta_file.write_text(json.dumps({**meta, "seed": 7}))
    with pytest.raises(DatasetError, match="checksum of their data and metadata does not match"):
        load_dataset(tmp_path / "ds")


def test_a_dataset_of_other_settings_is_refused_naming_the_setting(tmp_path):
    LatinHypercubeSource(CartPole(), seed=7).make_buffer(37, tmp_path / "ds")
    assert len(load_dataset(tmp_path / "ds", expect={"n": 37, "seed": 7})) == 37
    with pytest.raises(DatasetError, match="holds a dataset with n=37, expected n=200"):
        load_dataset(tmp_path / "ds", expect={"n": 200, "seed": 0})


# -- the visited-state source ---------------------------------------------------------------


def _count_steps(task, monkeypatch) -> list[int]:
    """Records the rows of every call of ``task.step``: the real-simulator transitions."""
    rows, step = [], task.step
    monkeypatch.setattr(task, "step", lambda s, u, p: rows.append(s.shape[0]) or step(s, u, p))
    return rows


@pytest.mark.parametrize("name", VISITED_TASKS)
@pytest.mark.parametrize("keep", [True, False])
def test_visited_transitions_are_exact_steps_from_visited_states(name, keep, monkeypatch):
    task = make_task(name, **({"nthread": 1} if name == "inverted_pendulum" else {}))
    source = VisitedStateSource(task, seed=0, explore_steps=150, num_envs=8, keep_explore=keep)
    assert source.explore_rows == 152  # whole batches of 8
    steps = _count_steps(task, monkeypatch)
    td = source.sample(400)
    assert sum(steps) == source.real_transitions(400) == (400 if keep else 552)
    monkeypatch.undo()
    assert _layout(td) == _layout(LatinHypercubeSource(task, seed=0).sample(8))
    next_state = task.step(td["state"], td["control"], td["params"])
    assert torch.equal(td["next", "state"], next_state)
    assert torch.equal(td["next", "terminated"], task.terminated(next_state))
    if keep:  # the rollouts first, then the Latin-hypercube points at the states they visited
        rollouts, points = td[:152], td[152:]
        visited = rollouts["state"]
        match = (points["state"][:, None] == visited[None]).all(-1)
        assert match.any(-1).all()
        uses = match.float().argmax(-1).bincount(minlength=152)  # each state 248 / 152 times
        assert uses.min() >= 1 and uses.max() <= 2
        steps = rollouts.reshape(19, 8)  # 19 steps of 8 episodes, within every task's horizon
        ended = steps["next", "terminated"][:-1, :, 0]
        assert (steps[1:]["state"] == steps[:-1]["next", "state"]).all(-1)[~ended].all()


@pytest.mark.parametrize("task", TASKS, ids=IDS)
def test_visited_actions_phi_and_control_noise_are_a_latin_hypercube(task):
    source = VisitedStateSource(task, seed=3, explore_steps=64, num_envs=8, keep_explore=False,
                                dtype=torch.float64)
    _assert_action_phi_noise_stratified(source.sample(300), task)


def test_visited_rollouts_start_from_p0_and_restart_at_termination():
    task, B = CartPole(), 16
    td = VisitedStateSource(task, seed=0, explore_steps=B * 60, num_envs=B).sample(B * 70)
    rollouts = td[: B * 60].reshape(60, B)
    assert (rollouts[0]["state"].abs() <= 0.05).all()  # p0
    done = rollouts["next", "terminated"][:-1, :, 0]
    assert done.any() and not done.all()
    assert (rollouts[1:]["state"] == rollouts[:-1]["next", "state"]).all(-1)[~done].all()
    assert (rollouts[1:][done]["state"].abs() <= 0.05).all()
    same_phi = rollouts[1:]["params", "masscart"] == rollouts[:-1]["params", "masscart"]
    assert same_phi[~done].all() and not same_phi[done].any()


@pytest.mark.parametrize("kind", ["mlp", "history", "recurrent"])
def test_a_visited_policy_acts_as_it_does_on_the_exact_env(kind):
    """Without observation and control noise the rollouts' actions are the policy's own on
    the exact env (its memory carried as TorchRL carries it), given the same states and φ."""
    task, B, T = Pendulum(), 4, 12
    quiet = task.default_uncertainty().replace(
        noise_torque=Fixed(0.0), noise_theta=Fixed(0.0), noise_theta_dot=Fixed(0.0))
    policy, _ = make_actor_critic(task, policy=kind, hidden=(16,), deterministic=True)
    source = VisitedStateSource(task, quiet, seed=0, explore_policy=policy, explore_steps=B * T,
                                num_envs=B)
    rollouts = source.sample(B * T + 1)[: B * T].reshape(T, B)
    episodes = run_episodes(policy, task, quiet, episodes=B, horizon=T, params=rollouts[0]["params"],
                            initial_state=rollouts[0]["state"], record=("state", "action"))
    torch.testing.assert_close(episodes.trajectory["action"], rollouts["action"].transpose(0, 1))
    torch.testing.assert_close(episodes.states, rollouts["next", "state"].transpose(0, 1))


def test_visited_policy_noise_is_gaussian_and_clipped():
    task = Pendulum()
    quiet = task.default_uncertainty().replace(noise_theta=Fixed(0.0), noise_theta_dot=Fixed(0.0))
    policy, _ = make_actor_critic(task, hidden=(8,), deterministic=True)
    for std in (0.1, 3.0):
        source = VisitedStateSource(task, quiet, seed=0, explore_policy=policy, explore_std=std,
                                    explore_steps=2000, num_envs=8)
        rollouts = source.sample(2001)[:2000]
        with torch.no_grad():
            chosen = policy(TensorDict(observation=task.observe(rollouts["state"]), batch_size=[2000]))
        added = rollouts["action"] - chosen["action"]
        inside = rollouts["action"].abs() < task.control_high[0]
        assert (rollouts["action"].abs() <= task.control_high[0]).all()
        if std == 0.1:  # rarely clipped: the noise itself
            assert inside.float().mean() > 0.95
            assert abs(added[inside].mean()) < 0.01 and 0.09 < added[inside].std() < 0.11
        else:  # clipped to the bounds as often as N(0, 3²) leaves them
            assert 0.2 < (~inside).float().mean() < 0.8


def test_visited_same_seed_reproduces_and_records_its_settings(tmp_path):
    source = VisitedStateSource(Pendulum(), seed=2, explore_steps=64, num_envs=8)
    first = source.sample(100)
    assert (VisitedStateSource(Pendulum(), seed=2, explore_steps=64, num_envs=8).sample(100) == first).all()
    assert not torch.equal(source.sample(100)["state"], first["state"])
    source.make_buffer(100, tmp_path / "ds")
    meta = read_metadata(tmp_path / "ds")
    assert (meta["source"], meta["explore_policy"], meta["explore_steps"], meta["keep_explore"]) == (
        "visited", "random", 64, True)
    with pytest.raises(DatasetError, match="holds a dataset with explore_steps=64, expected explore_steps=128"):
        load_dataset(tmp_path / "ds", expect=VisitedStateSource(Pendulum(), explore_steps=128).settings())

