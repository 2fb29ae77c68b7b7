"""invdyn: learning robot inverse dynamics online, from Python.

A numpy API over the invdyn Rust core (the compiled module ``invdyn._invdyn``); no
algorithm lives in Python.

* :class:`Robot` -- robot models (shipped ``"puma560"``, ``"crs_a460"`` or a robot file /
  URDF): ``rne``, ``rne_full``, ``mass_matrix``, ``gravity``, ``coriolis``,
  ``forward_dynamics``, ``fkine``, ``jacobian``, ``ik`` and the model edits.
* :class:`Lwpr`, :class:`Sogp`, :class:`Spgp`, :class:`Gpr` -- learners with ``update``,
  ``predict``, ``save`` / ``load`` and an optional ``prior=robot``.
* :func:`read_log` -- an MCAP log as a dict of numpy arrays.

Every method takes one sample (shape ``(n,)``) or a batch (``(N, n)``, rows are samples).
Every error raises :class:`InvdynError`, a subclass of ``ValueError``.
"""

from ._invdyn import (
    Gpr,
    InvdynError,
    Lwpr,
    Robot,
    Sogp,
    Spgp,
    __version__,
    read_log,
)

__all__ = [
    "Gpr",
    "InvdynError",
    "Lwpr",
    "Robot",
    "Sogp",
    "Spgp",
    "__version__",
    "read_log",
]
