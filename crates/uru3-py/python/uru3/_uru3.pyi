"""Type stub of uru3's native module (crates/uru3-py/src/lib.rs). Use the package `uru3`, which
re-exports Mechanism and Design and wraps the *_json functions into records."""

from os import PathLike
from typing import Callable, Optional, TypedDict, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
_Triple = tuple[float, float, float]

COLUMNS: list[str]
COLUMN_DOCS: list[tuple[str, str]]
DEFAULT_SAMPLES: int
DEFAULT_SEED: int

class Mechanism:
    """A 3-URU design (CONVENTIONS §1): lengths in the user's unit, angles in rad. Immutable."""

    def __init__(
        self,
        rp: float,
        rb: float,
        psi: float,
        zeta: float,
        l2: float,
        l3: float,
        elbow: Optional[tuple[int, int, int]] = None,
    ) -> None:
        """Platform joint radius rp, base joint radius rb, joint-1 axis elevation psi (rad),
        joint-5 axis elevation zeta (rad), link lengths l2 and l3, elbow signs ±1 per limb (None:
        (1, 1, 1)).
        Raises ValueError for a value outside the model's domain."""
    @staticmethod
    def from_file(path: _Path) -> "Mechanism":
        """The [mechanism] of a design file, with its [hardware] limits."""
    @property
    def rp(self) -> float: ...
    @property
    def rb(self) -> float: ...
    @property
    def psi(self) -> float: ...
    @property
    def zeta(self) -> float: ...
    @property
    def l2(self) -> float: ...
    @property
    def l3(self) -> float: ...
    @property
    def elbow(self) -> tuple[int, int, int]: ...
    def __eq__(self, other: object) -> bool: ...

class Design:
    """A design file: mechanism, tolerances, and (as `uru3 design` saves it) workspace, field and
    hardware. Immutable."""

    @staticmethod
    def from_file(path: _Path) -> "Design":
        """Read and validate a design file; ValueError names the file, line and field."""
    @staticmethod
    def from_toml(text: str, name: str = "<string>") -> "Design":
        """Parse design-file text; `name` stands for the file in messages. Text over 1 MiB (the
        limit of a design file on disk) raises ValueError."""
    def to_toml(self) -> str:
        """The file's text, as uru3 writes design files."""
    def to_file(self, path: _Path) -> None:
        """Write the file atomically, through the CLI's writer (a temporary file beside it, fsynced,
        renamed over it, the folder fsynced). A target that is not a regular file (device, FIFO,
        socket, folder) or a missing folder raises ValueError, a failed write (no space) OSError;
        both name the file, and no temporary file is left."""
    @property
    def mechanism(self) -> Mechanism: ...
    @property
    def angle_tolerance(self) -> float:
        """Δθ̄ of [tolerance] (rad)."""
    @property
    def xi_x_max(self) -> Optional[float]:
        """xi_x_max of [workspace] (rad), None without one."""
    @property
    def has_field(self) -> bool: ...
    def phi(self, xi_x: float, xi_z: float) -> float:
        """The field's redundant rotation phi(xi_x, xi_z) (rad); ValueError without [field]."""
    def grid(self, n_x: int, n_z: int) -> npt.NDArray[np.float64]:
        """The (n_x·n_z, 3) poses of `uru3 eval --grid NXxNZ`, row-major in (xi_x, xi_z)."""

class Columns(TypedDict):
    """The arrays of `evaluate`: the columns of a pose's result (crates/uru3/src/eval/schema.rs),
    in COLUMNS' order; each number's comment is its `unit; doc` (COLUMN_DOCS). A test checks
    this class against the module."""

    status: npt.NDArray[np.uint8]  # the codes of status_names()
    error_index: npt.NDArray[np.float64]  # 1; the normalised uncompensatable error index ΔEmax/(rp Δθ̄)
    det_q: npt.NDArray[np.float64]  # 1; det Q
    det_m: npt.NDArray[np.float64]  # 1; det M
    e1: npt.NDArray[np.float64]  # 1; the index's share of error source 1
    e2: npt.NDArray[np.float64]  # 1; the index's share of error source 2
    e3: npt.NDArray[np.float64]  # 1; the index's share of error source 3
    e4: npt.NDArray[np.float64]  # 1; the index's share of error source 4
    det_jx: npt.NDArray[np.float64]  # 1; det Jx = det Q det M
    min_limb_measure: npt.NDArray[np.float64]  # 1; the least limb measure |w1 × w5|

def evaluate(
    target: Union[Design, Mechanism],
    poses: npt.NDArray[np.float64],
    out: Optional[Columns] = None,
) -> Columns: ...
def status_names() -> list[str]: ...
def evaluate_pose_json(target: Union[Design, Mechanism], pose: _Triple) -> str: ...
def ik_json(target: Union[Design, Mechanism], pose: _Triple) -> str: ...
def fk_json(target: Union[Design, Mechanism], theta: _Triple) -> tuple[str, Optional[str]]: ...
def fk_proof(target: Union[Design, Mechanism], theta: _Triple) -> Optional[str]: ...
def certify_json(target: Union[Design, Mechanism]) -> str: ...
def tolerance_json(
    target: Union[Design, Mechanism], pose: _Triple, samples: int, seed: int, distribution: str
) -> str: ...
def design_json(
    spec: Optional[str],
    xi_x_max: Optional[float],
    zeta: Optional[float],
    field: Optional[str],
    seed: Optional[int],
    budget: Optional[int],
    progress: Optional[Callable[[str, int, int, float], object]],
) -> tuple[str, Optional[str]]: ...
def prototype_files(
    target: Union[Design, Mechanism],
    poses: Optional[npt.NDArray[np.float64]],
    n: Optional[str],
    seed: Optional[str],
    sigma_orientation: Optional[str],
    sigma_marker: Optional[str],
    markers: Optional[str],
    no_orientation: bool,
    outliers: Optional[str],
    outlier_size: Optional[str],
) -> tuple[str, str, Optional[str], str]: ...
def plan_files(
    target: Union[Design, Mechanism],
    n: Optional[str],
    seed: Optional[str],
    sigma_orientation: Optional[str],
    sigma_marker: Optional[str],
    markers: Optional[str],
    no_orientation: bool,
    markers_unknown: bool,
) -> tuple[str, list[list[float]], list[list[float]]]: ...
def calibrate_files(
    target: Union[Design, Mechanism],
    measurements_path: Optional[str],
    measurements_text: Optional[tuple[str, str]],
    markers_path: Optional[str],
    markers_text: Optional[tuple[str, str]],
    truth_path: Optional[str],
    truth_text: Optional[tuple[str, str]],
    held_out: Optional[str],
    sigma_orientation: Optional[str],
    sigma_marker: Optional[str],
) -> tuple[str, str]: ...
def _panic_for_test(message: str) -> None:
    """A test hook, not a feature: panics in the native code, which raises RuntimeError."""
