"""The χ² survival function of the whiteness tests against SciPy's, and the white-noise band."""

import numpy as np
import pytest
from scipy import special

from aerosid.errors import EstimationError
from aerosid.validation.residuals import chi2_sf, whiteness_band

Q = np.concatenate([np.geomspace(1e-8, 3000.0, 2000), [0.0, -1.0, 1e4, 1420.0, np.inf, np.nan]])


@pytest.mark.parametrize("dof", [1, 2, 3, 4, 7, 10, 19, 20, 45, 80])
def test_chi2_sf_matches_scipy(dof):
    ref, got = special.chdtrc(dof, Q), chi2_sf(dof, Q)
    normal = ref > 1e-300
    np.testing.assert_allclose(got[normal], ref[normal], rtol=1e-12, atol=0.0)
    rest = ~normal & ~np.isnan(ref)          # below the normal doubles: 0 or nearly
    assert np.all(np.abs(got[rest] - ref[rest]) < 3e-308)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    assert chi2_sf(dof, 0.0) == 1.0 and chi2_sf(dof, np.inf) == 0.0


def test_chi2_sf_rejects_bad_dof():
    for dof in (0, -1, 2.5, True):
        with pytest.raises(EstimationError, match="dof"):
            chi2_sf(dof, 1.0)


def test_whiteness_band_is_the_normal_quantile():
    for c in (0.5, 0.9, 0.95, 0.99):
        assert whiteness_band(400, c) == pytest.approx(special.ndtri(0.5 + c / 2) / 20.0,
                                                       rel=1e-15)
