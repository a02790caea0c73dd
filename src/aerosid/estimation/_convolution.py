"""Convolution of a kernel with the columns of a matrix (NumPy alone).

In a module of its own so that the coloured-residual bounds of
:mod:`aerosid.validation.bounds` use it without importing
:mod:`aerosid.estimation.regression` and, with it, SciPy's linear algebra.
"""

from __future__ import annotations

import numpy as np

__all__ = ["convolve_columns"]


def convolve_columns(c: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Full linear convolution of the vector ``c`` (k,) with each column of ``X`` (n, p).

    Returns shape (k + n − 1, p); computed with one real FFT of a power-of-two length.
    """
    m = c.size + X.shape[0] - 1
    size = 1 << (m - 1).bit_length()
    spectrum = np.fft.rfft(c, size)[:, None] * np.fft.rfft(X, size, axis=0)
    return np.fft.irfft(spectrum, size, axis=0)[:m]
