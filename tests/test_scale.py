"""ReliabilityTransform at the paper's scale: K = 10⁴ realizations without O(K²) memory."""
import pytest
import torch
from torchrl.envs import TransformedEnv

from torchrl_prorl import DynamicsModel, ReliabilityTransform, SurrogateEnv
from torchrl_prorl.tasks import CartPole, Pendulum

# One env's kernel matrix at K = 10⁴ has 10⁸ entries; a chunk holds 400 times fewer.
CHUNK = 2**18


@pytest.fixture(autouse=True)
def one_thread():
    # on cores shared with other processes, 2 intra-op threads run the kernel sums many times
    # slower than 1
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def bmm_sizes(monkeypatch) -> list[int]:
    """The number of elements of every ``torch.bmm`` result, the KDE's only K × K temporaries."""
    sizes = []
    bmm = torch.bmm

    def recording(*args, **kwargs):
        out = bmm(*args, **kwargs)
        sizes.append(out.numel())
        return out

    monkeypatch.setattr(torch, "bmm", recording)
    return sizes


def _surrogate(task, B: int, K: int) -> SurrogateEnv:
    # an untrained model: its predictions vary with φ like a trained one's, at the same cost
    torch.manual_seed(0)
    return SurrogateEnv(DynamicsModel(task), batch_size=(B,), num_realizations=K, seed=0)


def _stepped(env) -> torch.Tensor:
    td = env.reset()
    td["action"] = env.action_spec.rand()
    return env.step(td)


def test_ten_thousand_realizations_at_batch_64_in_bounded_chunks(bmm_sizes):
    B, K = 64, 10_000
    task = CartPole()
    transform = ReliabilityTransform(task.threshold, chunk_size=CHUNK, keep_realizations=True)
    td = _stepped(TransformedEnv(_surrogate(task, B, K), transform))

    # every kernel evaluation of the B upper triangles happened, in chunks of <= CHUNK
    assert bmm_sizes and max(bmm_sizes) <= CHUNK
    assert sum(bmm_sizes) >= B * K * (K + 1) // 2
    reward, state = td["next", "reward"], td["next", "state"]
    assert reward.shape == (B, 1) and bool(((0 <= reward) & (reward <= 1)).all())
    realized = td["next", "realizations", "state"]
    assert realized.shape == (B, K, task.state_dim)
    # the next state is one of the K realizations
    assert bool((realized == state.unsqueeze(-2)).all(-1).any(-1).all())


@pytest.mark.parametrize("task", [CartPole(), Pendulum()], ids=lambda t: t.name)
def test_small_chunks_choose_what_one_chunk_chooses(task, bmm_sizes):
    B, K, small = 8, 1500, 1000  # tiles of 31 × 31: ragged at K = 1500
    td = _stepped(_surrogate(task, B, K))
    outputs = {}
    for chunk_size in (small, 10**9):
        transform = ReliabilityTransform(task.threshold, chunk_size=chunk_size)
        bmm_sizes.clear()
        outputs[chunk_size] = transform.forward(td.clone())["next"]
        assert max(bmm_sizes) <= chunk_size
    assert len(bmm_sizes) == 1  # 10⁹ holds all B kernel matrices: the unchunked computation
    for key in ("state", "observation", "reward", "task_reward", "terminated", "done"):
        assert torch.equal(outputs[small][key], outputs[10**9][key]), key
