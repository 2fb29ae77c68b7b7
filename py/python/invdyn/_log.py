"""``invdyn.read_log``: an MCAP log as numpy arrays, with its Metadata records.

The file is read and decoded in Rust (``invdyn._invdyn.read_log``, GIL released); this
module only wraps what comes back in a :class:`Log`.
"""

import os
from typing import Any, Dict, List, Mapping, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _invdyn

__all__ = ["Log", "read_log"]

_PathLike = Union[str, "os.PathLike[str]"]


class Log(Dict[str, Dict[str, npt.NDArray[np.float64]]]):
    """What :func:`read_log` returns: a dict ``{topic: {"t": (N,), field: (N, k)}}`` (as
    before segments existed), with two attributes:

    * ``metadata``: every MCAP Metadata record of the file, in file order, as a dict
      ``{"name": record name, **entries}`` (all strings).
    * ``segments``: the ``run`` records (one per run of a log holding several runs, written
      before the run's first message by ``invdyn_sim::McapLog::mark_run``) in file order,
      as ``{"name": "run", "label": str, "index": int, "start_s": float, **other
      entries}``. ``start_s`` is the log time of the run's first message; a run's messages
      are those from its ``start_s`` up to the next segment's (runs follow one another in
      log time). Empty for a log of a single run without records.
    """

    def __init__(
        self,
        topics: Mapping[str, Dict[str, npt.NDArray[np.float64]]],
        metadata: Sequence[Mapping[str, str]] = (),
        segments: Sequence[Mapping[str, Any]] = (),
    ):
        if not isinstance(topics, Mapping):
            raise _invdyn.InvdynTypeError(
                f"Log: `topics` must be a dict {{topic: {{field: array}}}}, got {type(topics).__name__}"
            )
        for what, v in (("metadata", metadata), ("segments", segments)):
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, Sequence) or not all(
                isinstance(x, Mapping) for x in v
            ):
                raise _invdyn.InvdynTypeError(f"Log: `{what}` must be a list of dicts, got {type(v).__name__}")
        super().__init__(topics)
        self.metadata: List[Dict[str, str]] = [dict(m) for m in metadata]
        self.segments: List[Dict[str, Any]] = [dict(s) for s in segments]

    def __repr__(self) -> str:
        return (
            f"<Log: {len(self)} topics ({', '.join(self)}), {len(self.metadata)} metadata "
            f"records, {len(self.segments)} segments>"
        )


def read_log(path: _PathLike) -> Log:
    """Reads an MCAP log of JSON messages (as ``invdyn_sim::McapLog`` writes; chunks
    zstd-compressed or uncompressed) into a :class:`Log`: ``{topic: {"t": (N,), field:
    (N, k)}}`` with ``null`` as NaN and a field of plain numbers as ``(N,)``, plus its
    ``metadata`` records and run ``segments``. Raises
    :class:`invdyn.InvdynFileNotFoundError` for a path that names no file,
    :class:`invdyn.InvdynTypeError` for a ``path`` that is not a ``str`` or
    ``os.PathLike``, :class:`invdyn.InvdynValueError` for an unreadable file, a message that is not a JSON object of
    numbers, a Metadata record with an entry called ``name``, or a ``run`` record without
    a ``label``, an integer ``index`` and a ``start_s`` in seconds."""
    topics, metadata, segments = _invdyn.read_log(path)
    return Log(topics, metadata, segments)
