"""uru3 from Python: the kinematic design of the 3-URU pure rotational parallel mechanism.

The models are the ``uru3`` command-line tool's own (a Rust library, through PyO3): every
number here is the one the CLI prints for the same input, bit for bit.

Frames and units (SPEC §1): poses are Z-X-Z angles ``(xi_z, xi_x, phi)`` in rad (paper eq. 1;
``xi_z`` the azimuth of the platform normal, ``xi_x`` its inclination, ``phi`` the redundant third
rotation); lengths are in the design's unit; vectors are relative to the fixed point O in base
axes. The error index is ``ΔEmax/(rp·Δθ̄)`` (dimensionless, paper eq. 9).

Bad input raises ``ValueError`` with a one-line message (file, line and field where there is a
file): a value out of its range, however large a whole number (``budget=2**70`` included), a
malformed file, an array of the wrong shape, dtype, layout or alignment. A value of the wrong
type raises ``TypeError``: a ``str`` (or a ``bool``) where a number belongs, a float where a whole
number belongs; there is no conversion from text. A file that cannot be written raises
``OSError`` naming it. No other exception comes out of the native module: an internal error
would be a ``RuntimeError`` naming the function, never a ``PanicException``. Numbers that cannot
be computed are ``None`` in the objects (JSON ``null``) and NaN in the arrays of
:func:`evaluate`, with the status saying why.

Example::

    import numpy as np, uru3
    m = uru3.Mechanism(rp=1.0, rb=0.8, psi=0.96, zeta=0.1, l2=1.2, l3=1.3)
    out = uru3.evaluate(m, np.array([[0.3, 0.5, 0.9]]))
    out["error_index"]          # array([10.166...])
"""

from __future__ import annotations

import json
import math
import os
import numbers
import warnings
from typing import Any, Callable, Iterator, NamedTuple, Optional, Sequence, Union

import numpy as np

from . import _uru3
from ._uru3 import Design, Mechanism

__all__ = [
    "Mechanism",
    "Design",
    "Record",
    "DesignResult",
    "UncertifiedWarning",
    "STATUS_NAMES",
    "OK",
    "UNREACHABLE",
    "SINGULAR",
    "COLUMNS",
    "DEFAULT_SAMPLES",
    "DEFAULT_SEED",
    "evaluate",
    "evaluate_pose",
    "ik",
    "fk",
    "tolerance",
    "design",
]

#: Names of the codes of :func:`evaluate`'s ``status`` column, in code order.
STATUS_NAMES: tuple = tuple(_uru3.status_names())
#: Status codes: computed, a limb cannot reach, singular (limb, ``det Q`` or ``det M``).
OK, UNREACHABLE, SINGULAR = (STATUS_NAMES.index(n) for n in ("ok", "unreachable", "singular"))
#: The arrays :func:`evaluate` returns, in the column order of ``uru3 eval --poses``.
COLUMNS: tuple = tuple(_uru3.COLUMNS)
#: Monte Carlo samples and seed of :func:`tolerance` by default (``uru3 tolerance``'s).
DEFAULT_SAMPLES: int = _uru3.DEFAULT_SAMPLES
DEFAULT_SEED: int = _uru3.DEFAULT_SEED

Target = Union[Design, Mechanism]


class UncertifiedWarning(UserWarning):
    """:func:`fk` could not certify that its list of assemblies is complete."""


class Record:
    """A JSON object of the CLI as attributes: ``r.error_index``, ``r["error_index"]``.

    Nested objects are records too, lists stay lists; ``to_dict()`` gives the plain object back
    (what ``uru3 … --json`` prints, parsed).
    """

    __slots__ = ("_data",)

    def __init__(self, data: dict):
        object.__setattr__(self, "_data", data)

    def __getattr__(self, name: str) -> Any:
        try:
            return _wrap(self._data[name])
        except KeyError:
            raise AttributeError(
                f"no field {name!r}; the fields are {', '.join(self._data)}"
            ) from None

    def __getitem__(self, name: str) -> Any:
        return _wrap(self._data[name])

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("records are read-only")

    def __contains__(self, name: object) -> bool:
        return name in self._data

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Record):
            return self._data == other._data
        return NotImplemented

    def __dir__(self):
        return list(self._data)

    def keys(self):
        return self._data.keys()

    def to_dict(self) -> dict:
        return self._data

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={_short(v)}" for k, v in self._data.items())
        return f"Record({inner})"


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return "{…}"
    if isinstance(v, list) and len(v) > 3:
        return "[…]"
    return repr(v)


def _wrap(v: Any) -> Any:
    if isinstance(v, dict):
        return Record(v)
    if isinstance(v, list):
        return [_wrap(x) for x in v]
    return v


