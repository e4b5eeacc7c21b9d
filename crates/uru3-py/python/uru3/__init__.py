"""uru3 from Python: the kinematic design of the 3-URU pure rotational parallel mechanism.

The models are the ``uru3`` command-line tool's own (a Rust library, through PyO3): every
number here is the one the CLI prints for the same input, bit for bit.

Frames and units (CONVENTIONS §1): poses are Z-X-Z angles ``(xi_z, xi_x, phi)`` in rad (paper eq. 1;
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
    "PrototypeResult",
    "PlanResult",
    "CalibrationResult",
    "UncertifiedWarning",
    "STATUS_NAMES",
    "OK",
    "UNREACHABLE",
    "SINGULAR",
    "COLUMNS",
    "COLUMN_DOCS",
    "DEFAULT_SAMPLES",
    "DEFAULT_SEED",
    "evaluate",
    "evaluate_pose",
    "ik",
    "fk",
    "certify",
    "tolerance",
    "design",
    "prototype",
    "plan",
    "calibrate",
]

#: Names of the codes of :func:`evaluate`'s ``status`` column, in code order.
STATUS_NAMES: tuple = tuple(_uru3.status_names())
#: Status codes: computed, a limb cannot reach, singular (limb, ``det Q`` or ``det M``).
OK, UNREACHABLE, SINGULAR = (STATUS_NAMES.index(n) for n in ("ok", "unreachable", "singular"))
#: The arrays :func:`evaluate` returns, in the column order of ``uru3 eval --poses``.
COLUMNS: tuple = tuple(_uru3.COLUMNS)
#: ``{name: "unit; meaning"}`` of each number column of :func:`evaluate` (unit ``1``:
#: dimensionless), from the library's one declaration of a pose's result.
COLUMN_DOCS: dict = dict(_uru3.COLUMN_DOCS)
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
    copied once), every value finite and every row within the one range of a pose of every
    command (``0 <= xi_x <= π``, ``|xi_z|, |phi| <= 2π``); anything else raises ``ValueError``
    naming the first bad row and column.

    Returns a dict of length-``n`` arrays (keys :data:`COLUMNS`, the columns of
    ``uru3 eval --poses`` from ``status`` to before ``reason``): ``status`` (uint8, names in
    :data:`STATUS_NAMES`), then the numbers, each with its unit and meaning in
    :data:`COLUMN_DOCS` (``error_index`` ``ΔEmax/(rp·Δθ̄)``, ``det_q``, ``det_m``, the shares
    ``e1..e4``, …); the numbers are NaN where the status is not ok (the CLI's empty cells). Computed by the vector kernel on all cores (rayon's pool:
    ``RAYON_NUM_THREADS`` sets its size) with the GIL released, written straight into the arrays.

    ``out``, a dict such as an earlier call returned (same keys, dtypes and ``n``), receives the
    results in place and is returned: repeated calls then allocate nothing. (After an error its
    arrays may be partly overwritten.)
    """
    return _uru3.evaluate(target, poses, out)


def evaluate_pose(target: Target, pose: Sequence[float]) -> Record:
    """One pose in full: the object ``uru3 eval --pose … --json`` prints, as a :class:`Record`.

    ``pose`` is ``(xi_z, xi_x, phi)`` in rad, within the one range of a pose of every command
    (``0 <= xi_x <= π``, ``|xi_z|, |phi| <= 2π``; else ``ValueError``, as for ``ik`` and
    ``tolerance``). The record has the status and reason, the index and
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
    complete (the CLI's warning), or when interval arithmetic did not prove every root unique
    in its box and the count complete (``uru3 fk``'s ``proof`` line).
    """
    t = _triple(theta, "theta", ("theta1", "theta2", "theta3"))
    text, incomplete = _uru3.fk_json(target, t)
    if incomplete is not None:
        warnings.warn(f"the solution count is not certified: {incomplete}", UncertifiedWarning, stacklevel=2)
    unproved = _uru3.fk_proof(target, t)
    if unproved is not None:
        warnings.warn(unproved, UncertifiedWarning, stacklevel=2)
    return _wrap(json.loads(text))


def certify(target: Design) -> Record:
    """Prove the design's field over its whole continuous workspace by interval arithmetic, as
    ``uru3 certify --json`` does: a :class:`Record` with ``certified`` (every box proved: the
    margins and working mode hold everywhere), ``verdict`` (one sentence), ``least`` (certified
    lower bounds of ``det_q``, ``det_m`` (times the working mode's signs), ``limb`` and
    ``elbow``, each with the best value met and where), ``max_error_index`` (its certified upper
    bound), ``boxes`` (counts by status), ``counter_examples`` (poses proved to break a margin),
    ``not_covered`` (limits the proof does not cover) and ``seconds``. Raises ``ValueError``
    for a design without ``[workspace]`` and ``[field]``.
    """
    return Record(json.loads(_uru3.certify_json(target)))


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


