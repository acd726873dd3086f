"""Replaying recorded tests: how a run resumes, and how a physical rig is iterated off-line.

The update laws are deterministic: given the same tests, they make the same drives. So a run
folder keeps every completed test (drive and response), and a resumed run re-runs the loop from
the start on a :class:`ReplayRig`, which answers the first N plays from the record — checking
that each drive asked for is the recorded one, bit for bit — and plays on the real rig from
test N on. The laws, the rollback and the log need no state file of their own.

With no real rig (``rig=None``) the first play beyond the record raises
:class:`~dfid_fmi.errors.ResponseNeeded` carrying the drive: ``dfid iterate next`` writes that
drive for the test engineer to play, and the response measured comes back as the next record.
"""

from __future__ import annotations

import numpy as np

from ..errors import ResponseNeeded, RunFolderError
from .base import Rig

__all__ = ["ReplayRig"]


class ReplayRig(Rig):
    """A rig whose first plays are answered from recorded (drive, response) pairs.

    Parameters
    ----------
    rig : Rig or None
        The real rig, for the plays beyond the record (None: raise ``ResponseNeeded``).
    drives, responses : sequence of ndarray
        The recorded tests, in order.
    inputs, outputs, step_size, start_time
        The channels and time base when ``rig`` is None.
    plays_after : int, optional
        The wrapped rig's play counter (``NoisyRig.plays``) when the record ended, restored before
        the first real play so that seeded noise continues as in a run never interrupted.
    """

    def __init__(self, rig, drives, responses, *, inputs=None, outputs=None, step_size=None, start_time=0.0,
                 plays_after=None):
        if len(drives) != len(responses):
            raise RunFolderError(f"{len(drives)} recorded drive(s) but {len(responses)} response(s)", field="tests")
        self.rig = rig
        self.inputs = tuple(rig.inputs if rig is not None else inputs)
        self.outputs = tuple(rig.outputs if rig is not None else outputs)
        self.step_size = float(rig.step_size if rig is not None else step_size)
        self.start_time = float(rig.start_time if rig is not None else start_time)
        self.drives, self.responses = list(drives), list(responses)
        self.plays_after = plays_after
        self.replayed = 0

    @property
    def remaining(self) -> int:
        """Recorded tests not yet replayed."""
        return len(self.drives) - self.replayed

    def _play(self, drive):
        n = self.replayed
        if n < len(self.drives):
            recorded = self.drives[n]
            if recorded.shape != drive.shape or not np.array_equal(recorded, drive):
                diff = (float(np.max(np.abs(recorded - drive))) if recorded.shape == drive.shape
                        else f"shape {recorded.shape} vs {drive.shape}")
                raise RunFolderError(f"play {n}: the drive asked for differs from the recorded one ({diff}); "
                                     "the options, the model or the code changed since that test was played — "
                                     "start again with --overwrite", field="tests")
            self.replayed += 1
            return np.array(self.responses[n], dtype=np.float64, copy=True)
        if self.rig is None:
            raise ResponseNeeded(n, drive)
        if self.plays_after is not None and hasattr(self.rig, "plays"):
            self.rig.plays = self.plays_after
            self.plays_after = None
        return self.rig.play(drive)

    def close(self):
        if self.rig is not None:
            self.rig.close()