def _real(value: Any, what: str) -> float:
    """A number as a float: ``TypeError`` for anything that is not a real number (text, a bool,
    None), ``ValueError`` for an integer too large for a float."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{what}: expected a number, got {type(value).__name__} {value!r}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{what}: {value} is too large for a float") from None


def _triple(value: Sequence[float], what: str, names: Sequence[str]) -> tuple:
    """Three finite floats from any sequence of numbers (tuple, list, NumPy array): ``TypeError``
    for text or anything that is not three numbers, ``ValueError`` for a value not finite."""
    expected = f"{what}: expected three numbers ({', '.join(names)}), got {value!r}"
    if isinstance(value, (str, bytes)):
        raise TypeError(expected)
    try:
        items = list(value)
    except TypeError:
        raise TypeError(expected) from None
    if len(items) != 3:
        raise ValueError(f"{what}: expected three numbers ({', '.join(names)}), got {len(items)}")
    vals = [_real(x, f"{what}: {n}") for n, x in zip(names, items)]
    for n, v in zip(names, vals):
        if not math.isfinite(v):
            raise ValueError(f"{what}: {n} = {v} is not finite")
    return tuple(vals)


_POSE = ("xi_z", "xi_x", "phi")


def evaluate(target: Target, poses: np.ndarray, out: Optional[dict] = None) -> dict:
    """Evaluate many poses at once: the rows of ``uru3 eval --poses``, as NumPy arrays.

    ``target`` is a :class:`Mechanism` or a :class:`Design` (its mechanism and angle tolerance).
    ``poses`` is an ``(n, 3)`` float64 array of ``(xi_z, xi_x, phi)`` rows (rad), C- or
    Fortran-contiguous (a Fortran-ordered array's columns are read in place, a C-ordered one's
    copied once), every value finite; anything else raises ``ValueError``.

    Returns a dict of length-``n`` arrays (keys :data:`COLUMNS`): ``status`` (uint8, names in
    :data:`STATUS_NAMES`), ``error_index`` ``ΔEmax/(rp·Δθ̄)``, ``det_q``, ``det_m``, ``e1..e4``
    (the index's share of each error source m = 1..4), ``det_jx`` (``det Q·det M``) and
    ``min_limb_measure`` (least ``|w1 × w5|``); the numbers are NaN where the status is not ok
    (the CLI's empty cells). Computed by the vector kernel on all cores (rayon's pool:
    ``RAYON_NUM_THREADS`` sets its size) with the GIL released, written straight into the arrays.

    ``out``, a dict such as an earlier call returned (same keys, dtypes and ``n``), receives the
    results in place and is returned: repeated calls then allocate nothing. (After an error its
    arrays may be partly overwritten.)
    """
    return _uru3.evaluate(target, poses, out)


def evaluate_pose(target: Target, pose: Sequence[float]) -> Record:
    """One pose in full: the object ``uru3 eval --pose … --json`` prints, as a :class:`Record`.

    ``pose`` is ``(xi_z, xi_x, phi)`` in rad. The record has the status and reason, the index and
    its per-source shares, ``error_max`` (length unit, at the design's Δθ̄), the determinants, the
    limbs (joint angles, axes, centres, k-values), the sensitivities, for a design with
    ``[hardware]`` the hardware check, and for a design with ``[calibration]`` the ``calibrated``
    record (the encoder readings that put the built mechanism at the pose, O's displacement there
    in base axes and length unit, and that over ``rp·Δθ̄`` and over the error index).
    """
    return Record(json.loads(_uru3.evaluate_pose_json(target, _triple(pose, "pose", _POSE))))


def ik(target: Target, pose: Sequence[float]) -> Record:
    """Inverse kinematics at ``pose`` = ``(xi_z, xi_x, phi)`` (rad), in the design's elbows.

    Returns a :class:`Record` with ``rotation`` (platform → base, row-major 3×3), ``actuated``
    (the three theta1, rad in (−π, π]) and ``limbs``: for each limb ``theta`` (theta1..theta5,
    rad), the unit axes ``w1``, ``w2``, ``w5``, the centres ``u1``, ``j3``, ``u2`` (base axes,
    relative to O), ``limb_measure``, ``elbow_measure`` and ``k``. Raises ``ValueError`` where a
    limb cannot reach or is singular.
    """
    return Record(json.loads(_uru3.ik_json(target, _triple(pose, "pose", _POSE))))


def fk(target: Target, theta: Sequence[float]) -> list:
    """Forward kinematics: every orientation the actuated angles ``theta`` (theta1..theta3, rad)
    assemble, as ``uru3 fk --theta … --json`` lists them (one :class:`Record` each: rotation,
    pose, determinants, elbows, working mode, residual; for a design with ``[calibration]``,
    ``calibrated``: the built mechanism's orientation at the same readings on that assembly's
    branch and O's displacement there, or a named status and reason).

    Warns with :class:`UncertifiedWarning` when the count of solutions could not be certified
    complete (the CLI's warning).
    """
    text, incomplete = _uru3.fk_json(target, _triple(theta, "theta", ("theta1", "theta2", "theta3")))
    if incomplete is not None:
        warnings.warn(f"the solution count is not certified: {incomplete}", UncertifiedWarning, stacklevel=2)
    return _wrap(json.loads(text))


def tolerance(
    target: Target,
    pose: Sequence[float],
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    distribution: str = "uniform",
) -> Record:
    """The full geometric error model at ``pose`` (rad): the object of
    ``uru3 tolerance --pose … --json`` (the paper's index, the first-order worst case of every
    parameter, the exact error by Monte Carlo over ``samples`` samples drawn ``uniform`` or
    ``normal`` from ``seed``, the error budget), with the tolerances of the design's
    ``[tolerance]`` section. The same seed gives the same digits.
    """
    if not isinstance(distribution, str):
        raise TypeError(f"distribution: expected uniform or normal, got {distribution!r}")
    # samples and seed are checked by the native module (TypeError, or ValueError out of range).
    text = _uru3.tolerance_json(target, _triple(pose, "pose", _POSE), samples, seed, distribution)
    return Record(json.loads(text))


class DesignResult(NamedTuple):
    """What :func:`design` returns: ``summary`` (the object of ``summary.json``, as a
    :class:`Record`), ``design`` (the delivered design as a :class:`Design`, None when nothing is
    delivered) and ``toml`` (the text of ``design.toml`` as the CLI writes it, with its header;
    None when nothing is delivered)."""

    summary: Record
    design: Optional[Design]
    toml: Optional[str]


Progress = Callable[[str, int, int, float], Any]


def _progress_adapter(progress: Any) -> Optional[Progress]:
    """A callable ``(stage, done, total, best)``, or one over a tqdm-like bar (anything with
    ``update``): its description is the stage, its total and count the evaluations."""
    if progress is None or (callable(progress) and not hasattr(progress, "update")):
        return progress
    if not hasattr(progress, "update"):
        raise ValueError("progress: expected a callable (stage, done, total, best) or a tqdm-like bar")
    bar = progress
    state = {"stage": None, "n": 0}

    def call(stage: str, done: int, total: int, best: float) -> None:
        if stage != state["stage"]:
            state["stage"], state["n"] = stage, 0
            if hasattr(bar, "reset"):
                bar.reset(total=total or None)
            if hasattr(bar, "set_description"):
                bar.set_description(stage)
        if total and getattr(bar, "total", None) != total:
            bar.total = total
        if done > state["n"]:
            bar.update(done - state["n"])
            state["n"] = done
        if not math.isnan(best) and hasattr(bar, "set_postfix_str"):
            bar.set_postfix_str(f"best {best:.4f}")

    return call


def design(
    spec: Optional[str] = None,
    *,
    xi_x_max: Optional[float] = None,
    zeta: Optional[float] = None,
    field: Optional[str] = None,
    seed: Optional[int] = None,
    budget: Optional[int] = None,
    progress: Any = None,
) -> DesignResult:
    """Find the optimum design, as ``uru3 design [--spec SPEC] [--xi-x-max …] …`` does.

    ``spec`` is a spec file (TOML, ``[spec]``; without it the paper's case); the keywords override
    it as the CLI's flags do (and are refused with the same messages). ``progress`` is None, a
    callable ``progress(stage, done, total, best)`` (called at each stage's start with
    ``done = total = 0`` and ``best = nan``, then as evaluations complete; an exception in it,
    ``KeyboardInterrupt`` included, ends the calls and is raised when the run returns: the
    search itself runs to its end), or a tqdm-like bar. The run
    releases the GIL. The same seed gives the same design and summary as the CLI (apart from the
    times ``seconds`` and ``stage_seconds``).

    Types: ``xi_x_max`` and ``zeta`` numbers (rad), ``seed`` and ``budget`` whole numbers,
    ``field`` a str; another type raises ``TypeError`` (``xi_x_max="0.5"`` included: text is not
    converted), a value out of range ``ValueError`` with the CLI's message, however large.
    """
    if field is not None and not isinstance(field, str):
        raise TypeError(f"field: expected the name of a field kind, got {type(field).__name__} {field!r}")
    if spec is not None and not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"spec: expected a file name, got {type(spec).__name__} {spec!r}")
    # seed and budget are checked by the native module (TypeError, or ValueError out of range,
    # with the CLI's message: `--budget: 1180591620717411303424 must be in 10..=10000000`).
    summary_text, toml = _uru3.design_json(
        None if spec is None else os.fspath(spec),
        None if xi_x_max is None else _real(xi_x_max, "xi_x_max"),
        None if zeta is None else _real(zeta, "zeta"),
        field,
        seed,
        budget,
        _progress_adapter(progress),
    )
    delivered = None if toml is None else Design.from_toml(toml, "design.toml")
    return DesignResult(Record(json.loads(summary_text)), delivered, toml)
