"""Contact events and error codes of the compiled particle kernels, and the event buffer.

A kernel logs each contact event into preallocated buffers (time, i, j, kind, v_cn, event id)
with :func:`record_event` and returns an error code (``ERR_*``); the driver
(:mod:`dnsdem.dem.integrator`) turns the buffers into an :class:`EventBatch` and a nonzero code
into an exception with the text :data:`ERROR_TEXT`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from smolagg._jit import LOOP

__all__ = [
    "ERROR_TEXT",
    "ERR_COARSE",
    "ERR_EXTENT",
    "ERR_NAN",
    "ERR_OK",
    "ERR_OVERFLOW",
    "EVENT_BROKEN",
    "EVENT_FORMED",
    "EVENT_NONE",
    "EventBatch",
    "event_buffers",
    "record_event",
]

#: Events of a pair in one step: none, a contact formed, a contact broke.
EVENT_NONE, EVENT_FORMED, EVENT_BROKEN = 0, 1, 2

#: Error codes returned by the kernels.
ERR_OK, ERR_NAN, ERR_COARSE, ERR_OVERFLOW, ERR_EXTENT = 0, 1, 2, 3, 4

ERROR_TEXT = {
    ERR_NAN: "a particle velocity or position became NaN/inf",
    ERR_COARSE: "a collision is resolved too coarsely by dt_C",
    ERR_OVERFLOW: "the event buffer overflowed",
    ERR_EXTENT: "a rigid agglomerate spans half the periodic box or more (its members cannot "
    "be unwrapped by minimum image); use a larger box",
}


@dataclass(frozen=True)
class EventBatch:
    """Contact events of one fluid step, in time order.

    Attributes
    ----------
    time : event time [T0] (start of the collision step in which it happened)
    i, j : the pair (i < j); kind : ``EVENT_FORMED`` or ``EVENT_BROKEN``
    normal_velocity : δ̇ at formation [U0] (NaN for breaks)
    event_id : id of the formation event (a break carries the id of its contact's formation)
    """

    time: np.ndarray
    i: np.ndarray
    j: np.ndarray
    kind: np.ndarray
    normal_velocity: np.ndarray
    event_id: np.ndarray

    def __len__(self) -> int:
        return len(self.time)

    @classmethod
    def from_buffers(cls, buffers: tuple[np.ndarray, ...], n: int) -> EventBatch:
        """Copies of the first n entries of :func:`event_buffers`."""
        t, i, j, kind, vcn, eid = buffers
        return cls(
            t[:n].copy(),
            i[:n].copy(),
            j[:n].copy(),
            kind[:n].copy(),
            vcn[:n].copy(),
            eid[:n].astype(np.int64),
        )


def event_buffers(capacity: int) -> tuple[np.ndarray, ...]:
    """Empty buffers (time, i, j, kind, v_cn, event id) for ``capacity`` events."""
    return (
        np.empty(capacity),
        np.empty(capacity, np.int64),
        np.empty(capacity, np.int64),
        np.empty(capacity, np.int64),
        np.empty(capacity),
        np.empty(capacity),
    )


@numba.extending.register_jitable(**LOOP)
def record_event(ev, nev, t, i, j, kind, normal_velocity, event_id):
    """Write event number ``nev`` into the buffers ``ev`` (:func:`event_buffers`); v_cn is
    stored for formations only (NaN for breaks). Returns ``nev + 1``; the caller checks the
    capacity first."""
    ev[0][nev] = t
    ev[1][nev] = i
    ev[2][nev] = j
    ev[3][nev] = kind
    ev[4][nev] = normal_velocity if kind == EVENT_FORMED else math.nan
    ev[5][nev] = event_id
    return nev + 1
