"""Typed value checks for configuration schemas: numbers, integers, flags, choices, vectors, matrices.

Each factory returns a pydantic ``PlainValidator`` to put in ``Annotated[...]``::

    eta: Annotated[float, number(gt=0)]
    poles: Annotated[list[float], vector(size=4, lt=0)]
    A: Annotated[list[list[float]], matrix(rows=4, cols=4)]

A rejected value raises a ``PydanticCustomError`` of type ``"config"`` whose
message says what was expected ("must be a finite number > 0") and whose
context carries the value found and, for one bad element, its index suffix
(``"[1][2]"``); :func:`lipschitz_ctl.config_schemas.base.format_errors` turns
that into ``observer.eta must be a finite number > 0, got 0``.

The same checks validate a single value outside a model (e.g. a ROS node
parameter) through :func:`reason`, which returns the message or ``None``.
Only pydantic and the standard library are imported here: configuration must
load without numpy-heavy or ROS imports.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import pydantic

if int(pydantic.VERSION.split(".")[0]) < 2:  # pragma: no cover - e.g. Ubuntu 24.04's python3-pydantic 1.10
    raise ImportError(f"lipschitz_ctl's configuration schemas need pydantic >= 2, found {pydantic.VERSION} "
                      "(pip install -r requirements.txt)")

from pydantic import PlainValidator, TypeAdapter
from pydantic import ValidationError as PydanticValidationError
from pydantic_core import PydanticCustomError

#: The pydantic error type every check of this package raises.
ERROR_TYPE = "config"
#: Largest magnitude of any real configuration value. No quantity of these examples is within many decades of
#: it in its unit (the largest shipped value is 3e5); beyond it a value is a typo or a unit error, and a few
#: products of such values overflow double precision inside the designs and simulations.
MAX_MAGNITUDE = 1e12


class Invalid(Exception):
    """A check failed: ``expected`` (what the value must be), the ``value`` found and an index ``sub``."""

    def __init__(self, expected: str, value: Any, sub: str = "") -> None:
        super().__init__(expected)
        self.expected = expected
        self.value = value
        self.sub = sub


def show(value: Any) -> str:
    """Short ``repr`` of a value for an error message (long lists are cut)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _to_pydantic(exc: Invalid) -> PydanticCustomError:
    return PydanticCustomError(
        ERROR_TYPE, "{expected}", {"expected": exc.expected, "got": show(exc.value), "sub": exc.sub}
    )


def _plain(check: Callable[[Any], Any]) -> PlainValidator:
    def run(value: Any) -> Any:
        try:
            return check(value)
        except Invalid as exc:
            raise _to_pydantic(exc) from None

    return PlainValidator(run)


# ------------------------------------------------------------------ scalars
def _range_text(gt: float | None, ge: float | None, lt: float | None, le: float | None) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return " and ".join(parts)


def check_number(
    value: Any, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
    le: float | None = None, what: str = "a finite number",
) -> float:
    """``value`` as a finite float in the range, else :class:`Invalid` (bools and strings are refused)."""
    rng = _range_text(gt, ge, lt, le)
    expected = f"must be {what}" + (f" {rng}" if rng else "")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid(expected, value)
    try:
        x = float(value)
    except OverflowError:  # an int beyond float range
        raise Invalid(expected, value) from None
    if not math.isfinite(x):
        raise Invalid(expected, value)
    if abs(x) > MAX_MAGNITUDE:
        raise Invalid(f"{expected} (and of magnitude <= {MAX_MAGNITUDE:g})", value)
    if (gt is not None and not x > gt) or (ge is not None and not x >= ge):
        raise Invalid(expected, value)
    if (lt is not None and not x < lt) or (le is not None and not x <= le):
        raise Invalid(expected, value)
    return x


def check_integer(value: Any, *, ge: int | None = None, le: int | None = None) -> int:
    """``value`` as an int in [ge, le] (a float with an integral value is accepted, bools are not)."""
    rng = _range_text(None, ge, None, le)
    expected = "must be an integer" + (f" {rng}" if rng else "")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid(expected, value)
    if isinstance(value, float):
        if not math.isfinite(value) or value != int(value):
            raise Invalid(expected, value)
        value = int(value)
    if abs(value) > MAX_MAGNITUDE and le is None:
        raise Invalid(f"{expected} (and of magnitude <= {MAX_MAGNITUDE:g})", value)
    if (ge is not None and value < ge) or (le is not None and value > le):
        raise Invalid(expected, value)
    return int(value)


