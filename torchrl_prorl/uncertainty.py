"""Φ, the uncertainty model: named parameters, each a distribution with a kind.

A parameter is *physical* (masses, lengths), *environmental* (gravity), *observation* noise (a
measurement model on what the policy sees) or *control* noise (a perturbation of the applied
control). Physical and environmental parameters are what the dynamics network learns to take as
input; the two noise kinds are known models applied around it (docs/concepts.rst, "Design
principles": "Known noise is not learned").
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import torch
from scipy import special
from tensordict import TensorDict

__all__ = [
    "Kind", "TruncatedNormal", "Uniform", "Fixed", "Parameter", "Uncertainty", "check_float_dtype"
]

# Keeps the inverse CDF of an untruncated normal finite at u = 0 or 1.
_EPS = 1e-12
# Below this interval width in stds the CDF levels of low and high are too close to resolve in
# float64; the density there is flat to 1e-12, so the truncated normal is the uniform on it.
_FLAT_WIDTH = 1e-6


class Kind(str, Enum):
    """What a parameter of Φ describes.

    ``PHYSICAL`` (M: masses, lengths) and ``ENVIRONMENTAL`` (E: gravity) parameters drive the
    dynamics and are inputs of the learned model; ``OBSERVATION`` noise is added to the
    measured state and ``CONTROL`` noise to the applied control, both known models that are
    never learned. A :class:`Parameter` accepts the kind or its string value.

    Examples:
        >>> Kind("physical") is Kind.PHYSICAL
        True
        >>> [k.value for k in Kind]
        ['physical', 'environmental', 'observation', 'control']
    """

    #: M: masses, lengths; an input of the dynamics.
    PHYSICAL = "physical"
    #: E: gravity; an input of the dynamics.
    ENVIRONMENTAL = "environmental"
    #: O: measurement noise added to the state the policy observes.
    OBSERVATION = "observation"
    #: C: noise added to the applied control.
    CONTROL = "control"


def _check_finite(name: str, what: str, value: float, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{what} of {name!r} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{what} of {name!r} must be finite, got {value}")
    return value


def _number(value: float) -> str:
    # 12 significant digits drop float noise (0.1 * 0.1 -> 0.01) and keep any digit a user typed
    return f"{value:.12g}"


def check_float_dtype(dtype: torch.dtype) -> None:
    """Raises a ``TypeError`` unless ``dtype`` is a floating-point dtype (parameters, states).

    Args:
        dtype: the dtype asked for.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.uncertainty import check_float_dtype
        >>> check_float_dtype(torch.float64)
        >>> check_float_dtype(torch.int64)
        Traceback (most recent call last):
        ...
        TypeError: dtype must be a floating-point torch dtype, got torch.int64
    """
    if not (isinstance(dtype, torch.dtype) and dtype.is_floating_point):
        raise TypeError(f"dtype must be a floating-point torch dtype, got {dtype}")


@dataclass(frozen=True)
class TruncatedNormal:
    """A normal distribution N(mean, std²) truncated to ``[low, high]``.

    ``low``/``high`` may be infinite (an untruncated normal); ``std = 0`` is a point mass at
    ``mean``. ``mean`` is the location of the untruncated normal: the parameter's nominal value.

    Args:
        mean: the location of the untruncated normal (the nominal value).
        std: its standard deviation, >= 0.
        low, high: the truncation interval, which must contain ``mean``.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.uncertainty import TruncatedNormal
        >>> mass = TruncatedNormal(1.0, 0.333, low=0.1, high=1.9)
        >>> x = mass.sample((1000,), torch.Generator().manual_seed(0), torch.float32, "cpu")
        >>> bool(((0.1 <= x) & (x <= 1.9)).all()), mass.nominal
        (True, 1.0)
        >>> mass.icdf(torch.tensor([0.5])).item()  # the median of a symmetric interval
        1.0
        >>> mass, TruncatedNormal(0.0, 0.1)  # an untruncated normal shows no bounds
        (TruncatedNormal(mean=1, std=0.333, low=0.1, high=1.9), TruncatedNormal(mean=0, std=0.1))
    """

    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf

    def validate(self, name: str) -> None:
        _check_finite(name, "mean", self.mean)
        _check_finite(name, "std", self.std)
        low = _check_finite(name, "low", self.low, allow_inf=True)
        high = _check_finite(name, "high", self.high, allow_inf=True)
        if self.std < 0:
            raise ValueError(f"std of {name!r} must be >= 0, got {self.std}")
        if not low < high:
            raise ValueError(f"interval of {name!r} must satisfy low < high, got [{low}, {high}]")
        if not low <= self.mean <= high:
            raise ValueError(
                f"mean of {name!r} must lie in its interval [{low}, {high}], got {self.mean}"
            )

    @property
    def nominal(self) -> float:
        return self.mean

    def __repr__(self) -> str:
        fields = [f"mean={_number(self.mean)}", f"std={_number(self.std)}"]
        fields += [f"{k}={_number(v)}" for k, v in (("low", self.low), ("high", self.high))
                   if not math.isinf(v)]
        return f"{type(self).__name__}({', '.join(fields)})"

    @cached_property
    def _cdf_bounds(self) -> tuple[float, float]:
        """Φ((low - mean) / std) and Φ((high - mean) / std) of the untruncated normal."""
        return (
            float(special.ndtr((self.low - self.mean) / self.std)),
            float(special.ndtr((self.high - self.mean) / self.std)),
        )

    def sample(self, shape, generator, dtype, device) -> torch.Tensor:
        """Draws a tensor of ``shape``; an untruncated normal skips the inverse CDF."""
        if self.std == 0:
            return torch.full(shape, self.mean, dtype=dtype, device=device)
        if math.isinf(self.low) and math.isinf(self.high):
            x = torch.randn(shape, generator=generator, dtype=dtype, device=device).mul_(self.std)
            return x.add_(self.mean) if self.mean else x  # noise: zero mean
        u = torch.rand(shape, generator=generator, dtype=torch.float64, device=device)
        return self.icdf(u).to(dtype)

    def icdf(self, u: torch.Tensor) -> torch.Tensor:
        if self.std == 0:
            return torch.full_like(u, self.mean)
        if (self.high - self.low) < _FLAT_WIDTH * self.std:
            return (self.low + u.double().clamp(0, 1) * (self.high - self.low)).to(u.dtype)
        a, b = self._cdf_bounds
        p = (a + u.double() * (b - a)).clamp(_EPS, 1 - _EPS)
        x = self.mean + self.std * torch.special.ndtri(p)
        return x.clamp(self.low, self.high).to(u.dtype)


@dataclass(frozen=True)
class Uniform:
    """The uniform distribution on ``[low, high]``; its nominal value is the midpoint.

    Args:
        low, high: the interval, ``low < high``.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.uncertainty import Uniform
        >>> u = Uniform(0.5, 1.5)
        >>> u.nominal, u.icdf(torch.tensor([0.0, 1.0])).tolist()
        (1.0, [0.5, 1.5])
        >>> u
        Uniform(low=0.5, high=1.5)
    """

    low: float
    high: float

    def validate(self, name: str) -> None:
        _check_finite(name, "low", self.low)
        _check_finite(name, "high", self.high)
        if not self.low < self.high:
            raise ValueError(
                f"interval of {name!r} must satisfy low < high, got [{self.low}, {self.high}]"
            )

    @property
    def nominal(self) -> float:
        return 0.5 * (self.low + self.high)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(low={_number(self.low)}, high={_number(self.high)})"

    @property
    def std(self) -> float:
        return (self.high - self.low) / math.sqrt(12.0)

    def sample(self, shape, generator, dtype, device) -> torch.Tensor:
        """Draws a tensor of ``shape``."""
        u = torch.rand(shape, generator=generator, dtype=torch.float64, device=device)
        return self.icdf(u).to(dtype)

    def icdf(self, u: torch.Tensor) -> torch.Tensor:
        return self.low + u.clamp(0, 1) * (self.high - self.low)


@dataclass(frozen=True)
class Fixed:
    """A parameter known exactly: a point mass at ``value``.

    Args:
        value: the parameter's value.

    Examples:
        >>> import torch
        >>> from torchrl_prorl.uncertainty import Fixed
        >>> Fixed(9.8).sample((3,), None, torch.float64, "cpu").tolist(), Fixed(9.8).std
        ([9.8, 9.8, 9.8], 0.0)
        >>> Fixed(0.1 + 0.2)
        Fixed(0.3)
    """

    value: float

    def validate(self, name: str) -> None:
        _check_finite(name, "value", self.value)

    @property
    def nominal(self) -> float:
        return self.value

    def __repr__(self) -> str:
        return f"{type(self).__name__}({_number(self.value)})"

    std = 0.0
    low = property(lambda self: self.value)
    high = property(lambda self: self.value)

    def sample(self, shape, generator, dtype, device) -> torch.Tensor:
        """A tensor of ``shape`` filled with the value."""
        return torch.full(shape, self.value, dtype=dtype, device=device)

    def icdf(self, u: torch.Tensor) -> torch.Tensor:
        return torch.full_like(u, self.value)


Distribution = TruncatedNormal | Uniform | Fixed


@dataclass(frozen=True)
class Parameter:
    """One named parameter of Φ: its distribution and its kind.

    Args:
        name: the parameter's name, the key of its values in a sample of Φ.
        distribution: a :class:`TruncatedNormal`, :class:`Uniform` or :class:`Fixed`, validated
            on construction.
        kind: a :class:`Kind` or its value (``"physical"``, ``"environmental"``,
            ``"observation"``, ``"control"``).

    Examples:
        >>> from torchrl_prorl.uncertainty import Kind, Parameter, TruncatedNormal
        >>> p = Parameter("masspole", TruncatedNormal(0.1, 0.0333, 0.01, 0.19), "physical")
        >>> p.kind is Kind.PHYSICAL, p.distribution.nominal
        (True, 0.1)
        >>> from torchrl_prorl.uncertainty import Uniform
        >>> Parameter("push", Uniform(-1.0, 1.0), Kind.CONTROL)
        Parameter('push', Uniform(low=-1, high=1), 'control')
    """

    name: str
    distribution: Distribution
    kind: Kind

    def __post_init__(self) -> None:
        if not isinstance(self.distribution, (TruncatedNormal, Uniform, Fixed)):
            raise TypeError(
                f"distribution of {self.name!r} must be TruncatedNormal, Uniform or Fixed, "
                f"got {type(self.distribution).__name__}"
            )
        object.__setattr__(self, "kind", Kind(self.kind))
        self.distribution.validate(self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {self.distribution!r}, {self.kind.value!r})"


class Uncertainty:
    """Φ: a joint distribution of independent, named parameters.

    Args:
        parameters: the parameters, in the order used for unit-cube coordinates.

    Examples:
        >>> import torch
        >>> from torchrl_prorl import Uncertainty
        >>> from torchrl_prorl.uncertainty import Parameter, TruncatedNormal
        >>> phi = Uncertainty([Parameter("g", TruncatedNormal(9.8, 0.03, 9.65, 9.95), "environmental")])
        >>> phi.sample((4,), generator=torch.Generator().manual_seed(0))["g"].shape
        torch.Size([4])
        >>> phi.nominal()["g"].item()
        9.8...
        >>> phi
        Uncertainty(
          g  environmental  TruncatedNormal(mean=9.8, std=0.03, low=9.65, high=9.95),
        )
    """

    def __init__(self, parameters: Iterable[Parameter]) -> None:
        self.parameters: dict[str, Parameter] = {}
        for p in parameters:
            if p.name in self.parameters:
                raise ValueError(f"parameter {p.name!r} is given twice")
            self.parameters[p.name] = p

    @property
    def names(self) -> list[str]:
        return list(self.parameters)

    def __len__(self) -> int:
        return len(self.parameters)

    def __contains__(self, name: object) -> bool:
        return name in self.parameters

    def __getitem__(self, name: str) -> Parameter:
        self._check_names([name])
        return self.parameters[name]

    def _check_names(self, names: Iterable[str]) -> None:
        for name in names:
            if name not in self.parameters:
                raise ValueError(f"unknown parameter {name!r}; Φ has {self.names}")

    def select(self, *kinds: Kind | str) -> Uncertainty:
        """The sub-model holding only the parameters of the given kinds, in the same order."""
        wanted = {Kind(k) for k in kinds}
        return Uncertainty(p for p in self.parameters.values() if p.kind in wanted)

    def replace(self, **distributions: Distribution) -> Uncertainty:
        """A copy with some parameters' distributions replaced (kinds kept)."""
        self._check_names(distributions)
        return Uncertainty(
            Parameter(n, distributions.get(n, p.distribution), p.kind)
            for n, p in self.parameters.items()
        )

    def uniform_support(self) -> Uncertainty:
        """A copy in which every physical and environmental parameter drawn from a truncated
        normal is uniform over its truncation interval instead, the others kept: what data
        that cover Φ's support evenly, its tails as densely as its centre, are drawn from.

        Raises:
            ValueError: for such a parameter whose interval is unbounded, naming it.

        Examples:
            >>> from torchrl_prorl.uncertainty import Parameter, TruncatedNormal, Uncertainty, noise
            >>> phi = Uncertainty([
            ...     Parameter("m", TruncatedNormal(1.0, 0.333, 0.1, 1.9), "physical"),
            ...     Parameter("sensor", noise(0.01), "observation"),
            ... ])
            >>> phi.uniform_support()
            Uncertainty(
              m       physical     Uniform(low=0.1, high=1.9),
              sensor  observation  TruncatedNormal(mean=0, std=0.01),
            )
        """
        dynamics, spread = (Kind.PHYSICAL, Kind.ENVIRONMENTAL), {}
        for name, p in self.parameters.items():
            d = p.distribution
            if p.kind not in dynamics or not isinstance(d, TruncatedNormal) or d.std == 0:
                continue
            if not (math.isfinite(d.low) and math.isfinite(d.high)):
                raise ValueError(
                    f"{name!r} is {d!r}, unbounded: it has no support to draw uniformly from"
                )
            spread[name] = Uniform(d.low, d.high)
        return self.replace(**spread)

    def fixed_at_nominal(self) -> Uncertainty:
        """Φ collapsed to its nominal values: the 'no uncertainty' model of a nominal baseline."""
        return Uncertainty(
            Parameter(n, Fixed(p.distribution.nominal), p.kind) for n, p in self.parameters.items()
        )

    def nominal(
        self, shape: Sequence[int] = (), dtype: torch.dtype = torch.float32, device=None
    ) -> TensorDict:
        """The nominal value of every parameter, expanded to ``shape``."""
        check_float_dtype(dtype)
        shape = torch.Size(shape)
        return TensorDict(
            {
                n: torch.full(shape, p.distribution.nominal, dtype=dtype, device=device)
                for n, p in self.parameters.items()
            },
            batch_size=shape,
            device=device,
        )

    def icdf(self, u: torch.Tensor) -> TensorDict:
        """Maps unit-cube points ``u`` of shape ``[*batch, len(self)]`` to parameter values.

        Column ``i`` of ``u`` is the probability level of parameter ``self.names[i]``.
        """
        if u.shape[-1:] != (len(self),):
            raise ValueError(
                f"u must have shape [*batch, {len(self)}] (one column per parameter), "
                f"got {tuple(u.shape)}"
            )
        return TensorDict(
            {n: p.distribution.icdf(u[..., i]) for i, (n, p) in enumerate(self.parameters.items())},
            batch_size=u.shape[:-1],
            device=u.device,
        )

    def sample(
        self,
        shape: Sequence[int] = (),
        generator: torch.Generator | None = None,
        dtype: torch.dtype = torch.float32,
        device=None,
    ) -> TensorDict:
        """Independent draws of every parameter, each a tensor of ``shape``."""
        check_float_dtype(dtype)
        shape = torch.Size(shape)
        device = device if device is not None else (generator.device if generator else None)
        return TensorDict(
            {
                n: p.distribution.sample(shape, generator, dtype, device)
                for n, p in self.parameters.items()
            },
            batch_size=shape,
            device=device,
        )

    def grid(
        self,
        x: str,
        y: str,
        n: int = 21,
        n_sigma: float = 3.0,
        dtype: torch.dtype = torch.float32,
    ) -> tuple[torch.Tensor, torch.Tensor, TensorDict]:
        """A grid over two parameters at nominal ± ``n_sigma`` std, the others nominal.

        The span of each axis is clipped to the parameter's interval. Returns the axis values of
        ``x`` and ``y`` and a TensorDict of shape ``[n, n]`` indexed ``[i_x, i_y]``.
        """
        self._check_names([x, y])
        check_float_dtype(dtype)
        if x == y:
            raise ValueError(f"grid needs two different parameters, got {x!r} twice")
        if n < 2:
            raise ValueError(f"n must be >= 2, got {n}")
        if not n_sigma > 0:
            raise ValueError(f"n_sigma must be > 0, got {n_sigma}")
        axes = []
        for name in (x, y):
            d = self.parameters[name].distribution
            if d.std == 0:
                raise ValueError(f"parameter {name!r} is fixed; a grid over it is a single point")
            lo = max(d.nominal - n_sigma * d.std, d.low)
            hi = min(d.nominal + n_sigma * d.std, d.high)
            axes.append(torch.linspace(lo, hi, n, dtype=dtype))
        td = self.nominal((n, n), dtype=dtype)
        gx, gy = torch.meshgrid(axes[0], axes[1], indexing="ij")
        td[x] = gx.contiguous()
        td[y] = gy.contiguous()
        return axes[0], axes[1], td

    def __eq__(self, other: object) -> bool:
        # by value, so that gymnasium can tell a recreated env's Φ from the one it was made with
        if not isinstance(other, Uncertainty):
            return NotImplemented
        return list(self.parameters.values()) == list(other.parameters.values())

    def __repr__(self) -> str:
        params = self.parameters.values()
        name_width = max((len(p.name) for p in params), default=0)
        kind_width = max((len(p.kind.value) for p in params), default=0)
        lines = [
            f"  {p.name:<{name_width}}  {p.kind.value:<{kind_width}}  {p.distribution!r},"
            for p in params
        ]
        return "\n".join([f"{type(self).__name__}(", *lines, ")"])


def noise(std: float) -> TruncatedNormal:
    """Zero-mean Gaussian noise; a std of 0 turns it off."""
    return TruncatedNormal(0.0, std)

