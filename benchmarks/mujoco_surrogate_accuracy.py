"""A first one-step surrogate on InvertedPendulum-v5: 20,000 LHS transitions from the task's
box, the default DynamicsModel, 30 epochs; the held-out error (RMSE over the std of each
coordinate's one-step change) on a fresh LHS sample of the box and on the states a crude PD
balance visits under φ from Φ. Run: ``python benchmarks/mujoco_surrogate_accuracy.py``."""
import time

import torch
from torchrl.envs.utils import step_mdp
from torchrl.data import ReplayBuffer, LazyTensorStorage
from torchrl_prorl.data import LatinHypercubeSource
from torchrl_prorl.models import DynamicsModel
from torchrl_prorl.tasks import make_task
from torchrl_prorl.envs import ProbabilisticEnv
torch.manual_seed(0)
task = make_task("inverted_pendulum", nthread=1)
td = LatinHypercubeSource(task, seed=0).sample(20000)
rb = ReplayBuffer(storage=LazyTensorStorage(20000)); rb.extend(td)
model = DynamicsModel(task)
t0 = time.time()
report = model.fit(rb, epochs=30, batch_size=256, progress=False)
t_fit = time.time() - t0
print("fit s", round(t_fit, 1), report)
def nrmse(s, u, phi, nxt):
    with torch.no_grad(): pred = model(s, u, phi)
    d = nxt - s; err = pred - nxt
    return (err.pow(2).mean(0).sqrt() / d.std(0)).tolist()
test = LatinHypercubeSource(task, seed=1).sample(5000)
print("box", nrmse(test["state"], test["control"], test["params"], test["next", "state"]))
# states a PD balance visits (it holds the pole for a while, then loses it), φ from Φ
env = ProbabilisticEnv(task, batch_size=(256,), seed=0)
obs = env.reset(); S, U, P, N = [], [], [], []
for t in range(100):
    o = obs["observation"]
    a = (3.0 * o[:, 1:2] + 0.5 * o[:, 3:4] + 0.3 * o[:, 2:3]).clamp(-3, 3)
    obs["action"] = a
    out = env.step(obs)
    alive = ~out["next", "terminated"][:, 0]
    S.append(obs["state"][alive]); U.append(a[alive]); N.append(out["next", "state"][alive])
    P.append(obs["params"][alive])
    obs = step_mdp(out)
    if not alive.any(): break
S, U, N = torch.cat(S), torch.cat(U), torch.cat(N); P = torch.cat(P)
print("policy states", S.shape[0], nrmse(S, U, P, N))
