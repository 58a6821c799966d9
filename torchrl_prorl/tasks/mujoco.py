"""MuJoCo tasks: a :class:`~torchrl_prorl.tasks.base.Task` declared from a MuJoCo model.

A MuJoCo task is a declaration: a model (an MJCF file, or the model of a gymnasium v5 env), the
uncertain model fields (:class:`ModelParameter`), the data fields its observation needs beyond
``qpos``/``qvel``, and its observation, reward, termination and p0. The physics are MuJoCo's own,
batched over rows with one φ each by :class:`BatchPhysics` (``mujoco.batch.Batch``).

This module, and only the MuJoCo task modules, import ``mujoco``: it comes with the ``[mujoco]``
extra (``pip install "torchrl_prorl[mujoco]"``).
"""
from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torchrl.data import Bounded, TensorSpec

from torchrl_prorl.tasks.base import Params, Task, check_finite

try:
    import mujoco
    from mujoco.batch import Batch
except ImportError as error:  # pragma: no cover - exercised without the extra
    raise ImportError(
        "the MuJoCo tasks need the optional extra [mujoco] (gymnasium[mujoco], which brings "
        "mujoco): pip install 'torchrl_prorl[mujoco]'"
    ) from error

__all__ = ["BatchPhysics", "ModelParameter", "MujocoTask"]

logger = logging.getLogger(__name__)

#: The model fields a :class:`ModelParameter` can set, each with the values it allows.
FIELDS = {
    "body_mass": "> 0",
    "geom_friction": ">= 0",
    "dof_damping": ">= 0",
    "gravity": "> 0",
    "actuator_gear": "finite and != 0",
}
# the object each field's targets name, as mujoco.mjtObj
_TARGET_KIND = {
    "body_mass": "body",
    "geom_friction": "geom",
    "dof_damping": "joint",
    "actuator_gear": "actuator",
}


@dataclass(frozen=True)
class ModelParameter:
    """How one parameter of Φ sets a field of a MuJoCo model.

    The value is the field's new absolute value, written to every target:

    - ``"body_mass"``: the mass of each named body (kg); with ``scale_inertia`` its inertia is
      scaled by the same factor (the body's density changes, its shape does not), else it keeps
      the model's inertia (as RRLS does).
    - ``"geom_friction"``: the sliding friction of each named geom. MuJoCo combines two geoms'
      frictions by their maximum, so a floor friction acts only below the feet's.
    - ``"dof_damping"``: the damping of every dof of each named joint (N·s/m or N·m·s/rad).
    - ``"gravity"``: the magnitude of gravity (m/s²), along the model's own gravity direction.
    - ``"actuator_gear"``: the first gear coefficient of each named actuator.

    After writing, ``mj_setConst`` recomputes the constants derived from the model.

    Args:
        name: the parameter's name in Φ.
        field: one of :data:`FIELDS`.
        targets: the bodies, geoms, joints or actuators it sets (none for ``"gravity"``).
        scale_inertia: for ``"body_mass"``, whether the inertia follows the mass.

    Examples:
        >>> from torchrl_prorl.tasks.mujoco import ModelParameter
        >>> ModelParameter("polemass", "body_mass", ("pole",), scale_inertia=False).field
        'body_mass'
        >>> ModelParameter("g", "mass", ("pole",))  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: field of model parameter 'g' must be one of ['body_mass', ..., 'actuator_gear'], got 'mass'
    """

    name: str
    field: str
    targets: tuple[str, ...] = ()
    scale_inertia: bool = True

    def __post_init__(self) -> None:
        if self.field not in FIELDS:
            raise ValueError(
                f"field of model parameter {self.name!r} must be one of {list(FIELDS)}, "
                f"got {self.field!r}"
            )
        object.__setattr__(self, "targets", tuple(self.targets))
        if (self.field == "gravity") != (not self.targets):
            raise ValueError(
                f"model parameter {self.name!r}: {self.field} "
                + ("takes no targets" if self.field == "gravity" else "needs at least one target")
                + f", got {self.targets}"
            )

    def valid(self, value: torch.Tensor) -> torch.Tensor:
        """Whether each value is one the model can simulate (see :data:`FIELDS`)."""
        finite = value.isfinite()
        if self.field in ("body_mass", "gravity"):
            return finite & (value > 0)
        if self.field == "actuator_gear":
            return finite & (value != 0)
        return finite & (value >= 0)


