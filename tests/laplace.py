"""Numerical Laplace inversion for the exact solutions the verification tests compare with."""
import numpy as np


def talbot(Fs, t, M=32):
    """f(t) from its Laplace transform ``Fs(s)`` (vectorised in s): the fixed-Talbot method
    (Abate & Valkó 2004, Int. J. Numer. Meth. Eng. 60, 979), M nodes."""
    r = 2.0 * M / (5.0 * t)
    theta = np.arange(1, M) * np.pi / M
    cot = 1.0 / np.tan(theta)
    s = r * theta * (cot + 1j)
    sigma = theta + (theta * cot - 1.0) * cot
    val = 0.5 * np.exp(r * t) * Fs(np.array([r + 0j]))[0].real
    val += np.sum((np.exp(t * s) * Fs(s) * (1.0 + 1j * sigma)).real)
    return r / M * val
