"""ftfof from Python: the FTFOF foot-trajectory optimisation framework with numpy in and out.

Profiles and their constraint policy (:class:`Profile`), trajectories and baselines
(:class:`Trajectory`), the virtual acquisition platform (:func:`simulate`,
:func:`write_dataset`, :func:`import_recordings`), the GRU surrogates (:class:`Model`,
:class:`Models`, :func:`train`), the FTFOF problem with a vectorised evaluate
(:class:`Problem`), the redundancy hierarchical strategy (:func:`select`) and the whole
study of ``ftfof run`` (:class:`Study`).
``ftfof.pymoo.FtfofProblem`` wraps :class:`Problem` as a pymoo problem (``pip install
ftfof[pymoo]``).

Every function is implemented by the Rust crates of the ftfof workspace; long calls release
the GIL. Library errors are :class:`FtfofError` subclasses carrying the library's message;
bad arguments are ``TypeError``/``ValueError`` naming the argument and the expected shape.
"""

from ._ftfof import (
    FtfofError,
    InternalError,
    Model,
    ModelError,
    Models,
    OptimizeError,
    PlatformError,
    Problem,
    Profile,
    ProfileError,
    RuleError,
    Study,
    Trajectory,
    __version__,
    import_recordings,
    select,
    simulate,
    train,
    write_dataset,
)

__all__ = [
    "FtfofError",
    "InternalError",
    "Model",
    "ModelError",
    "Models",
    "OptimizeError",
    "PlatformError",
    "Problem",
    "Profile",
    "ProfileError",
    "RuleError",
    "Study",
    "Trajectory",
    "__version__",
    "import_recordings",
    "select",
    "simulate",
    "train",
    "write_dataset",
]
