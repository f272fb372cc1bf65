"""Long records: the harmonic windows read only their own samples, with the values np.interp gives."""

from __future__ import annotations

import numpy as np

from relaytune.identification.cycle_harmonics import _at


def test_window_ends_equal_np_interp_on_the_whole_record():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.1, 1.0, 1000))
    x = rng.normal(size=t.size)
    # inside, on the samples, and beyond both ends (np.interp holds the end values there)
    when = np.concatenate([rng.uniform(t[0] - 1.0, t[-1] + 1.0, 2000), t[:5], t[-5:],
                           [t[0] - 5.0, t[-1] + 5.0]])
    for w in when:
        assert _at(t, x, float(w), int(np.searchsorted(t, w))) == np.interp(w, t, x)