# Calibration (the `uru3 prototype`, `uru3 calibrate plan` and `uru3 calibrate` commands). The
# native module takes each value as the text its CLI flag would have, so that its refusals
# are the CLI's; here each is type-checked first (TypeError), then written exactly (`repr` of a
# float reads back as the same float).


def _whole_text(value: Any, what: str) -> Optional[str]:
    """A whole number's text, None for None: ``TypeError`` for anything else (a bool included)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{what}: expected a whole number, got {type(value).__name__} {value!r}")
    return str(int(value))


def _amount_text(value: Any, what: str) -> Optional[str]:
    """A real number's exact text, None for None: ``TypeError`` for anything else."""
    return None if value is None else repr(_real(value, what))


def _flag(value: Any, what: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{what}: expected True or False, got {type(value).__name__} {value!r}")
    return bool(value)


class PrototypeResult(NamedTuple):
    """What :func:`prototype` returns: ``summary`` (the object of its ``summary.json``, as a
    :class:`Record`) and the texts of the files ``uru3 prototype`` writes, byte for byte:
    ``measurements`` (``measurements.csv``), ``markers`` (``markers.csv``, the marker
    coordinates in the platform frame; None without markers) and ``truth`` (``truth.toml``: the
    design with the true geometric errors as its ``[calibration]``)."""

    summary: Record
    measurements: str
    markers: Optional[str]
    truth: str


def prototype(
    target: Target,
    poses: Optional[np.ndarray] = None,
    *,
    n: Optional[int] = None,
    seed: Optional[int] = None,
    sigma_orientation: Optional[float] = None,
    sigma_marker: Optional[float] = None,
    markers: Optional[int] = None,
    orientation: bool = True,
    outliers: Optional[int] = None,
    outlier_size: Optional[float] = None,
) -> PrototypeResult:
    """A simulated built mechanism measured at commanded poses, as ``uru3 prototype`` makes it:
    its 69 geometric errors drawn from the design's ``[tolerance]`` with ``seed``, an instrument
    placed at random, and the measurements at ``poses`` (an ``(n, 3)`` array of
    ``(xi_z, xi_x, phi)``, rad) or, without them, at ``n`` poses (default 40) planned over the
    design's workspace (a design saved by :func:`design`). ``orientation`` measures the
    platform's orientation (noise ``sigma_orientation`` rad), ``markers`` the positions of that
    many markers (default 3; noise ``sigma_marker``, the design's length unit); ``outliers`` rows
    get a gross error of ``outlier_size`` rad. The keywords are the CLI's flags, refused with its
    messages; the same seed gives the same files, byte for byte. The run releases the GIL.
    """
    if poses is not None:
        poses = np.ascontiguousarray(poses, dtype=np.float64)
    summary, measurements, marker_text, truth = _uru3.prototype_files(
        target,
        poses,
        _whole_text(n, "n"),
        _whole_text(seed, "seed"),
        _amount_text(sigma_orientation, "sigma_orientation"),
        _amount_text(sigma_marker, "sigma_marker"),
        _whole_text(markers, "markers"),
        not _flag(orientation, "orientation"),
        _whole_text(outliers, "outliers"),
        _amount_text(outlier_size, "outlier_size"),
    )
    return PrototypeResult(Record(json.loads(summary)), measurements, marker_text, truth)


class PlanResult(NamedTuple):
    """What :func:`plan` returns: ``summary`` (the object of its ``summary.json``, as a
    :class:`Record`: the observability indices O1–O4 and the worst standard error of the planned
    and of the random poses), ``poses`` and ``random_poses`` (``(n, 3)`` arrays of
    ``(xi_z, xi_x, phi)``, rad: the numbers of ``poses.csv`` and ``random-poses.csv``)."""

    summary: Record
    poses: np.ndarray
    random_poses: np.ndarray


def plan(
    target: Target,
    *,
    n: Optional[int] = None,
    seed: Optional[int] = None,
    sigma_orientation: Optional[float] = None,
    sigma_marker: Optional[float] = None,
    markers: Optional[int] = None,
    orientation: bool = True,
    markers_known: bool = True,
) -> PlanResult:
    """The poses of a calibration, as ``uru3 calibrate plan`` chooses them: ``n`` poses (default
    60) over the design's workspace and field, D-optimal for the measurements described (as in
    :func:`prototype`; ``markers_known=False`` when the marker coordinates are unknowns too),
    against ``n`` random poses of the same workspace drawn from ``seed``. The run releases the
    GIL."""
    summary, planned, random_poses = _uru3.plan_files(
        target,
        _whole_text(n, "n"),
        _whole_text(seed, "seed"),
        _amount_text(sigma_orientation, "sigma_orientation"),
        _amount_text(sigma_marker, "sigma_marker"),
        _whole_text(markers, "markers"),
        not _flag(orientation, "orientation"),
        not _flag(markers_known, "markers_known"),
    )
    def rows(p: list) -> np.ndarray:
        return np.array(p, dtype=np.float64).reshape(-1, 3)

    return PlanResult(Record(json.loads(summary)), rows(planned), rows(random_poses))


class CalibrationResult(NamedTuple):
    """What :func:`calibrate` returns: ``summary`` (the object of its ``summary.json``, as a
    :class:`Record`), ``design`` (the calibrated design, with the identified errors as its
    ``[calibration]``, which :func:`evaluate_pose` and :func:`fk` use) and ``toml`` (its text as
    the CLI writes ``design.toml``)."""

    summary: Record
    design: Design
    toml: str


def _file_or_text(value: Any, what: str) -> tuple:
    """``(path, None)`` for a file name, ``(None, (name, text))`` for a ``(name, text)`` pair."""
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value), None
    if isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, str) for v in value):
        return None, value
    raise TypeError(f"{what}: expected a file name, got {type(value).__name__} {value!r}")


