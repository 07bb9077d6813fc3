"""vehicle/track.py: the FFT (chunked chirp-z) rail equals the direct sum of eq. 5; class constants."""
from __future__ import annotations

import numpy as np
import pytest

from leafspring.vehicle import track as T


def _rel_err(track, x0, dx, n):
    fft = track.evaluate_grid(x0, dx, n, method="fft")
    direct = track.evaluate_grid(x0, dx, n, method="direct")
    return [float(np.max(np.abs(a - b)) / np.sqrt(np.mean(b**2))) for a, b in zip(fft, direct)]


@pytest.mark.parametrize("track_class", range(1, 7))
def test_fft_rail_equals_direct_sum_1km(track_class):
    """r, r', r'' on the stored grid of a 1 km rail: max difference < 1e-9 of each one's RMS."""
    tr = T.random_track(track_class, 1000.0, seed=track_class)
    n = int(np.ceil(tr.length / T.GRID_SPACING)) + 3
    errs = _rel_err(tr, -T.GRID_SPACING, T.GRID_SPACING, n)
    assert max(errs) < 1e-9, errs


def test_fft_rail_equals_direct_sum_several_chunks_and_odd_grids():
    # few lines and many samples: several chunks; an offset, odd spacing; user-given line counts
    tr = T.random_track(1, 300.0, 7, n_lines=300)
    assert max(_rel_err(tr, 3.3, 0.013, 3000)) < 1e-9
    tr = T.random_track(3, 2000.0, 1, n_lines=50, convention="one-sided")
    assert max(_rel_err(tr, -7.0, 0.05, 200_000)) < 1e-9          # 1/dOmega < length: the rail repeats
    assert max(_rel_err(tr, 0.0, 0.05, 1)) < 1e-9


def test_method_direct_gives_the_same_profile_and_bad_methods_fail():
    a = T.random_track(2, 500.0, 3)
    b = T.random_track(2, 500.0, 3, method="direct")
    xq = np.random.default_rng(1).uniform(0, 500, 1000)
    assert np.max(np.abs(a.profile(xq) - b.profile(xq))) < 1e-10 * np.sqrt(a.variance)
    assert np.max(np.abs(a.slope(xq) - b.slope(xq))) < 1e-9 * np.max(np.abs(b.slope(xq)))
    with pytest.raises(ValueError, match="fft.*direct"):
        T.random_track(2, 500.0, method="nufft")
    with pytest.raises(ValueError, match="paper.*fryba"):
        T.random_track(2, 500.0, constants="fra")


def test_class_constants_and_scaled_copies():
    assert T.class_av(5) == 1.55e-8 and T.class_av(6) == 0.88e-8              # paper Table 1 (default)
    assert T.class_av(5, "fryba") == 1.57e-8 and T.class_av(6, "fryba") == 0.98e-8
    assert all(T.class_av(c, "fryba") == T.class_av(c) for c in range(1, 5))
    p = T.random_track(6, 400.0, 2)
    f = T.random_track(6, 400.0, 2, constants="fryba")
    assert np.allclose(f.amplitudes / p.amplitudes, np.sqrt(0.98 / 0.88), rtol=1e-14)
    assert f.variance == pytest.approx(p.variance * 0.98 / 0.88, rel=1e-12)
    p.slope(1.0)
    s = p.scaled_to(2)
    ref = T.random_track(2, 400.0, 2)
    xq = np.linspace(0, 399, 777)
    assert np.allclose(s.amplitudes, ref.amplitudes, rtol=1e-14)
    assert np.allclose(s.profile(xq), ref.profile(xq), rtol=1e-12, atol=1e-12 * np.sqrt(ref.variance))


def test_fast_len():
    for n in (1, 2, 7, 97, 1000, 65537, 327001):
        m = T._fast_len(n)
        assert m >= n and m < 1.25 * n + 2
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        assert k == 1


def test_variance_integral_closed_form_equals_quadrature():
    from scipy.integrate import quad

    for lo, hi in ((1 / 304.8, 1 / 1.524), (0.01, 0.2), (0.002, 2.0)):
        q = quad(lambda o: T.psd(o, 2.75e-8), lo, hi, limit=200, points=[T.OMEGA1, T.OMEGA2])[0]
        assert T.variance_integral(2.75e-8, lo, hi, convention="one-sided") == pytest.approx(q, rel=1e-10)
        assert T.variance_integral(2.75e-8, lo, hi) == pytest.approx(2 * q, rel=1e-10)
