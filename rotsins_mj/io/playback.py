"""The playback file of a run directory (playback.h5): what the viewer and the video need of a
run, at a rate a person can watch (dataset_format.PLAYBACK_HZ), so that a run directory stays
small without the full-rate dataset (run.h5, on request). Read with
:func:`rotsins_mj.io.dataset_reader.open_playback`; the layout is dataset_format.PLAYBACK_LAYOUT.
"""

import numpy as np

from .dataset_format import NAV_FIELDS, PLAYBACK_LAYOUT, PLAYBACK_VERSION, SCHEMA_VERSION, playback_every, shape
from .dataset_writer import root_attrs
from .streamed_h5 import StreamedH5


def playback_bytes(n, schemes, every, k):
    """The data of the playback file of a run of n intervals with k turntable axes, bytes."""
    width = sum(int(np.prod(shape(s, k))) for s, _ in PLAYBACK_LAYOUT.values()) + 4 * len(schemes)
    return 8 * (n // every + 1) * width


class PlaybackWriter(StreamedH5):
    """A consumer writing every ``every``-th epoch of the truth and of each scheme's vehicle
    attitude to ``path``; a StreamedH5 (the file appears when complete)."""

    def __init__(self, path, scenario, seed, errors, schemes, keep_partial=False):
        self.every = playback_every(scenario.imu_rate)
        n, k = scenario.n_epochs, len(scenario.turntable.axes)
        super().__init__(path, playback_bytes(n, schemes, self.every, k), keep_partial)
        try:
            rows = n // self.every + 1
            self.f.attrs.update(kind="playback", playback_version=PLAYBACK_VERSION, schema_version=SCHEMA_VERSION,
                                playback_rate_hz=scenario.imu_rate / self.every, playback_every=self.every,
                                **root_attrs(scenario, seed, errors))
            self.arrays = {}
            for key, (trailing, units) in PLAYBACK_LAYOUT.items():
                self.arrays[key] = self.array(self.f, key, rows, (shape(trailing, k) or (0,))[0])
                self.arrays[key].attrs["units"] = units
            for s in schemes:
                self.arrays[f"nav/{s}/q_nb"] = self.array(self.f, f"nav/{s}/q_nb", rows, 4)
                self.arrays[f"nav/{s}/q_nb"].attrs["units"] = NAV_FIELDS["q_nb"][1]
            self.rate = scenario.imu_rate
        except BaseException:
            self._drop()
            raise

    def _keep(self, i0, cols):
        first = -i0 % self.every                      # the first kept epoch of these rows, relative
        j = (i0 + first) // self.every
        for key, v in cols.items():
            kept = v[first::self.every]
            if len(kept):
                self.put(self.arrays[key], j, kept)

    def add(self, navigated):
        tr = navigated.truth
        self._keep(tr.i0, {"time": np.arange(tr.i0, tr.i0 + len(tr), dtype=np.int64) / self.rate,
                           "truth/q_nb": tr.q_nb, "truth/turntable_angle": tr.turntable_angle,
                           "truth/mount": tr.mount})
        for s, o in navigated.nav.items():
            if f"nav/{s}/q_nb" in self.arrays:
                self._keep(o.i0, {f"nav/{s}/q_nb": o.q_nb})