def number(
    *, gt: float | None = None, ge: float | None = None, lt: float | None = None, le: float | None = None
) -> PlainValidator:
    """A finite real number (int or float, not bool/str) within the given bounds."""
    return _plain(lambda v: check_number(v, gt=gt, ge=ge, lt=lt, le=le))


def integer(*, ge: int | None = None, le: int | None = None) -> PlainValidator:
    """An integer within [ge, le]."""
    return _plain(lambda v: check_integer(v, ge=ge, le=le))


def _flag(value: Any) -> bool:
    if not isinstance(value, bool):
        raise Invalid("must be true or false", value)
    return value


def flag() -> PlainValidator:
    """A YAML boolean (``true``/``false``; 0/1 and strings are refused)."""
    return _plain(_flag)


def choice(*options: str) -> PlainValidator:
    """One of the given strings."""

    def check(value: Any) -> str:
        if not isinstance(value, str) or value not in options:
            raise Invalid(f"must be one of {list(options)}", value)
        return value

    return _plain(check)


def text(*, nonempty: bool = True) -> PlainValidator:
    """A string (non-empty unless ``nonempty=False``)."""

    def check(value: Any) -> str:
        if not isinstance(value, str) or (nonempty and not value.strip()):
            raise Invalid("must be a non-empty string" if nonempty else "must be a string", value)
        return value

    return _plain(check)


# ------------------------------------------------------------ sequences
def _as_list(value: Any, expected: str) -> list[Any]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise Invalid(expected, value)
    return list(value)


def check_vector(
    value: Any, *, size: int | None = None, min_size: int = 1, gt: float | None = None, ge: float | None = None,
    lt: float | None = None, le: float | None = None, increasing: bool = False,
) -> list[float]:
    """``value`` as a list of finite floats (of length ``size``), each within the bounds."""
    length = f"{size}" if size is not None else f"at least {min_size}"
    rng = _range_text(gt, ge, lt, le)
    expected = f"must be a list of {length} finite numbers" + (f" {rng}" if rng else "")
    items = _as_list(value, expected)
    if (size is not None and len(items) != size) or len(items) < min_size:
        raise Invalid(expected, value)
    out = []
    for i, item in enumerate(items):
        try:
            out.append(check_number(item, gt=gt, ge=ge, lt=lt, le=le))
        except Invalid as exc:
            raise Invalid(exc.expected, item, f"[{i}]") from None
    if increasing and any(b <= a for a, b in itertools.pairwise(out)):
        raise Invalid("must increase strictly", value)
    return out


def vector(
    *, size: int | None = None, min_size: int = 1, gt: float | None = None, ge: float | None = None,
    lt: float | None = None, le: float | None = None, increasing: bool = False,
) -> PlainValidator:
    """A list of finite numbers; a bad element is reported with its index."""
    return _plain(lambda v: check_vector(v, size=size, min_size=min_size, gt=gt, ge=ge, lt=lt, le=le,
                                         increasing=increasing))


def check_matrix(
    value: Any, *, rows: int | None = None, cols: int | None = None, square: bool = False,
    symmetric: bool = False, ge: float | None = None, le: float | None = None,
) -> list[list[float]]:
    """``value`` as a rectangular list of rows of finite floats with the required shape."""
    kind = "symmetric matrix" if symmetric else ("square matrix" if square else "matrix")
    if rows is not None and cols is not None:
        kind = f"{rows}x{cols} {kind}"
    elif rows is not None:
        kind += f" with {rows} rows"
    elif cols is not None:
        kind += f" with {cols} columns"
    expected = f"must be a {kind} (a list of rows of finite numbers)"
    row_list = _as_list(value, expected)
    if not row_list:
        raise Invalid(expected, value)
    out: list[list[float]] = []
    for i, row in enumerate(row_list):
        try:
            items = _as_list(row, expected)
        except Invalid:
            raise Invalid(expected, row, f"[{i}]") from None
        r = []
        for j, item in enumerate(items):
            try:
                r.append(check_number(item, ge=ge, le=le))
            except Invalid as exc:
                raise Invalid(exc.expected, item, f"[{i}][{j}]") from None
        out.append(r)
    widths = {len(r) for r in out}
    if len(widths) != 1 or 0 in widths:
        raise Invalid(f"{expected}; rows of unequal or zero length", value)
    n_rows, n_cols = len(out), widths.pop()
    if (rows is not None and n_rows != rows) or (cols is not None and n_cols != cols):
        raise Invalid(f"{expected}; found {n_rows}x{n_cols}", value)
    if (square or symmetric) and n_rows != n_cols:
        raise Invalid(f"{expected}; found {n_rows}x{n_cols}", value)
    if symmetric:
        scale = max(1.0, max(abs(x) for r in out for x in r))
        for i in range(n_rows):
            for j in range(i):
                if abs(out[i][j] - out[j][i]) > 1e-9 * scale:
                    raise Invalid(f"must be symmetric; entries [{i}][{j}] and [{j}][{i}] differ", value)
    return out


