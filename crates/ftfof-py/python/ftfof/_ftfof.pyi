"""Type stubs of the extension module ftfof._ftfof (re-exported by ``ftfof``).

Arrays are numpy arrays: float64 unless stated, C-contiguous, finite. A wrong dtype or a
non-array is a ``TypeError``; a wrong shape, a non-contiguous array or a NaN/inf is a
``ValueError``; both name the argument and the expected shape. Library errors are
``FtfofError`` subclasses with the library's message (file, line and rule where it has them).
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
F32 = npt.NDArray[np.float32]
PathLike = Union[str, "os.PathLike[str]"]

__version__: str

class FtfofError(Exception):
    """Base class of every error ftfof's libraries report (the message is the library's)."""

class ProfileError(FtfofError):
    """A profile that cannot be read or validated; the message is ``file:line:column: what``."""

class RuleError(FtfofError):
    """A decision vector or unit-cube point that breaks a rule of the profile (row, variable,
    interval and the rule's text in the message)."""

class PlatformError(FtfofError):
    """The virtual platform, a platform file, the recording format or the importer refused
    its input (recording problems name the file and line)."""

class ModelError(FtfofError):
    """A model file, its sidecar, a models folder, a prediction or a training run failed."""

class OptimizeError(FtfofError):
    """The FTFOF problem or the RHS selection failed."""

class InternalError(FtfofError):
    """A bug in ftfof: a panic in the library, caught before it reached Python."""

class Profile:
    """A validated robot profile (immutable; share it between problems and threads)."""

    @staticmethod
    def builtin(name: str) -> Profile:
        """A built-in profile by name: ``"mst-m3f"`` or ``"mst-q"``."""
    @staticmethod
    def builtin_names() -> List[str]:
        """Names of the built-in profiles."""
    @staticmethod
    def builtin_text(name: str) -> str:
        """The commented TOML of a built-in profile (a template for your own robot)."""
    @staticmethod
    def load(path: PathLike) -> Profile:
        """Reads and validates a TOML profile; errors name the file, line and column."""
    @staticmethod
    def from_toml(text: str, source: str = "<string>") -> Profile:
        """Parses a profile from TOML text; ``source`` names it in error messages."""
    @property
    def name(self) -> str:
        """The robot's name, e.g. ``"MST-M3F"``."""
    @property
    def description(self) -> str: ...
    @property
    def source_text(self) -> str:
        """The profile's TOML text."""
    @property
    def samples(self) -> int:
        """Samples per trajectory on the model grid (the models' T)."""
    @property
    def durations(self) -> Tuple[float, float, float]:
        """Segment durations (detachment, swing, adhesion), s."""
    @property
    def start(self) -> F64:
        """Start point P0, shape (3,), m."""
    @property
    def landing(self) -> F64:
        """Landing point P15, shape (3,), m."""
    @property
    def position_limit(self) -> Tuple[float, float]:
        """P_pl (x, z) after the safety factor, m."""
    @property
    def velocity_limit(self) -> Tuple[float, float]:
        """V_pl (x, z) after the safety factor, m/s."""
    @property
    def optimal_prepressure_n(self) -> float:
        """The optimal pre-pressure a, N."""
    @property
    def rhs(self) -> Tuple[float, float]:
        """The profile's RHS (alpha, beta)."""
    @property
    def objectives(self) -> List[str]:
        """Objective codes in priority order."""
    @property
    def variable_names(self) -> List[str]:
        """The 12 decision variables in the paper's order (P3x … P12z)."""
    @property
    def free_variables(self) -> List[int]:
        """Paper-order indices of the free variables (the optimiser's columns)."""
    @property
    def free_names(self) -> List[str]: ...
    @property
    def rules(self) -> List[str]:
        """The rule text of each of the 12 variables."""
    @property
    def inequality_names(self) -> List[str]:
        """Names of the inequality curve constraints (g <= 0 feasible)."""
    @property
    def equality_names(self) -> List[str]:
        """Names of the equality constraints (|h| <= 1e-4 feasible)."""
    def decode(self, u: F64) -> F64:
        """Unit-cube points (n, 12), or (n, n_free) rows of the free variables, to decision
        vectors (n, 12) in m that meet every bound, order and shape rule. A coordinate
        outside [0, 1] is a RuleError naming the row and the variable."""
    def bounds(self, u: F64) -> Tuple[F64, F64]:
        """The interval (lower, upper) of every variable at each decoded point, each (n, 12),
        m (each interval depends on the variables decoded before it)."""
    def encode(self, decision: F64, tolerance: float = 1e-9) -> F64:
        """The inverse of decode: (n, 12) decision vectors (m) to unit coordinates (n, 12);
        a broken rule is a RuleError naming the row, the variable, its interval and the rule."""
    def check(self, decision: F64, tolerance: float = 1e-9) -> Dict[str, Any]:
        """Checks one decision vector (12,): ``feasible``, ``rules_ok``, ``rule_error``
        (the first broken rule or None), ``g`` and ``h`` arrays, their names, and
        ``violated`` (names of the failing constraints)."""
    def trajectory(self, decision: F64) -> Trajectory:
        """The trajectory of one decision vector (12,) with this profile's start, landing
        point and durations."""
    def sample_climbable(
        self, n: int, seed: int = 1, max_draws: Optional[int] = None
    ) -> Dict[str, Any]:
        """``n`` climbable trajectories (seeded): ``unit`` (n, 12), ``decision`` (n, 12),
        ``control_points`` (n, 16, 3), ``draws``, ``rejected``, ``rejections_by_rule``."""
    def random_bezier(self, seed: int = 1) -> Trajectory:
        """The random feasible Bezier baseline (the first climbable draw of ``seed``)."""
    def paper_optimum(self) -> Trajectory:
        """The paper's optimum P_f (MST-M3F and MST-Q only)."""
    def baselines(
        self, lift: Optional[float] = None, duration: Optional[float] = None
    ) -> Dict[str, Trajectory]:
        """Polynomial, cycloid, low-impact cycloid and MIT Cheetah from start to landing
        (lift defaults to ``[compare] reference_lift_m``, else P_pl,z; m)."""
    def vertical_lift(self) -> Trajectory:
        """The vertical-lift reference (30 mm straight lift, 50 mm apex)."""
    def settings(self) -> Dict[str, Any]:
        """``optimizer``, ``uncertainty``, ``foot`` and the limits as plain data."""

class Trajectory:
    """A commanded foot trajectory: the FTFOF three-segment quintic Bezier, an analytic
    baseline or the vertical-lift reference."""

    @staticmethod
    def from_control_points(
        control_points: F64, durations: Tuple[float, float, float]
    ) -> Trajectory:
        """From 16 control points (16, 3), m, and segment durations, s."""
    @staticmethod
    def load(path: PathLike) -> Trajectory:
        """Reads a trajectory file (``selected.trajectory.json``)."""
    def save(self, path: PathLike, profile: Optional[str] = None) -> None:
        """Writes the trajectory file of a Bezier trajectory (atomically)."""
    @property
    def kind(self) -> str:
        """``ftfof-bezier5x3``, ``random-bezier``, a baseline's name or ``vertical-lift``."""
    @property
    def duration(self) -> float:
        """Total duration T, s."""
    @property
    def end_times(self) -> Optional[Tuple[float, float, float]]:
        """Segment end times (T1, T2, T3), s, or None."""
    @property
    def control_points(self) -> Optional[F64]:
        """The 16 control points (16, 3), m, or None for a baseline."""
    @property
    def decision(self) -> Optional[F64]:
        """The 12 decision variables (m), when known."""
    @property
    def durations(self) -> Optional[Tuple[float, float, float]]: ...
    def sample(self, n: int) -> Tuple[F64, F64, F64, F64]:
        """``(t, position, velocity, acceleration)`` at n >= 2 uniform instants over [0, T]:
        t (n,) s, the others (n, 3) in m, m/s, m/s² (analytic)."""

def simulate(
    trajectory: Trajectory,
    profile: Profile,
    surface: Optional[str] = None,
    seed: int = 0,
    platform: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """One trial of the virtual platform (deterministic for a seed).

    ``surface``: glass, painted, rough or custom (default: glass for MST-Q, painted
    otherwise); ``platform``: a platform TOML file (a ``[platform]`` table, as
    ``ftfof calibrate`` writes it). Returns a dict of 1 kHz series — ``t``, ``x_cmd``,
    ``z_cmd``, ``vx_cmd``, ``vz_cmd``, ``phase`` (uint8), ``fx``, ``fy``, ``fz`` (sensed, N),
    ``fx_true``, ``fz_true``, ``photo_switch`` (uint8), ``module_pos``, ``accel`` (n, 3),
    ``accel_true``, ``peel_front``, ``peel_angle`` — and ``flags`` (dict of bool),
    ``flag_names``, ``valid`` (the measurement can train a model), ``events``,
    ``diagnostics``, ``draws``, ``summary`` (what the importer derives: ``max_fd_n``,
    ``max_fp_n``, ``max_abs_accel_mps2``, …; None for a trial without a valid measurement)
    and ``summary_error`` (why not)."""

def write_dataset(
    out: PathLike,
    trajectories: Union[Sequence[Trajectory], Mapping[str, Trajectory]],
    profile: Profile,
    surface: Optional[str] = None,
    seed: int = 1,
    platform: Optional[PathLike] = None,
    threads: Optional[int] = None,
    force: bool = False,
) -> Dict[str, Any]:
    """Runs every trajectory through the virtual platform and writes a data set in the
    recording format (one folder per trial with ``meta.json``, ``traj.csv``, ``force.csv``,
    ``imu.csv``, and ``manifest.json`` with SHA-256 hashes), as ``ftfof acquire``. A sequence
    gets ids ``trial-0000``, …; a mapping keeps its keys. Trial i uses the seed derived from
    ``seed`` and i. Returns ``out``, ``trials``, ``surface`` and ``flagged`` ({id: flags})."""

def import_recordings(
    path: PathLike, profile: Profile, skip_bad: bool = False, keep_flagged: bool = False
) -> Dict[str, Any]:
    """Validates and imports a data set folder (real or virtual recordings), as
    ``ftfof import``: ``ids``, ``inputs`` (N, T, 5) float32 (x, z, vx, vz, phase: the models'
    features), ``feature_names``, ``t``, ``fd``, ``fp`` (N, T), ``fb`` (N, T) or None,
    ``features`` (per trial dicts), ``flags``, ``skipped`` ([(dir, [problem, …])]),
    ``excluded_flagged`` and ``warnings``. A bad trial without ``skip_bad`` is a
    PlatformError listing every problem with its file and line."""

class Model:
    """One trained surrogate: a GRU + linear read-out in PyTorch's layout, and its sidecar."""

    @staticmethod
    def load(path: PathLike) -> Model:
        """Loads ``NAME.safetensors`` and ``NAME.json`` (a PyTorch state dict saved with
        safetensors under ``gru.*``/``head.*`` loads as it is)."""
    @property
    def input_size(self) -> int: ...
    @property
    def hidden_size(self) -> int: ...
    @property
    def target(self) -> str: ...
    @property
    def input_features(self) -> List[str]: ...
    @property
    def path(self) -> Optional[str]: ...
    def manifest(self) -> Dict[str, Any]:
        """The sidecar (normalisation, loss, training config, metrics)."""
    def predict(self, inputs: Union[F32, F64], threads: int = 1) -> F32:
        """Physical outputs (B, T) from raw inputs (B, T, input_size); normalisation inside."""

class Models:
    """A models folder loaded for a profile, as ``ftfof optimize --models DIR`` loads it."""

    @staticmethod
    def load(path: PathLike, profile: Profile, threads: int = 1) -> Models:
        """Every F_d/F_p ensemble member, the body model when an objective needs it, and the
        training curves, failure curves and detachability classifier when present."""
    @staticmethod
    def from_files(fd: PathLike, fp: PathLike, profile: Profile, threads: int = 1) -> Models:
        """One F_d/F_p pair from two model files."""
    @property
    def members(self) -> int: ...
    @property
    def files(self) -> List["os.PathLike[str]"]: ...
    @property
    def has_training_curves(self) -> bool: ...

def train(
    inputs: Union[F32, F64],
    targets: Union[F32, F64],
    out: PathLike,
    name: str = "fd",
    target: str = "detachment",
    loss: str = "dilate",
    hidden: int = 64,
    epochs: int = 500,
    patience: int = 30,
    lr: float = 1e-3,
    batch: int = 32,
    alpha: float = 0.5,
    gamma: float = 0.01,
    clip: Optional[float] = None,
    seed: int = 1,
    threads: int = 1,
    dt: Optional[float] = None,
    curves: bool = True,
) -> Tuple[Model, Dict[str, Any]]:
    """Trains one model on ``inputs`` (N, T, 5) and ``targets`` (N, T) with ftfof's trainer
    (seeded 85/15 split, normalisation, Adam, early stopping, DILATE or MSE) and writes
    ``out/NAME.safetensors``, ``out/NAME.json`` and ``out/NAME.loss.csv`` (and, with
    ``curves``, ``training-curves.safetensors``), the files ``ftfof train`` writes. Returns
    the model and a summary (``records``, ``stop``, ``epochs``, ``best_val_loss``,
    ``metrics``, ``train``, ``validation``, ``path``). Ctrl-C stops after the current epoch
    with KeyboardInterrupt, the best model so far written."""

class Problem:
    """The FTFOF problem of a profile scored by a models folder."""

    def __init__(self, profile: Profile, models: Models, threads: int = 1) -> None: ...
    @property
    def n_var(self) -> int: ...
    @property
    def n_obj(self) -> int: ...
    @property
    def n_ieq_constr(self) -> int: ...
    @property
    def n_eq_constr(self) -> int: ...
    @property
    def xl(self) -> F64: ...
    @property
    def xu(self) -> F64: ...
    @property
    def objective_names(self) -> List[str]: ...
    @property
    def inequality_names(self) -> List[str]: ...
    @property
    def equality_names(self) -> List[str]: ...
    @property
    def free_variables(self) -> List[int]: ...
    def evaluate(self, x: F64) -> Tuple[F64, F64, F64]:
        """``(F, G, H)`` of the rows ``x`` (n, n_var) in [0, 1], in one batched call (the GIL
        is released). An unscorable row gets NaN in F; ``first_error()`` says why."""
    def trajectory(self, x: F64) -> Trajectory:
        """The trajectory of one row (n_var,)."""
    def select(
        self, x: F64, f: F64, alpha: Optional[float] = None, beta: Optional[float] = None
    ) -> Dict[str, Any]:
        """The RHS pick of a front (rows ``x``, objectives ``f``), decoded: ``row``,
        ``objectives``, ``unit``, ``decision``, ``control_points``, ``durations``, ``rhs``
        and ``trajectory``."""
    def first_error(self) -> Optional[str]:
        """Why the first unscorable row of the last evaluate got NaN, or None."""

def select(f: F64, alpha: float = 0.9, beta: float = 0.9) -> Dict[str, Any]:
    """The redundancy hierarchical strategy on a front ``f`` (n, m), columns in priority
    order: ``chosen`` (row), ``levels`` and ``stop``."""

class Study:
    """A resolved study (``ftfof run``'s configuration): defaults → ``study_file`` → the
    keyword overrides. ``run()`` runs it in its run folder, with the same folder, manifest and
    report as ``ftfof run``."""

    def __init__(
        self,
        profile: Optional[str] = None,
        *,
        study_file: Optional[PathLike] = None,
        quick: bool = False,
        seed: Optional[int] = None,
        out: Optional[PathLike] = None,
        platform_file: Optional[PathLike] = None,
    ) -> None: ...
    @property
    def config(self) -> Dict[str, Any]:
        """The resolved configuration (the manifest's ``config``)."""
    @property
    def profile_name(self) -> str:
        """The profile's name."""
    @property
    def out(self) -> str:
        """The run folder."""
    def run(
        self,
        out: Optional[PathLike] = None,
        *,
        on_event: Optional[Any] = None,
        force: bool = False,
    ) -> str:
        """Runs every stage (skipping unchanged ones, continuing an interrupted one); events
        (``stage``, ``estimate``, ``excluded_trials``, ``warning``, ``done``, ``message``,
        ``progress``) go to ``on_event(dict)``. Returns ``"done"`` or ``"pick-invalid"``;
        a failed stage raises ``FtfofError``; Ctrl-C raises ``KeyboardInterrupt`` after the
        running stage's checkpoint."""
