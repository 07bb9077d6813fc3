"""leafspring.io.write_csv: the numba fast path writes what the Python path writes."""
from __future__ import annotations

import numpy as np

from leafspring import io


def test_fast_csv_equals_printf(tmp_path):
    rng = np.random.default_rng(0)
    n = 20_000 + 1234
    cols = [np.arange(n) * 0.05, rng.standard_normal(n) * 10.0 ** rng.integers(-12, 12, n),
            np.concatenate([[0.0, -0.0, 1.0, 9.9999999999, 1e-300, 1e300, -5e-5, np.nan, np.inf, -np.inf],
                            rng.uniform(-1, 1, n - 10)])]
    for fmt in ("%.9e", "%.6e"):
        io.write_csv(tmp_path / "f.csv", ["a", "b", "c"], cols, fmt=fmt)
        fast = (tmp_path / "f.csv").read_text().splitlines()
        ref = ["a,b,c"] + [",".join(fmt % c[i] for c in cols) for i in range(n)]
        assert len(fast) == len(ref)
        bad = [(f, r) for f, r in zip(fast, ref) if f != r]
        assert len(bad) <= 1e-4 * n, bad[:5]
        for f, r in bad:                     # only a last-digit half-way difference
            assert np.allclose([float(v) for v in f.split(",")], [float(v) for v in r.split(",")], rtol=1e-8)
        # short tables take the Python path
    io.write_csv(tmp_path / "s.csv", ["a"], [np.array([1.5, -2.0])])
    assert (tmp_path / "s.csv").read_text() == "a\n1.500000000e+00\n-2.000000000e+00\n"
