"""python-control objects of an analysis: the same poles, zeros and F(s)."""

import numpy as np
import pytest

import pfclab

ct = pytest.importorskip("control")


def _match(a, b, rel):
    """Every element of a has a partner in b within rel * max(1, |a|) (and the sizes agree)."""
    a, b = np.asarray(a), list(np.asarray(b))
    assert a.size == len(b)
    for z in a:
        d = [abs(z - w) for w in b]
        i = int(np.argmin(d))
        assert d[i] <= rel * max(1.0, abs(z)), (z, b[i])
        b.pop(i)


@pytest.fixture(scope="module")
def analysis():
    return pfclab.analyze("paper")


def test_plant_state_space_has_the_analysis_poles(analysis):
    A, B, C, D = analysis.plant_ss()
    m = 2 * analysis.n + 1
    assert A.shape == (m, m) and B.shape == (m, 1) and C.shape == (1, m) and D.shape == (1, 1)
    assert (C @ B)[0, 0] == pytest.approx(analysis.hf_gain, rel=1e-15)
    models = analysis.to_control()
    _match(models.plant.poles(), analysis.poles, 1e-9)
    # independent: numpy's dense eigenvalues of the same A
    _match(np.linalg.eigvals(A), analysis.poles, 1e-9)


def test_transfer_functions_are_the_reduced_model_and_f(analysis):
    models = analysis.to_control()
    _match(models.reduced.poles(), analysis.reduced.poles, 1e-9)
    _match(models.reduced.zeros(), analysis.reduced.zeros, 1e-8)
    num, den = analysis.F
    _match(models.pfc.poles(), analysis.pfc.poles, 1e-9)
    # F(s) at a point, by python-control and by the polynomials
    s = 0.3 + 2.0j
    assert complex(models.pfc(s)) == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-12)
    # P_r + F: its zeros are the reduced ASPR check's
    _match(models.augmented_reduced.zeros(), analysis.augmented.zeros_reduced, 1e-6)


def test_full_order_augmented_plant_matches_the_frequency_response(analysis):
    """P + F of python-control at a frequency equals P(jw) from (A, B, C) plus F(jw)."""
    models = analysis.to_control()
    A, B, C, D = analysis.plant_ss()
    num, den = analysis.F
    for w in (0.5, 3.0, 40.0):
        s = 1j * w
        p = (C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B))[0, 0]
        assert complex(models.augmented_full(s)) == pytest.approx(p + np.polyval(num, s) / np.polyval(den, s), rel=1e-8)


def test_bode_data_is_the_plants_frequency_response(analysis):
    A, B, C, _ = analysis.plant_ss()
    for i in (0, 150, 300, 599):
        w = analysis.bode.omega[i]
        p = (C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B))[0, 0]
        assert 20 * np.log10(abs(p)) == pytest.approx(analysis.bode.full_mag_db[i], abs=1e-6)