def calibrate(
    target: Target,
    measurements: Union[str, os.PathLike, PrototypeResult],
    *,
    markers: Any = None,
    truth: Any = None,
    held_out: Union[int, float, None] = None,
    sigma_orientation: Optional[float] = None,
    sigma_marker: Optional[float] = None,
) -> CalibrationResult:
    """Identify a built mechanism's geometric errors from its measurements, as
    ``uru3 calibrate --design … --measurements …`` does: the identifiable combinations with
    their standard errors, those the measurements cannot identify and which measurement would,
    the outlier rows, and (with held-out rows) the verification.

    ``measurements`` is a measurement file or a :class:`PrototypeResult` (its measurements,
    and unless given otherwise its marker coordinates and its truth; ``markers=False`` or
    ``truth=False`` leaves them out). ``markers`` is a marker-coordinates file (without it the
    coordinates are unknowns), ``truth`` a prototype's ``truth.toml`` or a :class:`Design` with a
    ``[calibration]``. ``held_out`` is a whole number of rows or a fraction in [0, 1) held out
    of the identification to verify it (default 0.2 with a truth, else none); the noise
    defaults are the CLI's. Refusals are the CLI's messages. With files, the summary and the
    design file are the CLI's, byte for byte; a prototype's texts are named
    ``<prototype>/measurements.csv`` and so on. The run releases the GIL.
    """
    given_markers, given_truth = markers, truth
    if isinstance(measurements, PrototypeResult):
        p = measurements
        measurements = ("<prototype>/measurements.csv", p.measurements)
        if given_markers is None and p.markers is not None:
            given_markers = ("<prototype>/markers.csv", p.markers)
        if given_truth is None:
            given_truth = ("<prototype>/truth.toml", p.truth)
    if given_markers is False:
        given_markers = None
    if given_truth is False:
        given_truth = None
    if isinstance(given_truth, Design):
        given_truth = ("<truth design>", given_truth.to_toml())
    m_path, m_text = _file_or_text(measurements, "measurements")
    k_path, k_text = (None, None) if given_markers is None else _file_or_text(given_markers, "markers")
    t_path, t_text = (None, None) if given_truth is None else _file_or_text(given_truth, "truth")
    if held_out is None:
        held = None
    elif isinstance(held_out, (bool, np.bool_)) or not isinstance(held_out, numbers.Real):
        raise TypeError(f"held_out: expected a whole number of rows or a fraction, got {type(held_out).__name__} {held_out!r}")
    elif isinstance(held_out, numbers.Integral):
        held = str(int(held_out))
    else:
        held = repr(float(held_out))
    summary, toml = _uru3.calibrate_files(
        target,
        m_path,
        m_text,
        k_path,
        k_text,
        t_path,
        t_text,
        held,
        _amount_text(sigma_orientation, "sigma_orientation"),
        _amount_text(sigma_marker, "sigma_marker"),
    )
    return CalibrationResult(Record(json.loads(summary)), Design.from_toml(toml, "design.toml"), toml)