def _ids(model: mujoco.MjModel, kind: str, names: Sequence[str], what: str) -> list[int]:
    obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
    count = {"body": model.nbody, "geom": model.ngeom, "joint": model.njnt, "actuator": model.nu}
    known = [mujoco.mj_id2name(model, obj, i) for i in range(count[kind])]
    ids = []
    for name in names:
        i = mujoco.mj_name2id(model, obj, name)
        if i < 0:
            raise ValueError(f"{what} names {kind} {name!r}, which the model lacks; its {kind}s: "
                             f"{[k for k in known if k]}")
        ids.append(i)
    return ids


class BatchPhysics:
    """MuJoCo's step on rows of (qpos, qvel, ctrl), each under its own model parameters.

    A non-persistent ``mujoco.batch.Batch`` of up to ``max_rows`` simulations on ``nthread``
    threads; larger inputs run in chunks, smaller ones on the first rows. Each call writes the
    rows' model fields, runs ``mj_setConst`` on the rows whose constants changed, sets the state
    (qpos, qvel, ctrl; time, applied forces and the solver's warm start zero, as after
    ``mj_resetData``), steps ``frame_skip`` times and reads the new qpos, qvel and the requested
    data fields. A row whose step raised a MuJoCo warning (a non-finite or huge qpos, qvel or
    qacc, after which MuJoCo resets it; a full contact or constraint buffer) or gave a non-finite
    value is reported as failed: its outputs are NaN, never its reset or last state.

    Args:
        model: the compiled model.
        parameters: the model parameters a call's ``values`` set.
        frame_skip: ``mj_step`` calls per step.
        data_fields: ``(field, index)`` pairs of MjData read after the step (e.g.
            ``("site_xpos", (0, 2))``), as gymnasium reads them after ``mj_step``.

    Keyword Args:
        nthread: threads of the batch (0: every CPU).
        max_rows: simulations in the batch.

    Examples:
        >>> import numpy as np, gymnasium as gym
        >>> from torchrl_prorl.tasks.mujoco import BatchPhysics, ModelParameter
        >>> model = gym.make("InvertedPendulum-v5").unwrapped.model
        >>> physics = BatchPhysics(model, [ModelParameter("m", "body_mass", ("pole",))], 2, ())
        >>> q, v, extra, ok = physics.step(np.zeros((3, 2)), np.zeros((3, 2)), np.ones((3, 1)),
        ...                                {"m": np.array([1.0, 5.0, 20.0])})
        >>> q.shape, ok.tolist(), bool(v[0, 0] > v[2, 0] > 0)  # a lighter pole: a faster cart
        ((3, 2), [True, True, True], True)
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        parameters: Sequence[ModelParameter],
        frame_skip: int,
        data_fields: Sequence[tuple[str, tuple[int, ...]]],
        *,
        nthread: int = 0,
        max_rows: int = 4096,
    ) -> None:
        if not isinstance(frame_skip, int) or frame_skip < 1:
            raise ValueError(f"frame_skip must be an int >= 1, got {frame_skip!r}")
        if not isinstance(max_rows, int) or max_rows < 1:
            raise ValueError(f"max_rows must be an int >= 1, got {max_rows!r}")
        self.model = model
        self.parameters = tuple(parameters)
        self.frame_skip = frame_skip
        self.data_fields = tuple((f, tuple(i)) for f, i in data_fields)
        self.nthread = nthread
        self.max_rows = max_rows
        self._targets = {}
        for p in self.parameters:
            if p.field == "gravity":
                g = np.asarray(model.opt.gravity, dtype=np.float64)
                if not np.linalg.norm(g) > 0:
                    raise ValueError(f"model parameter {p.name!r} sets gravity's magnitude, but "
                                     "the model's gravity is zero (no direction to scale)")
                self._targets[p.name] = g / np.linalg.norm(g)
            else:
                ids = _ids(model, _TARGET_KIND[p.field], p.targets, f"model parameter {p.name!r}")
                if p.field == "dof_damping":
                    ids = [d for j in ids for d in range(model.jnt_dofadr[j],
                           model.jnt_dofadr[j] + _dof_count(model.jnt_type[j]))]
                self._targets[p.name] = np.asarray(ids)
        self._batch: Batch | None = None

    def __getstate__(self) -> dict:
        # a copy or pickle (gymnasium's wrappers deep-copy their arguments) builds its own
        # batch on its first step: mujoco's Batch and its live views do not copy
        state = {k: v for k, v in self.__dict__.items()
                 if k not in ("_fields", "_state", "_outputs")}
        state["_batch"] = None
        return state

    def _ensure(self, n: int) -> Batch:
        size = min(max(n, self._batch.nsim if self._batch else 0), self.max_rows)
        if self._batch is None or self._batch.nsim < size:
            b = Batch(self.model, size, nthread=self.nthread, persistent=False)
            fields = {p.field for p in self.parameters}
            self._fields = {
                "body_mass": b.expand("body_mass") if "body_mass" in fields else None,
                "body_inertia": b.expand("body_inertia") if "body_mass" in fields else None,
                "geom_friction": b.expand("geom_friction") if "geom_friction" in fields else None,
                "dof_damping": b.expand("dof_damping") if "dof_damping" in fields else None,
                "gravity": b.expand("opt.gravity") if "gravity" in fields else None,
                "actuator_gear": b.expand("actuator_gear") if "actuator_gear" in fields else None,
            }
            self._state = {k: b.bind(k) for k in ("qpos", "qvel", "ctrl", "qacc_warmstart",
                                                    "qfrc_applied", "xfrc_applied", "time")}
            self._outputs = {f: b.bind(f) for f, _ in self.data_fields}
            self._batch = b
        return self._batch

    def step(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        ctrl: np.ndarray,
        values: Mapping[str, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step of ``frame_skip`` substeps from each row.

        Args:
            qpos, qvel, ctrl: ``[n, nq]``, ``[n, nv]``, ``[n, nu]`` float64.
            values: each parameter's value per row, ``[n]`` float64.

        Returns:
            The next qpos, qvel, the data fields ``[n, len(data_fields)]`` and whether each row
            succeeded ``[n]`` bool (the outputs of a failed row are NaN).
        """
        n = qpos.shape[0]
        out = [np.empty((n, self.model.nq)), np.empty((n, self.model.nv)),
               np.empty((n, len(self.data_fields))), np.empty(n, dtype=bool)]
        for start in range(0, n, self.max_rows):
            rows = slice(start, min(start + self.max_rows, n))
            chunk = self._step_chunk(qpos[rows], qvel[rows], ctrl[rows],
                                     {k: v[rows] for k, v in values.items()})
            for o, c in zip(out, chunk):
                o[rows] = c
        return tuple(out)

    def _write_parameters(self, n: int, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """Writes the rows' model fields; returns the rows whose mj_setConst inputs changed."""
        f, m = self._fields, self.model
        changed = np.zeros(n, dtype=bool)
        for p in self.parameters:
            v, ids = values[p.name], self._targets[p.name]
            if p.field == "body_mass":
                new = v[:, None].repeat(len(ids), 1)
                changed |= (f["body_mass"][:n, ids] != new).any(1)
                f["body_mass"][:n, ids] = new
                if p.scale_inertia:
                    ratio = new / m.body_mass[ids]
                    f["body_inertia"][:n, ids] = m.body_inertia[ids] * ratio[..., None]
            elif p.field == "geom_friction":
                f["geom_friction"][:n, ids, 0] = v[:, None]
            elif p.field == "dof_damping":
                f["dof_damping"][:n, ids] = v[:, None]
            elif p.field == "gravity":
                new = v[:, None] * ids
                changed |= (f["gravity"][:n] != new).any(1)
                f["gravity"][:n] = new
            else:
                changed |= (f["actuator_gear"][:n, ids, 0] != v[:, None]).any(1)
                f["actuator_gear"][:n, ids, 0] = v[:, None]
        return changed

    def _step_chunk(self, qpos, qvel, ctrl, values):
        n = qpos.shape[0]
        b = self._ensure(n)
        ids = np.arange(n) if n < b.nsim else None
        changed = self._write_parameters(n, values)
        if changed.any():
            b.set_const(np.flatnonzero(changed))
        s = self._state
        s["qpos"][:n], s["qvel"][:n], s["ctrl"][:n] = qpos, qvel, ctrl
        for k in ("qacc_warmstart", "qfrc_applied", "xfrc_applied", "time"):
            s[k][:n] = 0
        b.warning[:n] = 0
        b.step(ids, nstep=self.frame_skip)
        next_qpos, next_qvel = s["qpos"][:n].copy(), s["qvel"][:n].copy()
        extra = np.stack([self._outputs[f][(slice(0, n), *i)] for f, i in self.data_fields], -1) \
            if self.data_fields else np.empty((n, 0))
        ok = (b.warning[:n, :, 1] == 0).all(1)
        for values in (next_qpos, next_qvel, extra):
            ok &= np.isfinite(values).all(1)
        if not ok.all():
            bad = np.flatnonzero(~ok)
            warned = np.flatnonzero(b.warning[bad, :, 1].sum(0))
            logger.debug("%d of %d rows diverged (first %d; warnings %s)", bad.size, n, bad[0],
                         [mujoco.mjtWarning(w).name for w in warned])
            next_qpos[bad] = next_qvel[bad] = np.nan
            extra[bad] = np.nan
        return next_qpos, next_qvel, extra, ok


def _dof_count(joint_type: int) -> int:
    return {0: 6, 1: 3, 2: 1, 3: 1}[int(joint_type)]  # free, ball, slide, hinge


class MujocoTask(Task):
    """A task whose exact physics is a MuJoCo model stepped by :class:`BatchPhysics`.

    A subclass declares:

    - ``gym_id`` (the gymnasium v5 env whose model, ``frame_skip``, observation, reward and
      termination it reproduces) or ``xml_file`` (an MJCF path) with ``frame_skip``;
    - ``model_parameters``: the :class:`ModelParameter` of each physics parameter of Φ;
    - ``data_fields``: ``(name, field, index)`` of the MjData values, read after the step, that
      its observation, reward or termination need beyond qpos and qvel;
    - ``velocity_fields``: ``(name, qpos index)`` of the values ``(qpos_after[i] -
      qpos_before[i]) / dt`` over the step (gymnasium's forward velocity, which its reward
      reads and which is not a function of the state reached alone);
    - ``invariant_qpos``: the qpos coordinates the physics are invariant to (a free root's x
      position over an infinite floor), left out of the state;
    - :meth:`default_uncertainty`, :meth:`observe_clean`, :meth:`reward`,
      :meth:`terminated_clean`, :meth:`initial_state`, the LHS box and the threshold.

    **The state** is ``(qpos, qvel, *data_fields, *velocity_fields)``, qpos without its
    ``invariant_qpos``: what gymnasium's observation, reward and termination read after
    ``mj_step`` (MuJoCo's derived fields there, such as ``site_xpos`` or ``qfrc_constraint``,
    describe the state before the last substep, so they are kept, not recomputed; a velocity
    field is the displacement of the step just taken). Each step starts the invariant
    coordinates at 0, so a velocity field of one of them is its qpos after the step over
    ``dt``. The next state depends on qpos and qvel only: each step starts with time,
    applied forces and the solver's warm start at zero (as after ``mj_resetData``); for models
    without active constraints the warm start changes nothing, and with contacts the step
    differs from gymnasium's warm-started one at float precision (measured on the locomotion
    tasks: :mod:`torchrl_prorl.tasks.mujoco_locomotion`). The model has no activations
    (``na == 0``).

    **The control** is the actuators' ``ctrl`` ``[*batch, nu]`` (:attr:`control_dim`): the
    action plus the control noise (an independent draw for each actuator), clipped to each
    actuator's ``ctrlrange`` by MuJoCo (the reward's control cost, as gymnasium's, reads it
    before the clip).

    A row whose step fails (a MuJoCo warning or a non-finite value, :class:`BatchPhysics`) has a
    NaN next state from :meth:`step`; :meth:`terminated` is True for it, and :meth:`transition`
    (which the exact env uses) gives it back as its input state with the row flagged invalid.

    Keyword Args:
        nthread: threads of MuJoCo's batch (0: every CPU).
        max_rows: simulations of the batch; larger batches run in chunks.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.tasks.mujoco import MujocoTask
        >>> from torchrl_prorl.tasks.mujoco_pendulums import InvertedDoublePendulum
        >>> task = InvertedDoublePendulum(nthread=1)
        >>> isinstance(task, MujocoTask), task.control_dim, task.physics_parameters
        (True, 1, ('pole_mass', 'pole2_mass', 'hinge_damping', 'gravity'))
        >>> s = task.initial_state((4,), generator=torch.Generator().manual_seed(0))
        >>> phi = task.default_uncertainty().nominal((4,))
        >>> nxt, ok = task.transition(s, torch.zeros(4, 1), phi)
        >>> nxt.shape, ok.all().item()
        (torch.Size([4, 9]), True)
    """

    xml_file: str | None = None
    frame_skip: int
    model_parameters: tuple[ModelParameter, ...]
    data_fields: tuple[tuple[str, str, tuple[int, ...]], ...] = ()
    velocity_fields: tuple[tuple[str, int], ...] = ()
    invariant_qpos: tuple[int, ...] = ()
    discrete = False
    can_diverge = True

    def __init__(self, *, nthread: int = 0, max_rows: int = 4096) -> None:
        self.physics = BatchPhysics(
            self.model,
            self.model_parameters,
            self.frame_skip,
            [(field, index) for _, field, index in self.data_fields],
            nthread=nthread,
            max_rows=max_rows,
        )
        self.control_dim = self.model.nu
        self._qpos = np.setdiff1d(np.arange(self.model.nq), self.invariant_qpos)
        self.control_low = tuple(float(x) for x in self.model.actuator_ctrlrange[:, 0])
        self.control_high = tuple(float(x) for x in self.model.actuator_ctrlrange[:, 1])

    @cached_property
    def model(self) -> mujoco.MjModel:
        """The nominal model (a copy: the task's own)."""
        if self.xml_file is not None:
            return mujoco.MjModel.from_xml_path(self.xml_file)
        env = gym.make(self.gym_id).unwrapped
        if env.frame_skip != self.frame_skip:
            raise ValueError(f"{type(self).__name__}.frame_skip is {self.frame_skip}, but "
                             f"{self.gym_id} steps {env.frame_skip} times")
        model = env.model
        env.close()
        return model

    @property
    def dt(self) -> float:
        """The duration of one step (``frame_skip`` substeps), gymnasium's ``env.dt``."""
        return self.model.opt.timestep * self.frame_skip

    @property
    def physics_parameters(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.model_parameters)

    @property
    def nq(self) -> int:
        """The qpos coordinates the state holds (the model's, less :attr:`invariant_qpos`)."""
        return len(self._qpos)

    def joint_state_names(self) -> tuple[str, ...]:
        """The names of the state's ``qpos`` and ``qvel`` coordinates, from the model's joint
        names (1-dof joints)."""
        joints = [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j)
                  for j in range(self.model.njnt)]
        if self.model.nq != self.model.nv or len(joints) != self.model.nq:
            raise NotImplementedError("only models of 1-dof joints name their state coordinates")
        return (*(joints[i] for i in self._qpos), *(f"{j}_vel" for j in joints))

    def nominal_value(self, name: str) -> float:
        """The model's own value of the parameter ``name`` (the first target's)."""
        p = next(p for p in self.model_parameters if p.name == name)
        ids = self.physics._targets[name]
        m = self.model
        if p.field == "gravity":
            return float(np.linalg.norm(m.opt.gravity))
        return float({"body_mass": m.body_mass, "geom_friction": m.geom_friction[:, 0],
                      "dof_damping": m.dof_damping,
                      "actuator_gear": m.actuator_gear[:, 0]}[p.field][ids[0]])

    def action_spec(self, shape: Sequence[int] = ()) -> TensorSpec:
        # gymnasium's MuJoCo action space is float32 over the actuators' ctrlrange
        low = torch.tensor(self.control_low, dtype=torch.float32)
        high = torch.tensor(self.control_high, dtype=torch.float32)
        return Bounded(low.expand(*shape, -1), high.expand(*shape, -1), dtype=torch.float32)

    def control(self, action: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        self.check_action(action)
        return self.add_noise(action.to(noise.dtype), noise)

    def check_params(self, params: Params, what: str = "params") -> None:
        super().check_params(params, what)
        for p in self.model_parameters:
            value = params[p.name]
            ok = p.valid(value)
            if not bool(ok.all()):
                raise ValueError(
                    f"{what} {p.name!r} of {self.name} sets {p.field} {p.targets or ''}, which "
                    f"must be {FIELDS[p.field]}; got {value[~ok].flatten()[:4].tolist()}"
                )

    def check_uncertainty(self, uncertainty) -> None:
        super().check_uncertainty(uncertainty)
        for p in self.model_parameters:
            d = uncertainty[p.name].distribution
            ends = torch.tensor([float(d.low), float(d.high)], dtype=torch.float64)
            if not bool(p.valid(ends).all()):
                raise ValueError(
                    f"parameter {p.name!r} of {self.name} sets {p.field}, which must be "
                    f"{FIELDS[p.field]}; its distribution {d} reaches [{d.low}, {d.high}]"
                )

    def transition(
        self, state: torch.Tensor, control: torch.Tensor, params: Params
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The next state and whether each row's step succeeded, ``[*batch, 1]`` bool; a failed
        row's next state is its input ``state`` (flagged, never a NaN passed on)."""
        next_state = self.step(state, control, params)
        ok = next_state.isfinite().all(-1, keepdim=True)
        return torch.where(ok, next_state, state), ok

    def step(self, state: torch.Tensor, control: torch.Tensor, params: Params) -> torch.Tensor:
        self.check_state(state)
        self.check_control(control)
        check_finite(state, f"state of {self.name}")
        batch = torch.broadcast_shapes(state.shape[:-1], control.shape[:-1],
                                       *(params[n].shape for n in self.physics_parameters))
        nq, nv = self.nq, self.model.nv
        flat = state.expand(*batch, -1).reshape(-1, self.state_dim).detach().cpu().double().numpy()
        u = control.expand(*batch, -1).reshape(-1, self.control_dim).detach().cpu().double()
        values = {n: params[n].expand(batch).reshape(-1).detach().cpu().double().numpy()
                  for n in self.physics_parameters}
        self.check_params({n: torch.from_numpy(v) for n, v in values.items()})
        qpos = np.zeros((flat.shape[0], self.model.nq))  # the invariant coordinates at 0
        qpos[:, self._qpos] = flat[:, :nq]
        next_qpos, qvel, extra, _ = self.physics.step(
            qpos, np.ascontiguousarray(flat[:, nq : nq + nv]), u.numpy(), values
        )
        # gymnasium's (x_after - x_before) / dt, in its arithmetic
        velocity = [(next_qpos[:, i] - qpos[:, i])[:, None] / self.dt
                    for _, i in self.velocity_fields]
        out = np.concatenate([next_qpos[:, self._qpos], qvel, extra, *velocity], 1)
        out = torch.from_numpy(out)
        return out.to(device=state.device, dtype=state.dtype).reshape(*batch, self.state_dim)

    def terminated(self, state: torch.Tensor) -> torch.Tensor:
        self.check_state(state)
        return self.terminated_clean(state) | ~state.isfinite().all(-1, keepdim=True)

    def terminated_clean(self, state: torch.Tensor) -> torch.Tensor:
        """gymnasium's termination of a finite ``state``, ``[*batch, 1]`` bool."""
        raise self._lacks("terminated_clean", "termination")

    # -- evaluation and the gymnasium bridge -------------------------------------------------

    def success(self, states: torch.Tensor, rewards: torch.Tensor) -> torch.Tensor:
        """gymnasium's success: no termination in the episode (1,000 steps at the default
        horizon)."""
        return ~self.terminated(states)[..., 0].any(-1)

    def action_for(self, control: torch.Tensor) -> torch.Tensor:
        low = torch.tensor(self.control_low, dtype=control.dtype, device=control.device)
        high = torch.tensor(self.control_high, dtype=control.dtype, device=control.device)
        return torch.minimum(torch.maximum(control, low), high)

    def apply_gym_physics(self, env: Any, params: Mapping[str, float]) -> None:
        """Writes ``params`` into the model of gymnasium's unwrapped MuJoCo ``env`` as
        :class:`BatchPhysics` writes a row (inertia scaled where declared), then
        ``mj_setConst``."""
        m, nominal = env.model, self.model
        for p in self.model_parameters:
            value, ids = float(params[p.name]), self.physics._targets[p.name]
            if p.field == "body_mass":
                m.body_mass[ids] = value
                if p.scale_inertia:
                    ratio = value / nominal.body_mass[ids]
                    m.body_inertia[ids] = nominal.body_inertia[ids] * ratio[:, None]
            elif p.field == "geom_friction":
                m.geom_friction[ids, 0] = value
            elif p.field == "dof_damping":
                m.dof_damping[ids] = value
            elif p.field == "gravity":
                m.opt.gravity[:] = value * ids
            else:
                m.actuator_gear[ids, 0] = value
        mujoco.mj_setConst(m, env.data)

    def gym_state(self, env: Any, info: Mapping[str, Any] | None = None) -> np.ndarray:
        """The task state of gymnasium's unwrapped MuJoCo ``env`` after a step (whose ``info``
        gives the :attr:`velocity_fields`, under their names, as gymnasium's locomotion envs
        report ``"x_velocity"``) or after a reset (``info`` ``None``: no step taken, velocity
        0, as in :meth:`initial_state`)."""
        d = env.data
        extra = [np.asarray(getattr(d, field))[index] for _, field, index in self.data_fields]
        if info is None:
            velocity = [0.0] * len(self.velocity_fields)
        else:
            missing = [n for n, _ in self.velocity_fields if n not in info]
            if missing:
                raise KeyError(f"the step info of {self.gym_id} lacks {missing}, which the "
                               f"state of {self.name} keeps; it holds {sorted(info)}")
            velocity = [info[n] for n, _ in self.velocity_fields]
        return np.concatenate([d.qpos[self._qpos], d.qvel, np.asarray(extra, dtype=np.float64),
                               np.asarray(velocity, dtype=np.float64)])

    def set_gym_state(self, env: Any, state: np.ndarray) -> None:
        """Sets gymnasium's unwrapped ``env`` to ``state`` (qpos, its invariant coordinates at
        0 as in :meth:`step`, and qvel; ``mj_resetData`` first, so the warm start and applied
        forces are zero as in :class:`BatchPhysics`)."""
        nq, nv = self.nq, self.model.nv
        qpos = np.zeros(self.model.nq)
        qpos[self._qpos] = state[:nq]
        mujoco.mj_resetData(env.model, env.data)
        env.set_state(qpos, np.asarray(state[nq : nq + nv]))

    def gym_action(self, env: Any, control: Any) -> np.ndarray:
        return np.asarray(control, dtype=np.float64).reshape(self.control_dim)

    def gym_action_space(self) -> gym.Space:
        return gym.spaces.Box(np.array(self.control_low, dtype=np.float32),
                              np.array(self.control_high, dtype=np.float32), dtype=np.float32)

    def action_from_gym(self, action: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(action, dtype=np.float64)).reshape(-1)
