"""Each profile against its formula; the seeded noise is reproducible and stays in its band."""

import math

import numpy as np
import pytest
from pkg_common.validation import ParameterError
from pkg_disturbance.profiles import DisturbanceConfig, make_profile


def test_default_multisine_is_design_formula():
    f = make_profile(DisturbanceConfig())
    for t in (0.0, 0.3, 4.7, 19.9):
        expected = (90 * math.sin(2.1 * t), 120 * math.sin(1.7 * t + 1),
                    150 * math.sin(1.3 * t + 2))
        assert f(t) == pytest.approx(expected, abs=1e-12)


def test_multisine_sums_its_components():
    cfg = DisturbanceConfig(amplitude=(1, 2, 3, 4, 5, 6), omega=(1, 1, 1, 3, 3, 3),
                            phase=(0, 0, 0, 0.5, 0.5, 0.5))
    f = make_profile(cfg)
    t = 0.77
    expected = [a * math.sin(t) + b * math.sin(3 * t + 0.5) for a, b in ((1, 4), (2, 5), (3, 6))]
    assert f(t) == pytest.approx(expected)


def test_sine_step_and_window():
    sine = make_profile(DisturbanceConfig(profile="sine", amplitude=(1, 0, 2), omega=(3, 0, 1),
                                          phase=(0, 0, 0.1), start=1.0, stop=2.0))
    assert sine(0.99) == (0.0, 0.0, 0.0) and sine(2.0) == (0.0, 0.0, 0.0)
    assert sine(1.5) == pytest.approx((math.sin(4.5), 0.0, 2 * math.sin(1.6)))
    step = make_profile(DisturbanceConfig(profile="step", amplitude=(5, -5, 50), start=0.5))
    assert step(0.4) == (0.0, 0.0, 0.0) and step(0.5) == (5.0, -5.0, 50.0) and \
        step(1e3) == (5.0, -5.0, 50.0)


def test_chirp_instantaneous_frequency_sweeps_linearly():
    cfg = DisturbanceConfig(profile="chirp", amplitude=(1, 1, 1), omega=(1, 2, 3),
                            omega_end=(11, 12, 13), phase=(0, 0, 0), start=2.0, stop=12.0)
    f = make_profile(cfg)
    t = 7.0  # τ = 5: phase = w0 τ + (w1 - w0) τ² / (2 T)
    expected = [math.sin(w0 * 5 + 10 * 25 / 20) for w0 in (1, 2, 3)]
    assert f(t) == pytest.approx(expected)


def noise_samples(seed, rate=100.0, duration=200.0):
    cfg = DisturbanceConfig(profile="noise", amplitude=(10, 20, 30), band=(0.5, 2.0), seed=seed)
    f = make_profile(cfg, np.random.default_rng(seed))
    t = np.arange(0, duration, 1 / rate)
    return np.array([f(x) for x in t]), rate


def test_noise_is_reproducible_from_its_seed_and_differs_across_seeds():
    a, _ = noise_samples(4, duration=5)
    b, _ = noise_samples(4, duration=5)
    c, _ = noise_samples(5, duration=5)
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_noise_power_is_inside_its_band_with_the_asked_rms():
    x, rate = noise_samples(1)
    np.testing.assert_allclose(np.sqrt((x**2).mean(axis=0)), (10, 20, 30), rtol=0.1)
    spectrum = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(x), 1 / rate)
    inside = (freq >= 0.45) & (freq <= 2.05)
    assert np.all(spectrum[inside].sum(axis=0) / spectrum.sum(axis=0) > 0.99)


@pytest.mark.parametrize("kwargs, name", [
    (dict(profile="gust"), "profile"), (dict(amplitude=(1.0, 2.0)), "amplitude"),
    (dict(profile="sine", omega=(1.0, math.nan, 1.0)), "omega"),
    (dict(start=2.0, stop=1.0), "stop"), (dict(profile="noise", band=(2.0, 1.0)), "band"),
    (dict(profile="replay"), "bag"),
])
def test_bad_configuration_is_refused_with_its_name(kwargs, name):
    with pytest.raises(ParameterError) as err:
        DisturbanceConfig(**kwargs).validate()
    assert err.value.name == name
