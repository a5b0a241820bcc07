"""A user's plant from YAML: A, B, C and Φ as sympy expressions in the state, or as declared bounds.

File format (see ``config/systems/flexible_link.yaml``)::

    name: my-plant
    A: [[...], ...]          # n×n numbers
    B: [[...], ...]          # n×m
    C: [[...], ...]          # p×n
    states: [x1, x2, ...]    # optional symbol names (default x1..xn)
    phi: ["0", "-3.33*sin(x3)", ...]   # n expressions in the states, or
    bounds:                  # declared instead of (or in addition to) phi
      lipschitz: 3.33
      jacobian: {lower: [[...]], upper: [[...]]}
      one_sided: 1.6
      qib: {beta: 11.1, psi: 0.0}
    box: {lower: [...], upper: [...]}   # region for the Jacobian bounds (scalar = symmetric)
    period: 0.001            # node period for the sampled-data check [s]
    gain_bound: {observer: 572.0, controller: 91.2}   # reference norms (× --gain-bound)

Jacobian bounds of an expression are obtained by **interval evaluation**:
sympy differentiates Φ, and each entry ∂Φᵢ/∂xⱼ is evaluated in interval
arithmetic on the box (mpmath's ``iv`` context: outward-rounded, a rigorous
enclosure of the range, usually an overestimate). No sampling margin is
needed; entries that are identically zero are structural zeros.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import AssumptionError, ConfigError
from .lmi.nonlinearity import NonlinearityBounds

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class UserSystem:
    """A parsed plant: matrices, Φ (callable, unit scale) if given as expressions, and its bounds."""

    name: str
    A: FloatArray
    B: FloatArray
    C: FloatArray
    bounds: NonlinearityBounds
    phi_text: tuple[str, ...] | None
    states: tuple[str, ...]
    period: float
    reference_norms: tuple[float, float]
    box: tuple[FloatArray, FloatArray] | None
    _phi: Any = None

    def phi(self, x: FloatArray) -> FloatArray:
        """Φ(x) (unit scale); zero if only bounds were declared."""
        if self._phi is None:
            return np.zeros(self.A.shape[0])
        return np.asarray(self._phi(*x), dtype=float).reshape(-1)


def _matrix(name: str, value: Any, *, rows: int | None = None, cols: int | None = None) -> FloatArray:
    if value is None:
        raise ConfigError(f"system file: {name} is missing")
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        raise ConfigError(f"system file: {name} must be a list of rows (a matrix), got {value!r}")
    for i, row in enumerate(value):
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ConfigError(f"system file: {name}[{i}][{j}] = {v!r} is not a number")
    widths = {len(r) for r in value}
    if len(widths) != 1:
        raise ConfigError(f"system file: {name} has rows of different lengths {sorted(widths)}")
    M = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(M)):
        raise ConfigError(f"system file: {name} holds non-finite entries")
    if rows is not None and M.shape[0] != rows:
        raise ConfigError(f"system file: {name} must have {rows} rows (n = {rows}), got shape {M.shape}")
    if cols is not None and M.shape[1] != cols:
        raise ConfigError(f"system file: {name} must have {cols} columns (n = {cols}), got shape {M.shape}")
    return M


def _box(spec: Any, n: int) -> tuple[FloatArray, FloatArray]:
    if not isinstance(spec, Mapping) or "lower" not in spec or "upper" not in spec:
        raise ConfigError("system file: box must be {lower: ..., upper: ...} (a phi expression needs a box)")
    lo = np.broadcast_to(np.asarray(spec["lower"], dtype=float), (n,)).copy()
    hi = np.broadcast_to(np.asarray(spec["upper"], dtype=float), (n,)).copy()
    if np.any(hi <= lo):
        raise ConfigError(f"system file: box needs lower < upper in every coordinate, got {lo} and {hi}")
    return lo, hi


def jacobian_bounds(exprs: list[Any], symbols: list[Any], lower: FloatArray, upper: FloatArray) -> tuple[
        FloatArray, FloatArray]:
    """Interval enclosure of every ∂Φᵢ/∂xⱼ on the box (module docstring)."""
    import mpmath
    import sympy

    n = len(symbols)
    lo, hi = np.zeros((n, n)), np.zeros((n, n))
    iv = mpmath.iv
    funcs = {f: getattr(iv, f) for f in ("sin", "cos", "tan", "exp", "log", "sqrt", "atan", "sinh", "cosh",
                                         "tanh", "cbrt") if hasattr(iv, f)}
    funcs["pi"] = iv.pi
    box = [iv.mpf([float(a), float(b)]) for a, b in zip(lower, upper, strict=True)]
    for i, e in enumerate(exprs):
        for j, s in enumerate(symbols):
            d = sympy.diff(e, s)
            if d == 0:
                continue
            f = sympy.lambdify(symbols, d, modules=[funcs])
            try:
                val = iv.mpf(f(*box)) if d.free_symbols else iv.mpf(float(d))
            except (TypeError, ValueError, NameError, ZeroDivisionError) as exc:
                raise ConfigError(
                    f"system file: ∂Φ{i + 1}/∂{s} = {d} cannot be bounded by interval evaluation ({exc}); "
                    "declare bounds: instead"
                ) from exc
            a, b = float(val.a), float(val.b)
            if not (np.isfinite(a) and np.isfinite(b)):
                raise ConfigError(f"system file: ∂Φ{i + 1}/∂{s} = {d} is unbounded on the box")
            lo[i, j], hi[i, j] = a, b
    return lo, hi


def _phi(spec: Any, n: int, names: list[str], box: tuple[FloatArray, FloatArray] | None) -> tuple[
        Any, tuple[str, ...], FloatArray, FloatArray]:
    import sympy

    if not isinstance(spec, list) or len(spec) != n:
        raise ConfigError(f"system file: phi must be a list of n = {n} expressions, got {spec!r}")
    symbols = sympy.symbols(names)
    table = {str(s): s for s in symbols}
    exprs = []
    for i, text in enumerate(spec):
        try:
            e = sympy.sympify(str(text), locals=table)
        except (sympy.SympifyError, SyntaxError, TypeError) as exc:
            raise ConfigError(f"system file: phi[{i}] = {text!r} is not an expression ({exc})") from exc
        unknown = sorted(str(s) for s in e.free_symbols if str(s) not in table)
        if unknown:
            raise ConfigError(
                f"system file: phi[{i}] = {text!r} uses unknown symbol(s) {unknown}; states are {names}"
            )
        if e.atoms(sympy.Function) and any(isinstance(f, sympy.core.function.AppliedUndef)
                                           for f in e.atoms(sympy.Function)):
            raise ConfigError(f"system file: phi[{i}] = {text!r} calls an unknown function")
        exprs.append(e)
    if box is None:
        raise ConfigError("system file: a phi expression needs a box (lower/upper) for its Jacobian bounds")
    at0 = [float(e.subs({s: 0 for s in symbols})) for e in exprs]
    if any(abs(v) > 1e-12 for v in at0):
        raise ConfigError(f"system file: Φ(0) must be 0 (the origin an equilibrium), got {at0}")
    lo, hi = jacobian_bounds(exprs, list(symbols), *box)
    fn = sympy.lambdify(symbols, sympy.Matrix(exprs), modules="numpy")
    return fn, tuple(str(t) for t in spec), lo, hi


def parse_system(data: Mapping[str, Any], *, source: str = "<mapping>") -> UserSystem:
    """Build a :class:`UserSystem` from a parsed YAML mapping.

    Raises
    ------
    ConfigError
        One line naming the problem: a missing or non-numeric matrix, wrong
        shapes, an expression with unknown symbols, an uncontrollable or
        unobservable pair, an empty or missing box.
    """
    from .lipschitz_design import check_controllable, check_observable

    if not isinstance(data, Mapping):
        raise ConfigError(f"system file {source}: expected a mapping at the top level")
    A = _matrix("A", data.get("A"))
    n = A.shape[0]
    if A.shape != (n, n):
        raise ConfigError(f"system file: A must be square, got shape {A.shape}")
    B = _matrix("B", data.get("B"), rows=n)
    C = _matrix("C", data.get("C"), cols=n)
    names = [str(s) for s in data.get("states", [f"x{i + 1}" for i in range(n)])]
    if len(names) != n or len(set(names)) != n:
        raise ConfigError(f"system file: states must be {n} distinct names, got {names}")
    try:
        check_controllable(A, B)
        check_observable(A, C)
    except AssumptionError as exc:
        raise ConfigError(f"system file: {exc}") from exc
    box = _box(data["box"], n) if "box" in data else None
    decl = data.get("bounds") or {}
    if not isinstance(decl, Mapping):
        raise ConfigError("system file: bounds must be a mapping")
    phi_fn, phi_text, lo, hi = None, None, None, None
    if "phi" in data:
        phi_fn, phi_text, lo, hi = _phi(data["phi"], n, names, box)
        src = "interval evaluation of the sympy Jacobian on the box"
    elif not decl:
        raise ConfigError("system file: give phi (expressions) or bounds (declared)")
    else:
        src = "declared"
    if "jacobian" in decl:
        j = decl["jacobian"]
        lo = _matrix("bounds.jacobian.lower", j.get("lower"), rows=n, cols=n)
        hi = _matrix("bounds.jacobian.upper", j.get("upper"), rows=n, cols=n)
    qib = decl.get("qib") or {}
    try:
        bounds = NonlinearityBounds(
            n, lo, hi,
            lipschitz=None if decl.get("lipschitz") is None else float(decl["lipschitz"]),
            one_sided=None if decl.get("one_sided") is None else float(decl["one_sided"]),
            qib_beta=None if qib.get("beta") is None else float(qib["beta"]),
            qib_psi=float(qib.get("psi", 0.0)),
            source=src,
        )
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"system file: bounds: {exc}") from exc
    gb = data.get("gain_bound") or {}
    ref = (float(gb.get("observer", 1.0)), float(gb.get("controller", 1.0)))
    period = float(data.get("period", 0.001))
    if not period > 0:
        raise ConfigError(f"system file: period must be > 0, got {period}")
    return UserSystem(str(data.get("name", Path(source).stem)), A, B, C, bounds, phi_text, tuple(names), period,
                      ref, box, phi_fn)


def load_system(path: Path | str) -> UserSystem:
    """Read and parse a system YAML file (see the module docstring)."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"system file {p} does not exist")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"system file {p}: not valid YAML ({str(exc).splitlines()[0]})") from exc
    return parse_system(data, source=str(p))
