"""One-line errors for arguments of the wrong type passed to the compiled core.

pybind11 answers an argument it cannot convert with a TypeError that lists every overload's
signature. :func:`friendly` wraps a ``_core`` function so that such a call instead raises a
one-line ``TypeError`` (or ``ValueError`` for a number that does not fit a double) naming the
argument and the value it got.
"""

from __future__ import annotations

import functools
import inspect
import numbers
import re
from typing import Any, Callable

_SIGNATURE = re.compile(r"^\w+\((.*)\) ->", re.M)


def _parameters(fn: Callable[..., Any]) -> list[tuple[str, str]]:
    """(name, annotation) of the first overload in the pybind11 docstring."""
    match = _SIGNATURE.search(fn.__doc__ or "")
    if not match:
        return []
    out = []
    depth, current = 0, ""
    for ch in match.group(1) + ",":
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "," and depth == 0:
            name, _, annotation = current.strip().partition(":")
            out.append((name.strip(), annotation.split("=")[0].strip()))
            current = ""
        else:
            current += ch
    return out


def _problem(name: str, annotation: str, value: Any) -> Exception | None:
    if "SupportsFloat" in annotation or annotation in ("float", "int", "typing.SupportsInt"):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
        try:
            float(value)
        except OverflowError:
            return ValueError(f"{name} = {value!r} does not fit a double")
        return None
    if annotation.startswith("uavtrack._core."):
        cls = annotation.rsplit(".", 1)[1]
        if type(value).__name__ != cls:
            return TypeError(f"{name} must be a uavtrack.{cls}, got {type(value).__name__} {value!r}")
    if annotation == "str" and not isinstance(value, str):
        return TypeError(f"{name} must be a str, got {type(value).__name__} {value!r}")
    return None


def friendly(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` with pybind11's "incompatible function arguments" turned into one line."""
    params = _parameters(fn)
    numeric = [i for i, (_, a) in enumerate(params) if "SupportsFloat" in a]

    @functools.wraps(fn)
    def call(*args: Any, **kwargs: Any) -> Any:
        # pybind11 converts True to 1.0: a bool where a number is wanted is refused here.
        for i in numeric:
            name = params[i][0]
            value = args[i] if i < len(args) else kwargs.get(name)
            if isinstance(value, bool):
                raise TypeError(f"{name} must be a real number, got bool {value!r}")
        try:
            return fn(*args, **kwargs)
        except TypeError as exc:
            if "incompatible function arguments" not in str(exc):
                raise
            given = dict(zip((n for n, _ in params), args))
            given.update(kwargs)
            for name, annotation in params:
                if name in given:
                    problem = _problem(name, annotation, given[name])
                    if problem is not None:
                        raise problem from None
            unknown = set(kwargs) - {n for n, _ in params}
            if unknown:
                raise TypeError(
                    f"{fn.__name__}() got unexpected argument(s): {', '.join(sorted(unknown))}"
                ) from None
            raise TypeError(
                f"{fn.__name__}(): an argument has an unsupported type ({inspect.cleandoc(str(exc)).splitlines()[0]})"
            ) from None

    return call
