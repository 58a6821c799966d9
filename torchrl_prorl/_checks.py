"""The one rule for every count and rate a caller passes: of its type, finite, in range.

``NaN < 0`` is false, so a bare comparison lets NaN through; ``True`` is an ``int``, so a bare
``isinstance`` lets a flag through as a count. These checks refuse both, naming the argument,
the value and what is allowed. The ``*_arg`` functions are the same rules as ``argparse`` types,
for the benchmarks' command lines.
"""
from __future__ import annotations

import argparse
import math
import numbers
from collections.abc import Callable
from pathlib import Path


def check_count(value: object, name: str, minimum: int = 1) -> int:
    """``value`` as an int, if it is an integer (not a bool) of at least ``minimum``.

    Args:
        value: the count given.
        name: the argument's name, for the message.
        minimum: the smallest count allowed.

    Examples:
        >>> check_count(3, "episodes")
        3
        >>> check_count(True, "episodes")
        Traceback (most recent call last):
        ...
        ValueError: episodes must be an int >= 1, got True
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
    return int(value)


def check_real(
    value: object,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    open_low: bool = False,
    open_high: bool = False,
) -> float:
    """``value`` as a float, if it is a finite real number (not a bool) in the given range.

    Args:
        value: the number given.
        name: the argument's name, for the message.

    Keyword Args:
        low, high: the range's ends.
        open_low, open_high: whether the range excludes ``low`` / ``high``.

    Examples:
        >>> check_real(0.05, "drift_std", low=0.0)
        0.05
        >>> check_real(float("nan"), "drift_std", low=0.0)
        Traceback (most recent call last):
        ...
        ValueError: drift_std must be a finite number >= 0.0, got nan
        >>> check_real(1.0, "confidence", low=0.0, high=1.0, open_low=True, open_high=True)
        Traceback (most recent call last):
        ...
        ValueError: confidence must be a finite number in (0.0, 1.0), got 1.0
    """
    if math.isinf(low) and math.isinf(high):
        allowed = ""
    elif math.isinf(high):
        allowed = f" {'>' if open_low else '>='} {low}"
    elif math.isinf(low):
        allowed = f" {'<' if open_high else '<='} {high}"
    else:
        allowed = f" in {'(' if open_low else '['}{low}, {high}{')' if open_high else ']'}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number{allowed}, got {value!r}")
    number = float(value)
    inside = (
        math.isfinite(number)
        and (number > low if open_low else number >= low)
        and (number < high if open_high else number <= high)
    )
    if not inside:
        raise ValueError(f"{name} must be a finite number{allowed}, got {value!r}")
    return number


def count_arg(minimum: int = 1) -> Callable[[str], int]:
    """An ``argparse`` type: an int of at least ``minimum`` (the benchmarks' counts).

    Examples:
        >>> import argparse
        >>> parser = argparse.ArgumentParser()
        >>> _ = parser.add_argument("--rounds", type=count_arg(1))
        >>> parser.parse_args(["--rounds", "2"]).rounds
        2
    """

    def parse(text: str) -> int:
        try:
            return check_count(int(text), "the value", minimum)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"must be an int >= {minimum}, got {text!r}") from err

    return parse


def real_arg(*, low: float = 0.0, open_low: bool = False) -> Callable[[str], float]:
    """An ``argparse`` type: a finite float above ``low`` (or at least it), e.g. a duration.

    Examples:
        >>> import argparse
        >>> parser = argparse.ArgumentParser()
        >>> _ = parser.add_argument("--duration", type=real_arg(open_low=True))
        >>> parser.parse_args(["--duration", "0.5"]).duration
        0.5
    """

    def parse(text: str) -> float:
        try:
            return check_real(float(text), "the value", low=low, open_low=open_low)
        except ValueError as err:
            allowed = f"{'>' if open_low else '>='} {low}"
            raise argparse.ArgumentTypeError(f"must be a finite number {allowed}, got {text!r}") from err

    return parse


def out_path_arg(text: str) -> Path:
    """An ``argparse`` type: a file path whose directory exists (checked before anything runs).

    Examples:
        >>> out_path_arg("/no/such/dir/result.json")
        Traceback (most recent call last):
        ...
        argparse.ArgumentTypeError: the directory '/no/such/dir' of '/no/such/dir/result.json' does not exist
    """
    path = Path(text)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise argparse.ArgumentTypeError(f"the directory {str(parent)!r} of {text!r} does not exist")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory; give a file path")
    return path