def matrix(
    *, rows: int | None = None, cols: int | None = None, square: bool = False, symmetric: bool = False,
    ge: float | None = None, le: float | None = None,
) -> PlainValidator:
    """A matrix as a list of equal-length rows of finite numbers (a bad entry is reported as ``[i][j]``)."""
    return _plain(lambda v: check_matrix(v, rows=rows, cols=cols, square=square, symmetric=symmetric, ge=ge, le=le))


def optional(inner: PlainValidator) -> PlainValidator:
    """``null`` or a value accepted by ``inner``."""
    fn = inner.func

    def run(value: Any) -> Any:
        return None if value is None else fn(value)  # type: ignore[call-arg]

    return PlainValidator(run)


def list_of(inner: Callable[[Any], Any], expected: str, *, min_size: int = 1, unique: bool = False
            ) -> PlainValidator:
    """A list whose elements each pass ``inner`` (a ``check_*`` function raising :class:`Invalid`)."""

    def check(value: Any) -> list[Any]:
        items = _as_list(value, f"must be a list of {expected}")
        if len(items) < min_size:
            raise Invalid(f"must be a list of at least {min_size} {expected}", value)
        out = []
        for i, item in enumerate(items):
            try:
                out.append(inner(item))
            except Invalid as exc:
                raise Invalid(exc.expected, item, f"[{i}]{exc.sub}") from None
        if unique and len(set(map(repr, out))) != len(out):
            raise Invalid(f"must be a list of distinct {expected}", value)
        return out

    return _plain(check)


# --------------------------------------------------------- outside a model
def reason(annotation: Any) -> Callable[[Any], str | None]:
    """A validator ``value -> None | "must be ..., got ..."`` for one annotated type.

    This is the shape the ROS nodes' ``ParamSpec.validate`` expects, so a node
    parameter can reuse these checks, e.g.
    ``ParamSpec("rate_hz", 0.0, "...", validate=reason(Annotated[float, number(ge=0)]))``.
    """
    adapter: TypeAdapter[Any] = TypeAdapter(annotation)

    def check(value: Any) -> str | None:
        try:
            adapter.validate_python(value)
        except PydanticValidationError as exc:
            err = exc.errors()[0]
            ctx = err.get("ctx") or {}
            if err["type"] == ERROR_TYPE:
                sub = ctx.get("sub", "")
                return f"{('element ' + sub + ' ') if sub else ''}{ctx['expected']}, got {ctx['got']}"
            return f"{err['msg']}, got {show(value)}"
        return None

    return check


def custom(check: Callable[[Any], Any]) -> PlainValidator:
    """A field checked by ``check(value) -> value``, which raises :class:`Invalid` to reject it."""
    return _plain(check)


def positive_definite(m: Sequence[Sequence[float]]) -> bool:
    """Whether the symmetric matrix ``m`` is positive definite (Cholesky in plain Python; small matrices)."""
    n = len(m)
    low = [[0.0] * n for _ in range(n)]
    for i in range(n):
        for j in range(i + 1):
            s = m[i][j] - sum(low[i][k] * low[j][k] for k in range(j))
            if i == j:
                if not s > 0:
                    return False
                low[i][i] = math.sqrt(s)
            else:
                low[i][j] = s / low[j][j]
    return True
