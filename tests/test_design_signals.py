"""Input signals, design rules, spectra and orthogonal multisines (issue 5)."""

from __future__ import annotations

import numpy as np
import pytest

from aerosid.data import FlightData
from aerosid.design import (
    InputSignal,
    LinearSweep,
    LogSweep,
    Multisine,
    Multistep,
    Pulse,
    SignalError,
    Step,
    design_3211,
    design_doublet,
    doublet,
    energy_spectrum,
    orthogonal_multisines,
    relative_peak_factor,
    sample_energy_spectrum,
    schroeder_multisine,
    schroeder_phases,
    three_two_one_one,
    three_two_one_one_step_time,
    two_one_one,
)
from aerosid.errors import AerosidError, TimeVectorError

OMEGA = np.linspace(0.0, 20.0, 20001)


def test_3211_design_rule_gives_airship_7s_step():
    # airship study sect. 5.2.3: omega_n,P = 0.23 rad/s -> T_3211 = 7 s, maneuver 49 s
    assert three_two_one_one_step_time(0.23) == pytest.approx(6.956, abs=1e-3)
    assert round(three_two_one_one_step_time(0.23)) == 7
    s = design_3211(0.23)
    assert s.duration == pytest.approx(7 * 1.6 / 0.23)
    assert design_doublet(1.0).step_time == pytest.approx(2.3)


def test_multistep_sampling_levels_edges_amplitude_bias():
    s = three_two_one_one(0.5, amplitude=0.1, bias=0.02, t_start=1.0)
    t = np.arange(0.0, 6.0, 0.5)
    expected = 0.02 + 0.1 * np.array([0, 0, 1, 1, 1, -1, -1, 1, -1, 0, 0, 0])
    np.testing.assert_allclose(s.sample(t), expected)
    assert s.t_end == pytest.approx(4.5)
    np.testing.assert_allclose(two_one_one(1.0).sample([0.5, 1.5, 2.5, 3.5, 4.5]), [1, 1, -1, 1, 0])
    np.testing.assert_allclose(Pulse(step_time=2.0).sample([0.0, 1.9, 2.0]), [1, 1, 0])
    np.testing.assert_allclose(Step(t_start=1.0, amplitude=2.0).sample([0.0, 1.0, 99.0]), [0, 2, 2])
    general = Multistep(widths=(1, 2), levels=(0.5, -2.0), step_time=0.1)
    np.testing.assert_allclose(general.sample([0.05, 0.15, 0.25, 0.35]), [0.5, -2, -2, 0])


def test_flight_data_convenience():
    t = np.arange(0, 10, 0.1)
    d = doublet(1.0, amplitude=0.05, t_start=2.0).to_flight_data(t, name="de")
    assert isinstance(d, FlightData)
    assert d.channel("de").unit == "rad"
    assert d["de"].max() == pytest.approx(0.05)


def test_front_door_validation_names_argument():
    with pytest.raises(SignalError, match="step_time"):
        doublet(-1.0)
    with pytest.raises(SignalError, match="widths"):
        Multistep(widths=(1, 2), levels=(1,), step_time=1.0)
    with pytest.raises(SignalError, match="omega_n"):
        design_3211(0.0)
    with pytest.raises(TimeVectorError):
        doublet(1.0).sample([0.0, 0.2, 0.1])
    with pytest.raises(AerosidError, match="hold"):
        energy_spectrum(Step(), OMEGA)
    with pytest.raises(SignalError, match="amplitude"):
        doublet(1.0, amplitude=np.nan)
    with pytest.raises(TypeError):
        doublet(1.0, 2.0)  # options are keyword-only


def test_doublet_spectrum_peaks_at_design_rule():
    # the doublet's energy peaks at omega * dt = 2.33: the 2.3/omega_n rule
    sp = energy_spectrum(doublet(1.0), OMEGA)
    assert sp.peak_frequency == pytest.approx(2.331, abs=2e-3)


def test_3211_band_is_broader_than_doublet():
    # airship study sect. 5.2.2: useful band 1:10 for the 3-2-1-1 vs about 1:3 for the doublet
    bd = energy_spectrum(doublet(1.0), OMEGA).bandwidth(0.5)
    bm = energy_spectrum(three_two_one_one(1.0), OMEGA).bandwidth(0.5)
    assert bd.ratio == pytest.approx(3.19, abs=0.02)
    assert bm.ratio == pytest.approx(9.40, abs=0.05)
    assert bm.ratio / bd.ratio == pytest.approx(2.94, abs=0.03)
    # the step's band reaches zero frequency; the sweep spreads over its frequency range
    assert energy_spectrum(Step(hold=60.0), OMEGA).bandwidth().low == 0.0
    assert energy_spectrum(Step(hold=60.0), OMEGA).bandwidth().ratio == np.inf
    sweep = energy_spectrum(LinearSweep(omega_start=0.5, omega_end=5.0, length=60.0),
                            np.linspace(0.0, 10.0, 2001))
    b = sweep.bandwidth(0.1)
    assert b.low < 1.0 and b.high > 4.5


def test_exact_transform_matches_sampled_and_quadrature():
    s = three_two_one_one(0.5, t_start=1.0)
    t = np.arange(0.0, 6.0, 0.5)
    w = OMEGA[:300]
    np.testing.assert_allclose(sample_energy_spectrum(t, s.sample(t), w).energy,
                               energy_spectrum(s, w).energy, atol=1e-12)
    m = schroeder_multisine([1, 2, 3, 5], 10.0)
    np.testing.assert_allclose(m.fourier_transform(w), InputSignal.fourier_transform(m, w),
                               atol=1e-4)
    sp = energy_spectrum(doublet(1.0, amplitude=2.0), w)
    np.testing.assert_allclose(sp.psd * sp.duration, sp.energy)


def test_sweeps_instantaneous_frequency():
    lin = LinearSweep(omega_start=0.5, omega_end=3.0, length=20.0)
    log = LogSweep(omega_start=0.5, omega_end=3.0, length=20.0)
    for sw in (lin, log):
        tau = np.array([0.0, 20.0 - 1e-6])
        dphi = (sw.phase(tau + 1e-6) - sw.phase(tau)) / 1e-6
        np.testing.assert_allclose(dphi, [0.5, 3.0], rtol=1e-4)
        assert sw.sample([0.0])[0] == 0.0 and sw.sample([20.0])[0] == 0.0
    # log sweep reaches the geometric mean frequency at half time
    mid = (log.phase(np.array([10.0 + 1e-6])) - log.phase(np.array([10.0]))) / 1e-6
    assert mid[0] == pytest.approx(np.sqrt(1.5), rel=1e-4)


def test_schroeder_phases_flat_power_formula():
    M = 8
    phi = schroeder_phases(np.ones(M))
    k = np.arange(1, M + 1)
    ref = -np.pi * k * (k - 1) / M  # phi_k = -pi k^2/M up to a linear phase
    np.testing.assert_allclose(np.exp(1j * phi), np.exp(1j * ref), atol=1e-12)


@pytest.mark.parametrize("n_inputs", [2, 3])
def test_orthogonal_multisines_orthogonal_and_low_peak_factor(n_inputs):
    d = orthogonal_multisines(n_inputs, 20.0, omega_max=2 * np.pi * 1.5, peak=0.05)
    t = d.period_grid(400)  # dt = 0.05 s over exactly one period
    c = d.cross_correlation(t)
    off = np.abs(c - np.diag(np.diag(c)))
    assert off.max() < 1e-10
    # harmonics are disjoint and cover the band
    allk = sorted(k for ks in d.harmonics for k in ks)
    assert allk == list(range(1, 31))
    for sig, pf, pf_s in zip(d.signals, d.peak_factors, d.schroeder_peak_factors, strict=True):
        assert pf < pf_s
        assert pf < 1.2
        u = sig.sample(t)
        assert relative_peak_factor(u) == pytest.approx(pf, abs=0.02)
        assert 0.049 < np.max(np.abs(u)) <= 0.05 * (1 + 1e-3)
        assert abs(u[0]) < 1e-12  # starts at zero
    # Schroeder phases on the same harmonics, as a reference measured here
    for ks, pf in zip(d.harmonics, d.peak_factors, strict=True):
        m = schroeder_multisine(ks, 20.0)
        assert relative_peak_factor(m.sample(t)) > pf
    assert "RPF" in d.summary()
    assert len(d.to_dict()["signals"]) == n_inputs


def test_multisine_with_peak_and_errors():
    m = schroeder_multisine([1, 2, 3], 10.0).with_peak(0.1)
    t = np.linspace(0, 10, 2000, endpoint=False)
    assert np.max(np.abs(m.sample(t))) == pytest.approx(0.1, rel=1e-3)
    with pytest.raises(SignalError, match="harmonics"):
        schroeder_multisine([0, 1], 10.0)
    with pytest.raises(SignalError, match="n_inputs"):
        orthogonal_multisines(3, 10.0, omega_max=1.0)
    with pytest.raises(SignalError, match="omegas"):
        Multisine(omegas=(1.0,), component_amplitudes=(1.0, 2.0), phases=(0.0,), length=1.0)
